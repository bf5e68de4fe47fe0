"""Images rendered in bands of rows and streamed to their files (`render_bands`,
`image.image_stream`, `whitted render --band-rows`, and automatically where the whole image
would not fit in memory) are the images `render` gives, pixel for pixel, with the same ids
and statistics."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

import lang
from lang import ir
from renderer.image import load_image
from renderer.render import render, render_bands

EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "examples")

METHODS = [ir.Antialias("none"), ir.Antialias("grid", 2), ir.Antialias("pov", 3),
           ir.Antialias("pov", 3, 0.1), ir.Antialias("adaptive", 1, 0.1, 3)]


def _same_stats(a: dict, b: dict) -> list[str]:
    skip = {"times", "kernel_compiled", "kernel_served", "kernel_decision", "band_rows"}
    return [k for k in a if k not in skip and a[k] != b[k]]


@pytest.mark.parametrize("aa", METHODS, ids=lambda a: f"{a.method}{a.samples}-{a.threshold}")
def test_bands_are_the_whole_render(aa):
    """Every anti-aliasing method (method 1's second pass compares with the rows above and
    below a band; method 2 shares the corner row between bands), bands of 1, 7 and more
    rows than the image, on 1 and 2 threads: the same pixels, ids and counts."""
    sc = lang.parse_file(os.path.join(EXAMPLES, "csg.scene"))
    for threads in (1, 2):
        whole = render(sc, 96, 61, antialias=aa, threads=threads, kernel="all")
        for rows in (1, 7, 100):
            bands = list(render_bands(sc, rows, 96, 61, antialias=aa, threads=threads,
                                      kernel="all"))
            assert len(bands) == -(-61 // rows)
            for name in ("rgb", "alpha", "object_ids"):
                got = np.concatenate([getattr(b, name) for b in bands])
                np.testing.assert_array_equal(got, getattr(whole, name))
            assert _same_stats(whole.stats, bands[-1].stats) == []
            assert bands[-1].stats["band_rows"] == rows


def whitted(*args, env=None):
    return subprocess.run([sys.executable, "-m", "lang.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=600,
                          env={**os.environ, **(env or {})})


@pytest.mark.parametrize("out, opts", [
    ("a.png", ()), ("a.png", ("--bits", "16")), ("a.png", ("--alpha",)), ("a.tif", ()),
    ("a.ppm", ()), ("a.jpg", ()), ("a.exr", ()), ("a.exr", ("--float", "--alpha")),
    ("a.hdr", ()),
])
def test_a_streamed_file_is_the_whole_one(tmp_path, out, opts):
    scene = os.path.join(EXAMPLES, "classic.scene")
    common = ("--width", 90, "--height", 50, "--quiet", "--kernel", "all", *opts)
    whole, streamed = tmp_path / f"whole-{out}", tmp_path / f"band-{out}"
    r = whitted("render", scene, "-o", whole, *common, "--ids", tmp_path / "w.exr",
                "--stats-json", tmp_path / "w.json")
    assert r.returncode == 0, r.stderr
    r = whitted("render", scene, "-o", streamed, *common, "--band-rows", 6, "--ids",
                tmp_path / "b.exr", "--stats-json", tmp_path / "b.json")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    a, info_a = load_image(whole)
    b, info_b = load_image(streamed)
    np.testing.assert_array_equal(a, b)
    assert info_a["channels"] == info_b["channels"] and info_a["format"] == info_b["format"]
    if out.endswith(".png"):
        assert whole.read_bytes() == streamed.read_bytes()
    np.testing.assert_array_equal(load_image(tmp_path / "w.exr")[0],
                                  load_image(tmp_path / "b.exr")[0])
    sa, sb = (json.loads((tmp_path / f).read_text()) for f in ("w.json", "b.json"))
    assert _same_stats(sa, sb) == [] and sb["band_rows"] == 6 and sa["band_rows"] is None
    assert sorted(p.name for p in tmp_path.iterdir() if ".tmp" in p.name) == []


def test_an_image_larger_than_memory_is_streamed_in_bands_that_fit(tmp_path):
    """With 40 MB to spare (WHITTED_MEMORY_AVAILABLE), a 1000x700 render (its buffers need
    84 MB whole) goes in bands of a quarter of that, and gives the same file."""
    scene = os.path.join(EXAMPLES, "classic.scene")
    common = ("--width", 1000, "--height", 700, "--quiet", "--kernel", "all")
    r = whitted("render", scene, "-o", tmp_path / "whole.png", *common)
    assert r.returncode == 0, r.stderr
    r = whitted("render", scene, "-o", tmp_path / "band.png", *common, "--stats-json",
                tmp_path / "s.json", env={"WHITTED_MEMORY_AVAILABLE": str(40 * 10 ** 6)})
    assert r.returncode == 0, r.stderr
    rows = json.loads((tmp_path / "s.json").read_text())["band_rows"]
    assert rows == 40 * 10 ** 6 // 4 // (1000 * 120) - 2  # (2 rows around each band)
    assert (tmp_path / "whole.png").read_bytes() == (tmp_path / "band.png").read_bytes()


def test_a_row_that_cannot_fit_is_refused_at_once(tmp_path):
    t = time.perf_counter()
    r = whitted("render", os.path.join(EXAMPLES, "classic.scene"), "-o", tmp_path / "a.png",
                "--width", 2 * 10 ** 9, "--height", 4, "--quiet")
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "cannot render 2000000000x4 in bands of" in r.stderr and "B of memory" in r.stderr
    assert time.perf_counter() - t < 30 and not (tmp_path / "a.png").exists()


def test_a_memory_figure_that_is_not_a_number_is_a_usage_error(tmp_path):
    r = whitted("render", os.path.join(EXAMPLES, "classic.scene"), "-o", tmp_path / "a.png",
                env={"WHITTED_MEMORY_AVAILABLE": "lots"})
    assert r.returncode == 2 and "WHITTED_MEMORY_AVAILABLE must be a number of bytes" in r.stderr
