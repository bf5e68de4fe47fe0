"""Every example scene renders (small, through the all-features kernel) with no NaN, and the
`whitted render` command writes images and statistics."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import lang
from renderer import render

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.scene"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_renders_without_nan(path):
    scene = lang.parse_file(path)
    img = render(scene, width=48, height=36, kernel="all")
    assert img.stats["nan_samples"] == 0
    assert np.all(np.isfinite(img.rgb))
    if scene.objects:  # (an include-only kit has none)
        assert img.rgb.max() > 0.0  # something is lit or visible


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "lang.cli", "render", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd)


def test_cli_renders_png_exr_and_stats(tmp_path):
    src = next(p for p in EXAMPLES if p.stem == "classic")
    png, exr, js = tmp_path / "a.png", tmp_path / "a.exr", tmp_path / "s.json"
    r = _cli(src, "-o", png, "--width", 32, "--height", 24, "--aa", 1, "--stats",
             "--stats-json", js, "--kernel", "all", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert png.stat().st_size > 0 and "Camera rays" in r.stdout and "Time render" in r.stdout
    stats = json.loads(js.read_text())
    assert stats["nan_samples"] == 0 and stats["rays"]["camera"] == 32 * 24
    assert set(stats["times"]) >= {"parse", "pack", "compile", "render", "write"}
    r = _cli(src, "-o", exr, "--width", 32, "--height", 24, "--aa", 1, "--float", "--alpha",
             "--kernel", "all", cwd=tmp_path)
    assert r.returncode == 0, r.stderr and exr.stat().st_size > 0
    assert r.stderr == ""  # no progress bar when stderr is not a terminal


def test_cli_exit_codes(tmp_path):
    bad = tmp_path / "bad.scene"
    bad.write_text("sphere { radius }\n")
    r = _cli(bad, "-o", tmp_path / "x.png", cwd=tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stderr and "bad.scene:1" in r.stderr
    good = next(p for p in EXAMPLES if p.stem == "classic")
    r = _cli(good, "-o", tmp_path / "x.bmp", cwd=tmp_path)
    assert r.returncode == 2 and ".png, .tif" in r.stderr
    r = _cli(good, "-o", tmp_path / "x.png", "--float", cwd=tmp_path)
    assert r.returncode == 2
    mesh = tmp_path / "m.scene"
    mesh.write_text('mesh { file "nothing.obj" }\n')
    r = _cli(mesh, "-o", tmp_path / "x.png", cwd=tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stderr


def test_cli_writes_the_object_id_buffer(tmp_path):
    from renderer.image import load_image
    src = next(p for p in EXAMPLES if p.stem == "classic")
    ids = tmp_path / "ids.exr"
    r = _cli(src, "-o", tmp_path / "a.exr", "--width", 32, "--height", 24, "--aa", 1,
             "--ids", ids, "--kernel", "all", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    stored, _ = load_image(ids)
    direct = render(lang.parse_file(src), 32, 24, kernel="all",
                    antialias=lang.ir.Antialias("none")).object_ids
    assert np.array_equal(stored[:, :, 0].astype(np.int32), direct)
    assert _cli(src, "-o", tmp_path / "b.png", "--ids", tmp_path / "ids.png",
                cwd=tmp_path).returncode == 2
