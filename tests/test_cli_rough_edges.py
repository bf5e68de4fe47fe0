"""Rough edges a new user met: one dimension keeps the aspect ratio, the image formats POV-Ray
users expect, a file that places no objects, render() given a path, and messages that speak
of what the user asked for."""

import json
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from conftest import TINY_SCENE
from lang import parse_text
from lang.imagesize import image_size
from renderer.image import Image, load_image

SCENE = TINY_SCENE


def whitted(*args):
    return subprocess.run([sys.executable, "-m", "lang.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=600)


@pytest.fixture
def scene(tmp_path):
    p = tmp_path / "s.scene"
    p.write_text(SCENE)
    return p


def test_one_dimension_keeps_the_aspect_ratio():
    s = parse_text(SCENE.replace("image 80 60", "image 640 360")).settings
    assert image_size(s, 100, None) == (100, 56)
    assert image_size(s, None, 90) == (160, 90)
    assert image_size(s, 30, 40) == (30, 40) and image_size(s) == (640, 360)
    assert image_size(s, 1, None) == (1, 1)  # never zero


def test_render_and_pov_keep_the_aspect_ratio(scene, tmp_path):
    r = whitted("render", scene, "-o", tmp_path / "a.png", "--width", 100, "--quiet",
                "--stats-json", tmp_path / "s.json")
    assert r.returncode == 0, r.stderr
    stats = json.loads((tmp_path / "s.json").read_text())
    assert (stats["width"], stats["height"]) == (100, 75)
    r = whitted("pov", scene, "--height", 30)
    assert r.returncode == 0 and "pass +W40 +H30" in r.stdout  # 40x30


@pytest.mark.parametrize("ext,kw", [(".tif", {}), (".tif", {"bits": 16}), (".ppm", {}),
                                    (".ppm", {"bits": 16}), (".jpg", {}), (".hdr", {})])
def test_other_formats_hold_the_image(tmp_path, ext, kw):
    y, x = np.mgrid[0:48, 0:64]
    rgb = np.dstack([x / 80.0, y / 60.0, 0.25 + 0 * x]).astype(np.float32)  # smooth
    img = Image(rgb, np.ones((48, 64), np.float32), np.zeros((48, 64), np.int32))
    back, info = load_image(img.save(tmp_path / f"a{ext}", **kw))
    tolerance = {".jpg": 0.04, ".hdr": 0.01}.get(ext, 0.005 if kw.get("bits") != 16 else 1e-4)
    assert back.shape == (48, 64, 3)
    assert np.abs(back - rgb).max() <= tolerance, (ext, np.abs(back - rgb).max())


def test_other_formats_are_written_atomically_on_a_failing_disk(tmp_path):
    for ext in (".tif", ".jpg", ".hdr", ".ppm"):
        target = tmp_path / f"a{ext}"
        target.write_bytes(b"old")
        code = f"""
            import resource, signal, numpy as np
            from renderer.image import Image
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            rng = np.random.default_rng(1)
            img = Image(rng.random((300, 400, 3), dtype=np.float32),
                        np.ones((300, 400), np.float32), np.zeros((300, 400), np.int32))
            resource.setrlimit(resource.RLIMIT_FSIZE, (20000, 20000))
            img.save({str(target)!r})
        """
        r = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                           text=True, timeout=120)
        assert r.returncode != 0 and "ImageWriteError" in r.stderr, (ext, r.stderr)
        assert target.read_bytes() == b"old"
        assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]


def test_formats_without_alpha_or_bits_are_usage_errors(scene, tmp_path):
    for args in (("x.jpg", "--alpha"), ("x.ppm", "--alpha"), ("x.jpg", "--bits", "16"),
                 ("x.hdr", "--float"), ("x.bmp",)):
        r = whitted("render", scene, "-o", tmp_path / args[0], *args[1:], "--quiet")
        assert r.returncode == 2, (args, r.stderr)


def test_a_file_that_places_no_objects_says_so(tmp_path):
    lib = tmp_path / "lib.scene"
    lib.write_text("let R = 1\nmaterial m { pigment rgb 1 }\n")
    r = whitted("render", lib, "-o", tmp_path / "a.png")
    assert r.returncode == 1 and "places no objects" in r.stderr
    assert not (tmp_path / "a.png").exists()


def test_render_takes_a_path_or_says_what_it_takes(scene):
    from renderer import render
    img = render(str(scene), width=20)
    assert (img.width, img.height) == (20, 15)
    with pytest.raises(TypeError, match="lang.ir.Scene"):
        render(42)


def test_povray_timeout_names_the_size_asked_for(scene, tmp_path):
    if shutil.which("povray") is None:
        pytest.skip("POV-Ray 3.7 is not installed (apt-get install -y povray)")
    r = whitted("povray", scene, "-o", tmp_path / "a.png", "--width", "2000", "--height",
                "1500", "--aa", "2", "--timeout", "0.5")
    assert r.returncode == 1
    assert "(2000x1500, 2x2 samples a pixel)" in r.stderr and "4000x3000" not in r.stderr
