"""Shared test options: `--update-goldens` rewrites the goldens that fail or are missing."""

import importlib.util
import os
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
