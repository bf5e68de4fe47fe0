"""Start-up cost: rendering does not import scipy.linalg (Numba's BLAS probe, 0.2 s), and
Numba's linear algebra still works afterwards in the same process."""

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
