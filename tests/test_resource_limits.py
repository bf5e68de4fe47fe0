"""Inputs that would run away with memory are refused before anything is allocated, and
values a format cannot hold are clamped with a warning, never written as inf or NaN."""

import json
import struct
import subprocess
import sys
import time
import zlib

import numpy as np
import pytest

from renderer import memory

SCENE = """// a tiny scene (the golden machinery's, so its kernel is shared)
settings { image 80 60 }
camera { location <0, 1, -4> look_at <0, 0.5, 0> angle 40 }
light point { location <-3, 5, -4> LIGHT }
plane { normal y offset 0 material { pigment rgb 0.6 } }
sphere { center <0, 0.7, 0> radius 0.7 material { pigment rgb <0.9, 0.3, 0.2> finish { phong 0.5 } } }
"""


def whitted(*args):
    return subprocess.run([sys.executable, "-m", "lang.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=600)


def _scene(tmp_path, light="", settings=""):
    p = tmp_path / "s.scene"
    p.write_text(SCENE.replace("LIGHT", light).replace("image 80 60", "image 80 60 " + settings))
    return p


def _one_line(stderr):
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


def test_an_image_that_cannot_fit_is_refused_at_once(tmp_path):
    """A row so long that not even a band of one fits (larger images are streamed in bands:
    tests/test_bands.py)."""
    t = time.perf_counter()
    r = whitted("render", _scene(tmp_path), "-o", tmp_path / "a.png", "--width", 10 ** 10,
                "--height", 100, "--quiet")
    assert r.returncode == 1
    line = _one_line(r.stderr)
    assert "cannot render 10000000000x100 in bands of 1 row:" in line
    assert "B of memory and" in line
    assert time.perf_counter() - t < 30 and not (tmp_path / "a.png").exists()


@pytest.mark.parametrize("size", [(100000, 100000), (32768, 32768)])
def test_an_image_larger_than_memory_goes_in_bands(size):
    """The sizes that used to end in a memory traceback, then in a refusal, are streamed
    in bands that fit a quarter of the memory available."""
    have = 24 * 10 ** 9
    rows = memory.band_rows_for(*size, available=have)
    assert rows is not None and 1 <= rows < size[1]
    assert memory.render_bytes(size[0], rows + 2) <= memory.BAND_SHARE * have
    memory.check_band(*size, rows, available=have)
    assert memory.band_rows_for(1000, 1000, available=have) is None  # whole where it fits


def test_the_memory_rule_uses_the_per_pixel_figures():
    need = memory.render_bytes(1000, 1000)
    assert need == 1_000_000 * max(memory.RENDER_BYTES_PER_PIXEL,
                                   memory.IMAGE_BYTES_PER_PIXEL + memory.WRITE_BYTES_PER_PIXEL)
    memory.check_render(1000, 1000, available=2 * need)
    with pytest.raises(memory.ImageTooLarge, match="1000x1000"):
        memory.check_render(1000, 1000, available=need)
    with pytest.raises(memory.ImageTooLarge, match=r"3x3 samples a pixel"):
        memory.check_povray(1000, 1000, 3, available=5 * 10 ** 8)
    memory.check_povray(1000, 1000, 1, available=5 * 10 ** 8)


def test_povray_refuses_an_image_that_cannot_fit_before_starting(tmp_path):
    t = time.perf_counter()
    r = whitted("povray", _scene(tmp_path), "-o", tmp_path / "a.png", "--width", 20000,
                "--height", 20000, "--aa", 3)
    assert r.returncode == 1 and "with POV-Ray: it needs about" in _one_line(r.stderr)
    assert time.perf_counter() - t < 30


def _png_header_only(path, width, height):
    """A PNG whose header claims width x height and holds one tiny IDAT: what a decoder
    sees of a 'texture bomb' before it decodes (the real one: 876 kB, 30000 x 30000)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(
            ">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
                     + chunk(b"IDAT", zlib.compress(b"\0")) + chunk(b"IEND", b""))


def test_a_texture_bomb_is_refused_from_its_header(tmp_path):
    _png_header_only(tmp_path / "bomb.png", 30000, 30000)
    scene = tmp_path / "t.scene"
    scene.write_text(SCENE.replace("LIGHT", "").replace(
        "pigment rgb 0.6", 'pigment image_map { file "bomb.png" }'))
    t = time.perf_counter()
    r = whitted("render", scene, "-o", tmp_path / "a.png", "--quiet")
    assert r.returncode == 1
    line = r.stderr.splitlines()[0]
    assert "t.scene:5:" in line and "30000x30000" in line and "limit" in line
    assert "Traceback" not in r.stderr and time.perf_counter() - t < 30


def test_a_half_float_exr_never_holds_inf(tmp_path):
    from renderer.image import HALF_MAX, load_image
    r = whitted("render", _scene(tmp_path, light="color rgb 1e6"), "-o", tmp_path / "a.exr",
                "--quiet")
    assert r.returncode == 0 and "exceed half float's largest" in _one_line(r.stderr)
    pixels, _ = load_image(tmp_path / "a.exr")
    assert np.all(np.isfinite(pixels)) and pixels.max() == HALF_MAX


def test_values_beyond_float32_are_counted_and_clamped(tmp_path):
    from renderer.image import load_image
    r = whitted("render", _scene(tmp_path, settings="ambient_light 1e308"), "-o",
                tmp_path / "a.exr", "--float", "--quiet", "--stats-json", tmp_path / "s.json")
    assert r.returncode == 0 and "float32's range" in _one_line(r.stderr)
    stats = json.loads((tmp_path / "s.json").read_text())
    assert stats["clamped_values"] > 0 and stats["nonfinite_values"] == 0
    pixels, _ = load_image(tmp_path / "a.exr")
    assert np.all(np.isfinite(pixels))


def test_an_ordinary_render_reports_no_clamping(tmp_path):
    r = whitted("render", _scene(tmp_path), "-o", tmp_path / "a.exr", "--quiet",
                "--stats-json", tmp_path / "s.json")
    assert r.returncode == 0 and r.stderr == ""
    stats = json.loads((tmp_path / "s.json").read_text())
    assert stats["clamped_values"] == 0 and stats["nonfinite_values"] == 0
