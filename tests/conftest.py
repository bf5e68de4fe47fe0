"""Shared test options: `--update-goldens` rewrites the goldens that fail or are missing."""

import os
import shutil

import pytest

# No detached kernel compiles while tests run (they would take the cores the tests time and
# outlive the session); tests/test_kernel_serving.py turns them on where it tests them.
os.environ["WHITTED_BACKGROUND_COMPILE"] = "0"


def pytest_addoption(parser):
    parser.addoption("--update-goldens", action="store_true", default=False,
                     help="rewrite goldens that fail or are missing (missing ones still fail)")


@pytest.fixture(scope="session")
def update_goldens(request):
    return request.config.getoption("--update-goldens")


def have_povray() -> bool:
    return shutil.which("povray") is not None


needs_povray = pytest.mark.skipif(not have_povray(), reason="POV-Ray 3.7 is not installed "
                                  "(apt-get install -y povray)")
