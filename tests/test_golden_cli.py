"""`whitted golden check/update` on a user's folder, and `pytest --update-goldens`'s rules:
a missing golden is written and fails; a changed render fails with artefacts and a report;
update rewrites only what fails."""

import subprocess
from pathlib import Path
import sys

import numpy as np
import pytest

from conftest import needs_povray
from renderer import golden

SCENE = """// a tiny scene for the golden machinery
settings { image 80 60 }
camera { location <0, 1, -4> look_at <0, 0.5, 0> angle 40 }
light point { location <-3, 5, -4> }
plane { normal y offset 0 material { pigment rgb 0.6 } }
sphere { center <0, 0.7, 0> radius 0.7 material { pigment rgb <0.9, 0.3, 0.2> finish { phong 0.5 } } }
"""


def whitted(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "lang.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


def test_golden_difference_rule():
    a = np.zeros((100, 100, 3), np.float32)
    assert golden.golden_difference(a, a)["passed"]
    b = a.copy()
    b[0, 0, 0] = 0.011  # one pixel, under the hard limit, within the 0.02 % share? no: 0.01 %
    assert golden.golden_difference(a, b)["passed"]
    b[0, 1, 0] = 0.005
    b[0, 2, 0] = 0.005  # three pixels over 0.004: 0.03 % > 0.02 %
    assert not golden.golden_difference(a, b)["passed"]
    c = a.copy()
    c[5, 5, 1] = 0.013  # any pixel over 0.012 fails
    assert not golden.golden_difference(a, c)["passed"]


def test_scene_limits_need_a_reason():
    text = "// compare: max_p99=4.5 max_over=0.01 -- caustic-free glass edge sampling\n"
    limits = golden.scene_limits(text)
    assert limits.max_p99 == 4.5 and limits.max_share_over_2_3 == 0.01
    with pytest.raises(ValueError, match="physical reason"):
        golden.scene_limits("// compare: max_p99=4.5\n")


def test_check_and_update_cycle_without_povray(tmp_path):
    (tmp_path / "ball.scene").write_text(SCENE)
    (tmp_path / "lib.scene").write_text("material red { pigment rgb <1, 0, 0> }\n")  # skipped
    art = tmp_path / "art"
    first = whitted("golden", "check", tmp_path, "--no-povray", "--artefacts", art)
    assert first.returncode == 1 and "no golden ball.ours.exr" in first.stdout
    assert "lib" not in first.stdout
    assert not (tmp_path / "ball.ours.exr").exists()  # check writes nothing there
    written = whitted("golden", "update", tmp_path, "--no-povray", "--artefacts", art)
    assert written.returncode == 1 and "no golden; wrote ball.ours.exr" in written.stdout
    assert (tmp_path / "ball.ours.exr").exists()
    second = whitted("golden", "check", tmp_path, "--no-povray", "--artefacts", art)
    assert second.returncode == 0, second.stdout + second.stderr
    assert "1 passed, 0 failed" in second.stdout
    # Change the scene: the render no longer matches its golden.
    (tmp_path / "ball.scene").write_text(SCENE.replace("0.9, 0.3, 0.2", "0.2, 0.3, 0.9"))
    third = whitted("golden", "check", tmp_path, "--no-povray", "--artefacts", art)
    assert third.returncode == 1 and "differs from our golden" in third.stdout
    report = (art / "report.html").read_text()
    assert "ball" in report and "http" not in report  # works offline
    for name in ("ours.png", "reference.png", "delta_e.png", "stats.json"):
        assert (art / "ball" / name).exists(), name
    update = whitted("golden", "update", tmp_path, "--no-povray", "--artefacts", art)
    assert update.returncode == 0 and "golden updated" in update.stdout
    assert whitted("golden", "check", tmp_path, "--no-povray").returncode == 0


@needs_povray
def test_check_with_povray(tmp_path):
    (tmp_path / "ball.scene").write_text(SCENE)
    whitted("golden", "update", tmp_path)
    r = whitted("golden", "check", tmp_path, "--artefacts", tmp_path / "art")
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "ball.povray.exr").exists()
    assert "mean " in r.stdout and "shift " in r.stdout


def test_the_examples_goldens_are_checkable_from_the_command_line(tmp_path):
    """The documented command (README, Validation) on one example, copied with its goldens
    into a folder of its own (every example would compile a kernel each: minutes in CI)."""
    import shutil
    root = Path(__file__).resolve().parents[1]
    (tmp_path / "examples").mkdir()
    (tmp_path / "goldens").mkdir()
    shutil.copy(root / "examples" / "classic.scene", tmp_path / "examples")
    for which in ("ours", "povray"):
        shutil.copy(root / "goldens" / f"example-classic.{which}.exr", tmp_path / "goldens")
    r = whitted("golden", "check", tmp_path / "examples", "--goldens", tmp_path / "goldens",
                "--prefix", "example-", "--width", 160, "--height", 120, "--no-povray",
                "--artefacts", tmp_path / "art")
    assert r.returncode == 0 and "PASS  example-classic" in r.stdout, r.stdout + r.stderr
    assert sorted(p.name for p in (tmp_path / "goldens").iterdir()) == [
        "example-classic.ours.exr", "example-classic.povray.exr"]  # nothing written


def test_usage_errors(tmp_path):
    assert whitted("golden", "check", tmp_path / "none").returncode == 2
    assert whitted("golden", "check", tmp_path).returncode == 2  # no scenes
