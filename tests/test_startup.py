"""Start-up cost: rendering does not import scipy.linalg (Numba's BLAS probe, 0.2 s) and does
not start Numba's threading layer (35 ms); Numba's linear algebra and set_num_threads still
work afterwards in the same process."""

from __future__ import annotations

import subprocess
import sys
import textwrap


def run(code: str) -> str:
    r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def test_a_render_does_not_load_scipy_linalg_and_numba_blas_still_works():
    out = run("""
        import sys
        import numpy as np
        from lang.build import build_scene
        import renderer
        img = renderer.render(build_scene(
            "camera { location <0, 0, -5>  look_at <0, 0, 0> }\\n"
            "light point { location <0, 5, -5> }\\n"
            "sphere { center <0, 0, 0>  radius 1 }\\n"), width=8, height=6)
        print("scipy.linalg" in sys.modules)
        import numba
        @numba.njit
        def dot(a, b):
            return np.dot(a, b)
        print(float(dot(np.eye(2), np.ones(2))[0]))
        """)
    assert out.splitlines() == ["False", "1.0"], out


def test_the_default_thread_count_does_not_start_numbas_threading_layer():
    out = run("""
        import numba
        from numba.np.ufunc import parallel
        from lang.build import build_scene
        import renderer
        sc = build_scene("camera { location <0, 0, -5>  look_at <0, 0, 0> }\\n"
                         "sphere { center <0, 0, 0>  radius 1 }\\n")
        img = renderer.render(sc, width=8, height=6)
        print(img.stats["threads"] == numba.config.NUMBA_NUM_THREADS, parallel._is_initialized)
        numba.set_num_threads(1)  # starts the layer; the renderer follows it from then on
        print(renderer.render(sc, width=8, height=6).stats["threads"])
        """)
    assert out.splitlines() == ["True False", "1"], out


def test_the_render_command_turns_the_garbage_collector_back_on(tmp_path):
    """`whitted render` keeps the cyclic collector off only while it starts up (and on a
    scene error too): run in-process, it leaves collection on."""
    scene = tmp_path / "s.scene"
    scene.write_text("camera { location <0, 0, -5>  look_at <0, 0, 0> }\n"
                     "sphere { center <0, 0, 0>  radius 1 }\n")
    bad = tmp_path / "bad.scene"
    bad.write_text("sphere { radius }\n")
    out = run(f"""
        import gc
        from lang.cli import main
        r1 = main(["render", {str(scene)!r}, "-o", {str(tmp_path / "o.png")!r}, "--quiet"])
        on1 = gc.isenabled()
        r2 = main(["render", {str(bad)!r}, "-o", {str(tmp_path / "b.png")!r}, "--quiet"])
        print(r1, on1, r2, gc.isenabled())
        """)
    assert out.splitlines()[-1] == "0 True 1 True", out
