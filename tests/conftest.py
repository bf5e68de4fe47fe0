"""Shared test options: `--update-goldens` rewrites the goldens that fail or are missing."""

import importlib.util
import os
import re
import shutil
import sys
from pathlib import Path

import pytest

# No detached kernel compiles while tests run (they would take the cores the tests time and
# outlive the session); tests/test_kernel_serving.py turns them on where it tests them.
os.environ["WHITTED_BACKGROUND_COMPILE"] = "0"
# Nor warm render servers (lang/warm.py): every CLI run is its own process, as tests expect
# of it; tests/test_warm.py turns them on and stops the one it starts.
os.environ["WHITTED_SERVER"] = "0"


# Tests that render with the all-features kernel (`kernel="all"`, `--kernel all`), which
# most of them share so that one compile serves many feature sets.
_ALL_KERNEL = re.compile(r"""kernel\W{1,6}all\b""")


PREWARM_WAIT_S = 600  # at most this long for the other worker's group (then compile it)


def pytest_collection_finish(session):
    """Under pytest-xdist's two workers (pyproject's addopts), the all-features kernel's two
    groups of entry points are compiled at the start, one a worker and at the same time:
    gw0 the rows entry point, gw1 the adaptive ones; each worker then loads the other's from
    the shared Numba cache. Left to the tests, both workers compiled both groups, each when
    a test first needed it (8.6 min for the suite; see the README, Development). Only where
    a collected test module uses that kernel, so a run of a few files pays nothing."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")
    if worker not in ("gw0", "gw1"):
        return
    files = {item.path for item in session.items}
    if not any(_ALL_KERNEL.search(f.read_text(errors="replace")) for f in files):
        return
    import time
    from renderer import specialise
    from renderer.precompile import compile_kernel
    mine, theirs = ("rows", "adaptive") if worker == "gw0" else ("adaptive", "rows")
    compile_kernel(None, mine)
    # Then wait for the other worker's group: a test here that needed it first compiled it
    # again (146 s of one run) where waiting costs the difference of the two compiles.
    deadline = time.monotonic() + PREWARM_WAIT_S
    while not specialise.is_ready(specialise.ALL_FLAGS, theirs) and time.monotonic() < deadline:
        time.sleep(0.5)


def pytest_addoption(parser):
    parser.addoption("--update-goldens", action="store_true", default=False,
                     help="rewrite goldens that fail or are missing (missing ones still fail)")


@pytest.fixture(scope="session")
def update_goldens(request):
    return request.config.getoption("--update-goldens")


# A tiny scene shared by the CLI tests: its one kernel (plane, sphere, phong, a point light)
# is compiled once for all of them.
TINY_SCENE = """// a tiny scene (the golden machinery's, so its kernel is shared)
settings { image 80 60 }
camera { location <0, 1, -4> look_at <0, 0.5, 0> angle 40 }
light point { location <-3, 5, -4> }
plane { normal y offset 0 material { pigment rgb 0.6 } }
sphere { center <0, 0.7, 0> radius 0.7 material { pigment rgb <0.9, 0.3, 0.2> finish { phong 0.5 } } }
"""


def load_bench(name: str):
    """A script of bench/ (not a package) imported as a module, for its tests."""
    path = Path(__file__).resolve().parents[1] / "bench" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"whitted_bench_{name}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def have_povray() -> bool:
    return shutil.which("povray") is not None


needs_povray = pytest.mark.skipif(not have_povray(), reason="POV-Ray 3.7 is not installed "
                                  "(apt-get install -y povray)")
