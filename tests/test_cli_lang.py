"""The `whitted` command line: check, ir and fmt, exit codes, help, and no tracebacks."""

import json
import os
import subprocess
import sys

import pytest

GOOD = """settings { image 64 48 }
camera { location <0, 1, -5> look_at 0 }
light point { location <2, 5, -3> }
sphere { center 0 radius 1 material { pigment rgb <1, 0, 0> } }
"""


def whitted(*args):
    return subprocess.run([sys.executable, "-m", "lang.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


@pytest.fixture
def good(tmp_path):
    path = tmp_path / "good.scene"
    path.write_text(GOOD)
    return path


def test_check_summarises(good):
    r = whitted("check", good)
    assert r.returncode == 0, r.stderr
    assert "objects    1 (1 sphere)" in r.stdout and "lights     1 (1 point)" in r.stdout
    assert "features   light_point, sphere" in r.stdout


def test_ir_is_stable_json(good):
    a, b = whitted("ir", good), whitted("ir", good)
    assert a.returncode == 0 and a.stdout == b.stdout
    data = json.loads(a.stdout)
    assert data["type"] == "Scene" and data["objects"][0]["shape"]["type"] == "Sphere"
    assert data["features"] == ["light_point", "sphere"]


def test_fmt_round_trips(good, tmp_path):
    r = whitted("fmt", good)
    assert r.returncode == 0
    again = tmp_path / "again.scene"
    again.write_text(r.stdout)
    assert whitted("fmt", again).stdout.splitlines()[1:] == r.stdout.splitlines()[1:]


def test_scene_error_exits_1_without_traceback(tmp_path):
    bad = tmp_path / "bad.scene"
    bad.write_text("sphere { center 0 raduis 1 }\n")
    r = whitted("check", bad)
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr == (f"{bad}:1:19: unknown parameter 'raduis' in sphere; did you mean "
                        "'radius'?\n  sphere { center 0 raduis 1 }\n                    ^\n")


def test_missing_file_exits_1(tmp_path):
    r = whitted("check", tmp_path / "none.scene")
    assert r.returncode == 1 and "file not found" in r.stderr and "Traceback" not in r.stderr


def test_usage_errors_exit_2():
    assert whitted().returncode == 2
    assert whitted("frobnicate").returncode == 2
    assert whitted("check").returncode == 2


def test_help():
    r = whitted("--help")
    assert r.returncode == 0 and "check" in r.stdout and "fmt" in r.stdout
    r = whitted("check", "--help")
    assert r.returncode == 0 and "FILE" in r.stdout


def test_check_warns_about_pov_ray_pitfalls(tmp_path):
    path = tmp_path / "pitfalls.scene"
    path.write_text("light point { location <0, 5, 0> fade_distance 2 }\n"
                    "light area { location <0, 5, 0> axis1 x axis2 z samples 3 3 jitter }\n"
                    "sphere { center 0 radius 1 material { pigment rgbf 1\n"
                    "  interior { ior 1.5 fade_distance 1 } } }\n")
    r = whitted("check", path)
    assert r.returncode == 0
    lines = r.stderr.splitlines()
    assert len(lines) == 3 and all(line.startswith(f"warning: {path}:") for line in lines)
    assert ":1:1: light fade_distance has no effect without fade_power" in lines[0]
    assert ":2:1: area-light jitter" in lines[1]
    assert ":4:3: interior fade_distance without fade_power" in lines[2]
    assert whitted("check", tmp_path.parent / "none.scene").returncode == 1


@pytest.mark.parametrize("setting, expected", [(None, "False"), ("1", "True")])
def test_commands_do_not_ask_for_huge_pages_unless_numpy_is_told_to(tmp_path, setting,
                                                                    expected):
    """(lang/cli.py _small_pages: huge page requests made fresh arrays 4x slower to fill
    on the machines whitted is measured on.) NUMPY_MADVISE_HUGEPAGE, numpy's own setting,
    is left to numpy."""
    (tmp_path / "s.scene").write_text("sphere { center <0, 0, 0> radius 1 }\n")
    env = {k: v for k, v in os.environ.items() if k != "NUMPY_MADVISE_HUGEPAGE"}
    if setting is not None:
        env["NUMPY_MADVISE_HUGEPAGE"] = setting
    code = ("import sys; import numpy as np; from lang import cli; "
            "m = (getattr(np, '_core', None) or np.core).multiarray; "
            "cli.main(['check', sys.argv[1]]); print(m._get_madvise_hugepage())")
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "s.scene")], env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split()[-1] == expected
