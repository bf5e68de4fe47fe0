"""The prism (POV-Ray's, with straight edges): how the language reads it, the parity of its
pieces against an independent even-odd test, rays through the pieces' shared edges, open
prisms, and its translation. Its renders are checked against POV-Ray by
goldens/prism.scene and goldens/prism_csg.scene (tests/test_validation.py)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import lang
from lang import ir
from lang.errors import SceneError
from lang.fmt import format_scene
from lang.pov import to_pov
from renderer.kernel.scratch import W_HIT_PRIM, W_HIT_T, W_NODE_VAL
from renderer.pack import max_csg_leaves, pack
from renderer.shapes import prism
from renderer.stats import N_COUNTERS

from test_csg import FRAME, HEXAGON, STAR, K, kept
from test_intersect import prism_inside
from test_render_helpers import obj, scene

SCENE = """camera {{ location <0, 3, -5> look_at <0, 0, 0> }}
prism {{ {body} }}
"""


def build(body: str) -> ir.Prism:
    return lang.parse_text(SCENE.format(body=body), "p.scene").objects[0].shape


def error(body: str) -> str:
    with pytest.raises(SceneError) as e:
        build(body)
    return str(e.value)


def test_the_language_reads_a_prism():
    p = build("height1 1 height2 -0.5 points { <0, 0>, <1, 0>, <0, 1>, <0, 0> } open")
    assert (p.height1, p.height2) == (-0.5, 1.0)  # POV-Ray swaps them too
    assert p.points == ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.0, 0.0))
    assert p.open and not p.conic
    assert build("conic_sweep height1 0.2 height2 1 points { <0, 0>, <1, 0>, <0, 1>, <0, 0> }"
                 ).conic


@pytest.mark.parametrize("body, message", [
    ("height1 0 height2 1 points { <0, 0>, <1, 0>, <0, 1> }",
     "the prism's outline is not closed: end it with its first point <0, 0> again"),
    ("height1 0 height2 1 points { <0, 0>, <1, 0>, <0, 1>, <0, 0>, <2, 2>, <3, 2>, <3, 3> }",
     "not closed: end it with its first point <2, 2> again"),
    ("height1 0 height2 0 points { <0, 0>, <1, 0>, <0, 1>, <0, 0> }",
     "prism has zero height: 'height1' equals 'height2' (0)"),
    ("height1 0 height2 1 points { <0, 0>, <1, 1>, <2, 2>, <0, 0> }",
     "degenerate prism: its points are collinear"),
    ("height1 0 height2 1 points { <0, 0>, <1, 0, 2>, <0, 1>, <0, 0> }",
     "a prism point is a vector <x, z> of two numbers, got 3 numbers"),
    ("height1 0 height2 1 points { <0, 0>, <0, 0> }", "a prism needs at least three points, got 2"),
    ("height1 0 points { <0, 0>, <1, 0>, <0, 1>, <0, 0> }", "prism is missing 'height2'"),
    ("linear_sweep linear_spline height1 0 height2 1 points { <0, 0>, <1, 0>, <0, 1>, <0, 0> }",
     "whitted's prism is POV-Ray's linear_sweep linear_spline"),
    ("quadratic_spline height1 0 height2 1 points { <0, 0>, <1, 0>, <0, 1>, <0, 0> }",
     "straight edges only"),
])
def test_errors_name_the_fix(body, message):
    assert message in error(body)


def test_edges_follow_povrays_reading_of_sub_outlines():
    edges = ir.prism_edges(FRAME)
    assert len(edges) == 8  # the step from the outer outline's close to the hole is no edge
    assert ((-1.0, -1.0), (-0.5, -0.5)) not in edges
    assert edges[3] == ((-1.0, 1.0), (-1.0, -1.0)) and edges[4] == ((-0.5, -0.5), (0.5, -0.5))


@pytest.mark.parametrize("points, conic, heights", [
    (FRAME, False, (-0.5, 0.7)), (STAR, False, (0.0, 1.0)), (STAR, True, (0.4, 1.2)),
    (FRAME, True, (-0.8, 0.6)), (HEXAGON, False, (-0.3, 0.3))])
def test_the_pieces_parity_is_the_even_odd_rule(points, conic, heights):
    shape = ir.Prism(*heights, points, conic)
    p, lo, hi = prism.parts(shape)
    rng = np.random.default_rng(5)
    pts = rng.uniform(-1.6, 1.6, (4000, 3))
    n_in = 0
    for x in pts:
        x = tuple(map(float, x))
        inside = [bool(prism.inside(p, k, x)) for k in range(len(p))]
        for k, ins in enumerate(inside):  # each piece lies within its bounds
            if ins:
                assert np.all(np.array(x) >= lo[k] - 1e-12) and np.all(np.array(x) <= hi[k] + 1e-12)
        parity = sum(inside) % 2 == 1
        assert parity == prism_inside(shape, x), (x, inside)
        n_in += parity
    assert n_in > 50


def closest(S, W, o, d):
    return K.closest_hit(S, o, d, 0.0, 1e9, 0, -1, W, np.zeros(N_COUNTERS, np.int64), 0)


def test_rays_through_the_pieces_shared_edges_hit_the_cap():
    """Straight down onto a hexagonal prism: rays through the fan's apex, along its inner
    edges to every corner and through the corners' neighbourhood all hit the top cap (t = 4),
    and rays outside the outline miss."""
    shape = ir.Prism(0.0, 1.0, HEXAGON)
    S = pack(scene([obj(shape)]))
    W = K.make_work(S, max_csg_leaves(S))
    apex = prism.parts(shape)[0][0, 0:2]
    corners = np.array(HEXAGON[:-1])
    targets = [apex] + [apex + f * (c - apex) for c in corners
                        for f in (1e-9, 0.1, 0.25, 1 / 3, 0.5, 0.7, 0.999999)]
    rng = np.random.default_rng(2)
    targets += list(rng.uniform(-1.2, 1.2, (300, 2)))
    hit = missed = 0
    for u, v in targets:
        edge = min(abs(ir_dist) for ir_dist in _edge_distances(HEXAGON, u, v))
        if edge < 1e-6:
            continue  # on the outline itself: either is right
        t, prim = closest(S, W, (float(u), 5.0, float(v)), (0.0, -1.0, 0.0))
        inside = prism_inside(shape, (u, 0.5, v))
        if inside:
            assert prim >= 0 and abs(t - 4.0) < 1e-12, (u, v, t)
            hit += 1
        else:
            assert prim < 0, (u, v, t)
            missed += 1
    assert hit > 40 and missed > 40


def _edge_distances(points, u, v):
    for (ax, az), (bx, bz) in ir.prism_edges(points):
        ex, ez = bx - ax, bz - az
        s = max(0.0, min(1.0, ((u - ax) * ex + (v - az) * ez) / (ex * ex + ez * ez)))
        yield math.hypot(u - ax - s * ex, v - az - s * ez)


def kept_ts(S, W, o, d):
    root = S.item_i[0, 1]
    nh = K.csg_hits(K.csg_scene(S), root, o, d, 0.0, 1e9, W[W_HIT_T], W[W_HIT_PRIM],
                    np.zeros(N_COUNTERS, np.int64))
    return [float(W[W_HIT_T][k]) for k in range(nh)
            if kept(K, S, root, W, nh, k, o, d)]


def test_an_open_prism_keeps_the_sides_of_the_closed_one():
    closed = pack(scene([obj(ir.Prism(0.0, 1.0, STAR))]))
    opened = pack(scene([obj(ir.Prism(0.0, 1.0, STAR, open=True))]))
    Wc, Wo = K.make_work(closed, max_csg_leaves(closed)), K.make_work(opened, max_csg_leaves(opened))
    rng = np.random.default_rng(3)
    n_caps = n_sides = 0
    for _ in range(300):
        o = rng.uniform(-3, 3, 3)
        d = rng.uniform(-1, 1, 3) - o
        d /= np.linalg.norm(d)
        o, d = tuple(map(float, o)), tuple(map(float, d))
        full, sides = kept_ts(closed, Wc, o, d), kept_ts(opened, Wo, o, d)
        on_cap = [t for t in full if min(abs(o[1] + t * d[1]), abs(o[1] + t * d[1] - 1)) < 1e-9]
        assert sides == [t for t in full if t not in on_cap], (o, d)
        n_caps += len(on_cap)
        n_sides += len(sides)
    assert n_caps > 20 and n_sides > 20


def test_fmt_and_pov_write_it():
    text = SCENE.format(body="conic_sweep height1 0.2 height2 1 open points { "
                             + ", ".join(f"<{x}, {z}>" for x, z in STAR) + " }")
    sc = lang.parse_text(text, "p.scene")
    again = lang.parse_text(format_scene(sc), "q.scene")
    assert again.objects[0].shape.points == sc.objects[0].shape.points
    assert again.objects[0].shape.conic and again.objects[0].shape.open
    pov, _ = to_pov(sc)
    assert "prism {\n  conic_sweep linear_spline 0.2, 1, 11,\n  <0, 1>, <0.25, 0.3>," in pov
    assert "\n  open\n" in pov


def test_a_pieces_roots_come_sorted():
    for p in itertools.permutations([1.0, 2.0, 3.0, math.inf, math.inf]):
        assert prism.sort5(*p) == (1.0, 2.0, 3.0, math.inf, math.inf)
    for p in itertools.permutations([5.0, 4.0, 3.0, 2.0, 1.0]):
        assert prism.sort5(*p) == (1.0, 2.0, 3.0, 4.0, 5.0)


@pytest.mark.parametrize("scale", [1e-6, 1e-4, 1e4, 1e6])
def test_csg_and_prisms_hit_the_same_at_every_scale(scale):
    """A frame prism, a conic one cut by a box with coincident faces, and a nut, scaled by
    `scale` with the rays: every ray meets the same primitive at `scale` times the distance.
    The CSG probe is relative to the coordinates involved (it had an absolute floor of 1e-7:
    at 1e-6 it spanned a tenth of the objects)."""
    def objects(s):
        m = (ir.Scale((s, s, s)),)
        return [obj(ir.Prism(-0.5, 0.7, FRAME), transforms=m),
                obj(ir.Csg("difference", (obj(ir.Prism(0.3, 1.0, STAR, conic=True)),
                                          obj(ir.Box((-0.3, 0.0, -2.0), (0.3, 2.0, 2.0))))),
                    transforms=(ir.Translate((2.5, 0.0, 0.0)), ir.Scale((s, s, s)))),
                obj(ir.Csg("difference", (obj(ir.Prism(-0.3, 0.3, HEXAGON)),
                                          obj(ir.Cylinder((0, -1, 0), (0, 1, 0), 0.45)))),
                    transforms=(ir.Translate((-2.5, 0.0, 0.0)), ir.Scale((s, s, s))))]
    unit, scaled = pack(scene(objects(1.0))), pack(scene(objects(scale)))
    Wu, Ws = K.make_work(unit, max_csg_leaves(unit)), K.make_work(scaled, max_csg_leaves(scaled))
    rng = np.random.default_rng(4)
    hits = 0
    for _ in range(400):
        o = rng.uniform(-4, 4, 3) + np.array([0.0, 3.0, -6.0])
        d = rng.uniform(-3.5, 3.5, 3) * np.array([1.0, 0.3, 0.5]) - o
        d /= np.linalg.norm(d)
        t1, p1 = closest(unit, Wu, tuple(map(float, o)), tuple(map(float, d)))
        ts, ps = closest(scaled, Ws, tuple(map(float, o * scale)), tuple(map(float, d)))
        assert ps == p1, (o, d)
        if p1 >= 0:
            assert abs(ts / scale - t1) <= 1e-6 * t1, (o, d, t1, ts / scale)
            hits += 1
    assert hits > 100
