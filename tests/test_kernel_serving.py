"""Serving a scene from a compiled kernel with more features: the same image bit for bit,
the cost model's choice, ready records, and the one-at-a-time background compile."""

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import TINY_SCENE
import lang
from renderer import render, specialise
from renderer import pack as P

SCENE = TINY_SCENE
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _forget(scene, group="rows"):
    """Drop the ready record of the scene's own kernel (not its machine code)."""
    flags = specialise.flags_for(P.pack(scene, 8, 6, False))
    specialise._ready_path(specialise.kernel_name(flags), group).unlink(missing_ok=True)
    return flags


@pytest.mark.parametrize("source", ["tiny", "classic", "csg"])
def test_a_superset_kernel_renders_the_same_image_bit_for_bit(source, monkeypatch):
    monkeypatch.setattr(specialise, "compile_estimate", lambda group: 1e9)  # always serve
    scene = (lang.parse_text(SCENE) if source == "tiny" else
             lang.parse_file(os.path.join(ROOT, "examples", f"{source}.scene")))
    render(scene, width=16, height=12, kernel="all")  # compiled, and recorded ready
    exact = render(scene, width=64, height=48, kernel="exact")
    _forget(scene)
    served = render(scene, width=64, height=48)
    assert served.stats["kernel_served"] == "superset", served.stats["kernel_decision"]
    assert served.stats["kernel"] != exact.stats["kernel"]
    assert np.array_equal(served.rgb, exact.rgb)
    assert np.array_equal(served.alpha, exact.alpha)
    assert np.array_equal(served.object_ids, exact.object_ids)
    assert served.stats["rays"] == exact.stats["rays"]


def test_the_cost_model_compiles_the_exact_kernel_when_it_repays(monkeypatch):
    scene = lang.parse_text(SCENE)
    render(scene, width=16, height=12, kernel="all")
    _forget(scene)
    monkeypatch.setattr(specialise, "compile_estimate", lambda group: 0.0)
    img = render(scene, width=32, height=24)
    assert img.stats["kernel_served"] == "exact"
    assert "compiling it now" in img.stats["kernel_decision"]
    _forget(scene)
    monkeypatch.setattr(specialise, "compile_estimate", lambda group: 1e9)
    img = render(scene, width=32, height=24)
    assert img.stats["kernel_served"] == "superset" and "probe" in img.stats["times"]


def test_ready_records_of_other_sources_are_dropped():
    fake = specialise.cache_dir() / "whitted_kernel_00000000000000000000.rows.ready"
    fake.write_text(json.dumps({"flags": ["F_SPHERE"], "numba_cache_dir": "", "compile_s": 1}))
    list(specialise._ready_kernels("rows"))
    assert not fake.exists()


def test_ready_superset_picks_the_smallest_cover(tmp_path, monkeypatch):
    monkeypatch.setenv("WHITTED_CACHE_DIR", str(tmp_path))
    few = {k: k in ("F_SPHERE", "F_PLANE", "F_PHONG") for k in specialise.FLAGS}
    more = dict(few, F_BOX=True)
    for flags in (specialise.ALL_FLAGS, more):
        specialise.mark_ready(flags, "rows", 3.0)
        (tmp_path / specialise.kernel_name(flags)).mkdir()
        (tmp_path / specialise.kernel_name(flags) / "__init__.py").write_text("# stand-in\n")
    assert specialise.ready_superset(few, "rows") == more
    assert specialise.ready_superset(dict(few, F_TORUS=True), "rows") == specialise.ALL_FLAGS
    assert specialise.ready_superset(few, "adaptive") is None
    assert specialise.compile_estimate("rows") == 3.0  # the all-features kernel's excluded


def test_one_background_compile_at_a_time(monkeypatch):
    monkeypatch.setenv("WHITTED_BACKGROUND_COMPILE", "1")
    scene = lang.parse_text(SCENE)
    flags = _forget(scene)
    lock = specialise.cache_dir() / "background-compile.lock"
    lock.unlink(missing_ok=True)
    assert specialise.compile_in_background(flags, "rows")
    assert lock.exists() and not specialise.compile_in_background(flags, "rows")
    deadline = time.monotonic() + 600
    while lock.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not lock.exists(), "the background compile did not finish"
    assert specialise.is_ready(flags, "rows")


def test_a_kernel_compiled_earlier_in_the_process_records_no_compile_time():
    scene = lang.parse_text(SCENE)
    render(scene, width=16, height=12, kernel="exact")
    again = render(scene, width=16, height=12, kernel="exact")
    assert again.stats["kernel_compiled"] is False


def test_background_compiles_are_off_in_tests_and_can_be_turned_off():
    assert not specialise.background_enabled()  # conftest turns them off
    r = subprocess.run([sys.executable, "-c", "from renderer import specialise; "
                        "print(specialise.background_enabled())"], capture_output=True,
                       text=True, env={**os.environ, "WHITTED_BACKGROUND_COMPILE": "off"})
    assert r.stdout.strip() == "False"


@pytest.mark.skipif(not hasattr(os, "SCHED_IDLE"), reason="SCHED_IDLE is Linux's")
def test_a_background_compile_runs_only_on_idle_cores():
    """specialise._lowest_priority, as the detached compile calls it: Linux's SCHED_IDLE, so
    the render that started it keeps both cores."""
    code = ("import os; from renderer.specialise import _lowest_priority; _lowest_priority(); "
            "print(os.sched_getscheduler(0) == os.SCHED_IDLE)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=ROOT, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "True", r.stderr
