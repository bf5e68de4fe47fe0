"""The shadow cache (renderer/kernel/traverse.py `shadow_pass`, POV-Ray's): a shadow ray
first tests the item that wholly blocked the last ray towards its light. It must change no
image and no count but the work done: with it off (`pack.S_SHADOW_CACHE` 0) every pixel, id
and ray count is the same. Kernels with CSG have no cache (kernel/lights.py `shadow_cache`),
so the scene has none and gets its own kernel."""

from __future__ import annotations

import numpy as np

import lang
import renderer
from renderer import pack as P

RENDER = {"kernel": "exact"}  # the all-features kernel has CSG, so no cache


def _scene() -> str:
    """Many items in a BVH (opaque, transparent with filter and transmit, transformed, an
    instanced mesh placed twice) under a point, an area, a spot and a parallel light."""
    objs = []
    rng = np.random.default_rng(7)
    for k in range(48):
        x, z = rng.uniform(-4, 4), rng.uniform(-1, 5)
        s = rng.uniform(0.2, 0.45)
        mat = ("pigment rgbf <0.9, 0.8, 0.6, 0.7>" if k % 5 == 0 else
               "pigment rgbt <0.4, 0.9, 0.5, 0.5>" if k % 7 == 0 else
               f"pigment rgb <{rng.uniform(0.2, 1):.3f}, 0.5, 0.6>")
        shape = (f"sphere {{ center <{x:.3f}, {s:.3f}, {z:.3f}>  radius {s:.3f}  {mat} }}"
                 if k % 3 == 0 else
                 f"box {{ corner1 <{-s:.3f}, 0, {-s:.3f}>  corner2 <{s:.3f}, {2 * s:.3f}, "
                 f"{s:.3f}>  rotate <0, {rng.uniform(0, 90):.1f}, 0>  "
                 f"translate <{x:.3f}, 0, {z:.3f}>  {mat} }}" if k % 3 == 1 else
                 f"cylinder {{ base <{x:.3f}, 0, {z:.3f}>  cap <{x:.3f}, {3 * s:.3f}, "
                 f"{z:.3f}>  radius {s / 2:.3f}  {mat} }}")
        objs.append(shape)
    return "\n".join([
        "settings { image 64 48  max_trace_level 5 }",
        "camera { location <0, 5, -7>  look_at <0, 0.5, 1.5>  angle 55 }",
        "light point { location <-5, 8, -4>  color rgb 0.6 }",
        "light area { location <3, 6, -2>  axis1 <1.5, 0, 0>  axis2 <0, 0, 1.5>"
        "  samples 3 3  color rgb 0.4 }",
        "light spot { location <0, 7, 2>  point_at <0, 0, 2>  color rgb 0.5"
        "  radius 20  falloff 30 }",
        "light parallel { location <6, 3, 6>  point_at <0, 0, 0>  color rgb 0.3 }",
        "plane { normal y  offset 0  pigment rgb 0.8 }",
        "object gem = mesh { vertices { <0, 1, 0>, <0.6, 0, 0>, <0, 0, 0.6>, <-0.6, 0, 0>,"
        " <0, 0, -0.6> } faces { <0, 1, 2>, <0, 2, 3>, <0, 3, 4>, <0, 4, 1>, <1, 3, 2>,"
        " <1, 4, 3> } }",
        "use gem { translate <-1.5, 0, -1.2>  pigment rgb <0.3, 0.4, 0.9> }",
        "use gem { rotate <0, 30, 0>  scale 1.3  translate <-2.8, 0, 0.5>"
        "  pigment rgbf <0.8, 0.9, 1, 0.8> }",
        *objs])


_PACK = P.pack


def _render(scene, cache: bool, monkeypatch, threads=None):
    def pack_with(*args, **kw):
        S = _PACK(*args, **kw)
        S.settings[P.S_SHADOW_CACHE] = 1.0 if cache else 0.0
        return S

    monkeypatch.setattr(P, "pack", pack_with)
    return renderer.render(scene, threads=threads, **RENDER)


def test_the_shadow_cache_changes_no_image(monkeypatch):
    scene = lang.parse_text(_scene())
    on = _render(scene, True, monkeypatch)
    off = _render(scene, False, monkeypatch)
    assert np.array_equal(on.rgb, off.rgb)
    assert np.array_equal(on.alpha, off.alpha)
    assert np.array_equal(on.object_ids, off.object_ids)
    assert on.stats["rays"] == off.stats["rays"]
    # ... and it is used: rays it answers skip the BVH walk.
    assert on.stats["shadow_cache_hits"] > 500 and off.stats["shadow_cache_hits"] == 0
    assert on.stats["bvh_nodes_visited"] < off.stats["bvh_nodes_visited"]


def test_the_shadow_cache_counts_the_same_on_any_threads(monkeypatch):
    """The cache is emptied at the start of each row, so which rows a thread traced before
    changes no count."""
    scene = lang.parse_text(_scene())
    one = _render(scene, True, monkeypatch, threads=1)
    two = _render(scene, True, monkeypatch, threads=2)
    assert np.array_equal(one.rgb, two.rgb)
    for key in ("shadow_cache_hits", "bvh_nodes_visited", "tests", "rays"):
        assert one.stats[key] == two.stats[key], key
