"""CSG with POV-Ray's semantics: the hits a CSG tree keeps agree with independent point
classification along random rays; a lens, a die and a glass merge render as expected;
coincident faces make no speckles."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from lang import ir
from lang.transform import compose
from renderer.specialise import kernel_module
from renderer import render
from renderer.kernel.csg import NEAR
from renderer.kernel.scratch import W_HIT_PRIM, W_HIT_T, W_NODE_VAL
from renderer.pack import max_csg_leaves, pack
from renderer.stats import N_COUNTERS

from test_intersect import reference_inside
from test_render_helpers import camera, color, light, material, obj, scene

K = kernel_module(python_calls=True)  # the all-features kernel, callable from Python


def classify(o: ir.Object, p) -> bool:
    """Is world point p inside object o? Plain recursion over the IR, transforms inverted
    in numpy: independent of the packed arrays and of the kernel."""
    m = np.linalg.inv(np.array(compose(o.transforms)))
    x = tuple(m[:3, :3] @ np.asarray(p) + m[:3, 3])
    s = o.shape
    if isinstance(s, ir.Csg):
        vals = [classify(c, x) for c in s.children]
        if s.op == "intersection":
            v = all(vals)
        elif s.op == "difference":
            v = vals[0] and not any(vals[1:])
        else:
            v = any(vals)
    else:
        v = reference_inside(s, x)
    return v != o.inverse


def kept(K, S, root, W, nh, k, o, d) -> bool:
    """The kernel's decision on hit k of the sorted hit list, as its callers make it."""
    C, hits = K.csg_scene(S), (W[W_HIT_T], W[W_HIT_PRIM], W[W_NODE_VAL])
    r = K.csg_keep(C, root, *hits, nh, k, o, d)
    return r == 1 or (r == NEAR and K.csg_keep_near(C, root, *hits, nh, k, o, d))


def kept_hits(S, o, d):
    W = K.make_work(S, max_csg_leaves(S))
    cnt = np.zeros(N_COUNTERS, np.int64)
    root = S.item_i[0, 1]
    nh = K.csg_hits(K.csg_scene(S), root, o, d, 0.0, 1e9, W[W_HIT_T], W[W_HIT_PRIM], cnt)
    return [float(W[W_HIT_T][k]) for k in range(nh) if kept(K, S, root, W, nh, k, o, d)]


FRAME = ((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0),
         (-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5), (-0.5, -0.5))
STAR = ((0.0, 1.0), (0.25, 0.3), (0.95, 0.3), (0.4, -0.1), (0.6, -0.8), (0.0, -0.35),
        (-0.6, -0.8), (-0.4, -0.1), (-0.95, 0.3), (-0.25, 0.3), (0.0, 1.0))
HEXAGON = tuple((math.cos(k * math.pi / 3), math.sin(k * math.pi / 3)) for k in range(7))


def sph(c, r, **kw):
    return obj(ir.Sphere(tuple(map(float, c)), float(r)), **kw)


def box(a, b, **kw):
    return obj(ir.Box(tuple(map(float, a)), tuple(map(float, b))), **kw)


CASES = {
    "lens": obj(ir.Csg("intersection", (sph((0, 0, -0.6), 1.0), sph((0, 0, 0.6), 1.0)))),
    "die": obj(ir.Csg("difference", (box((-1, -1, -1), (1, 1, 1)), sph((0, 0, -1.1), 0.5),
                                     sph((1.1, 0.3, 0.3), 0.4), sph((0, 1.0, 0), 0.45)))),
    "merge": obj(ir.Csg("merge", (sph((-0.4, 0, 0), 0.8), sph((0.4, 0.1, 0), 0.7),
                                  box((-0.2, -1, -0.2), (0.2, 1, 0.2))))),
    "nested": obj(ir.Csg("difference", (
        obj(ir.Csg("merge", (box((-1, -0.5, -0.5), (1, 0.5, 0.5)),
                             obj(ir.Cylinder((0, -1, 0), (0, 1, 0), 0.4))))),
        obj(ir.Csg("intersection", (sph((0.5, 0, 0), 0.6), sph((0.7, 0, 0), 0.6))),
            transforms=(ir.Rotate((0.0, 30.0, 0.0)),)),
        obj(ir.Torus(0.8, 0.15), transforms=(ir.Rotate((90.0, 0.0, 0.0)),)))),
        transforms=(ir.Scale((1.2, 0.9, 1.0)), ir.Translate((0.1, 0.0, 0.2)))),
    "inverse_plane": obj(ir.Csg("intersection", (
        sph((0, 0, 0), 1.0), obj(ir.Plane((0.0, 1.0, 0.0), 0.2), inverse=True),
        obj(ir.Disc((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 5.0))))),
    "coincident": obj(ir.Csg("difference", (box((0, 0, 0), (1, 1, 1)),
                                            box((0.5, 0, 0), (1.5, 1, 1))))),
    # Prisms are parity trees of pieces (renderer/shapes/prism.py): a frame (an outline with
    # a hole), a concave star turned and scaled, conic sweeps above and across y = 0, and
    # a prism minus a cylinder.
    "prism_frame": obj(ir.Prism(-0.5, 0.7, FRAME)),
    "prism_star": obj(ir.Prism(0.0, 1.0, STAR), transforms=(
        ir.Rotate((30.0, 20.0, 0.0)), ir.Scale((1.3, 0.8, 1.1)))),
    "prism_conic": obj(ir.Prism(0.4, 1.2, STAR, conic=True)),
    "prism_conic_apex": obj(ir.Prism(-0.8, 0.6, FRAME, conic=True)),
    "prism_nut": obj(ir.Csg("difference", (obj(ir.Prism(-0.3, 0.3, HEXAGON)),
                                           obj(ir.Cylinder((0, -1, 0), (0, 1, 0), 0.45))))),
}


def skin_crossings(org, d):
    """Where a ray crosses the faces that the subtracted box of CASES["coincident"] shares
    with the first box (y = 0, y = 1, z = 0, z = 1 over 0.5 <= x <= 1): POV-Ray's rule keeps a
    skin there (the subtracted face lies on the first box, which holds its own surface)."""
    ts = []
    for axis, other in ((1, 2), (2, 1)):
        for c in (0.0, 1.0):
            if abs(d[axis]) > 1e-12:
                t = (c - org[axis]) / d[axis]
                p = org + t * d
                if t > 0 and 0.5 < p[0] < 1.0 and 0.0 < p[other] < 1.0:
                    ts.append(t)
    return sorted(ts)


@pytest.mark.parametrize("name", list(CASES))
def test_intervals_agree_with_point_classification(name):
    """Every kept hit is a boundary of the tree's point classification, and each interval
    between hits is all inside or all outside; the coincident case's skins are the kept hits
    on the shared faces, exactly where the ray crosses them."""
    o = CASES[name]
    S = pack(scene([o]))
    rng = random.Random(1234)
    n_hits = n_skins = 0
    for _ in range(150):
        org = np.array([rng.uniform(-3, 3) for _ in range(3)])
        tgt = np.array([rng.uniform(-1, 1) for _ in range(3)])
        if name == "coincident" and rng.random() < 0.5:
            tgt[1] = 0.0  # aim at the shared face plane y = 0
        d = tgt - org
        d /= np.linalg.norm(d)
        ts = kept_hits(S, tuple(org), tuple(d))
        if any(b - a < 1e-6 for a, b in zip(ts, ts[1:])):
            continue  # an edge or vertex graze: two coincident hits
        if name == "coincident":
            skins = skin_crossings(org, d)
            on = [t for t in ts if min((abs(t - u) for u in skins), default=1.0) < 1e-9]
            assert len(on) == len(skins), (org, d, ts, skins)
            ts = [t for t in ts if t not in on]
            n_skins += len(on)
        bounds = [0.0] + ts + [ts[-1] + 10.0 if ts else 10.0]
        states = []
        for a, b in zip(bounds, bounds[1:]):
            # Dense samples: the state must be constant inside each interval.
            inner = [classify(o, org + t * d) for t in np.linspace(a, b, 12)[1:-1]]
            if b - a > 1e-4:
                assert len(set(inner)) == 1, (name, org, d, ts, a, b, inner)
            states.append(classify(o, org + 0.5 * (a + b) * d))
        assert not states[-1], (name, org, d, ts)  # far away: outside
        for s0, s1 in zip(states, states[1:]):
            assert s0 != s1, (name, org, d, ts, states)  # every kept hit is a boundary
        n_hits += len(ts)
    assert n_hits > 50
    assert n_skins > 20 or name != "coincident"


W_, H_ = 48, 36


def test_glass_merge_has_no_inner_surfaces():
    """Clear filtered glass (ior 1, no highlights): the background seen through a merge is
    tinted twice (in and out) even where the spheres overlap; through a union, four times."""
    tint = material((1.0, 0.5, 0.25), f=1.0, ambient=(0, 0, 0), diffuse=0.0)
    kids = (sph((-0.5, 0, 0), 1.0), sph((0.5, 0, 0), 1.0))
    bg = color(1.0, 1.0, 1.0)
    cam = camera((0.0, 0.0, -5.0), (0.0, 0.0, 0.0), 40.0)
    merged = render(scene([obj(ir.Csg("merge", kids), tint)], [], cam, W_, H_, background=bg),
                    kernel="all")
    union = render(scene([obj(ir.Csg("union", kids), tint)], [], cam, W_, H_, background=bg),
                   kernel="all")
    j, i = H_ // 2, W_ // 2  # through the overlap
    assert np.allclose(merged.rgb[j, i], (1.0, 0.25, 0.0625), atol=1e-6)
    assert np.allclose(union.rgb[j, i], (1.0, 0.0625, 0.0625 ** 2), atol=1e-6)
    hit = merged.object_ids == 0
    assert np.allclose(merged.rgb[hit], (1.0, 0.25, 0.0625), atol=1e-6)  # one solid


def test_lens_refracts_as_one_solid_and_focuses():
    glass = material((1, 1, 1), f=1.0, ior=1.5, ambient=(0, 0, 0), diffuse=0.0)
    lens = obj(ir.Csg("intersection", (sph((0, 0, -1.6), 2.0), sph((0, 0, 1.6), 2.0))), glass)
    checker = ir.Checker(ir.Solid(color(1, 1, 1)), ir.Solid(color(0, 0, 0)),
                         (ir.Scale((0.25, 0.25, 0.25)),))
    wall = obj(ir.Plane((0.0, 0.0, -1.0), -3.0), material(pigment=checker, ambient=(1, 1, 1),
                                                         diffuse=0.0))
    cam = camera((0.0, 0.0, -6.0), (0.0, 0.0, 0.0), 30.0)
    img = render(scene([lens, wall], [], cam, W_, H_), kernel="all")
    assert img.stats["nan_samples"] == 0
    assert img.stats["rays"]["refracted"] > 0
    lens_px = img.object_ids == 0
    assert lens_px.sum() > 100
    # Through the lens the checker is magnified: fewer black/white transitions per row.
    row = img.rgb[H_ // 2, :, 0]
    inside = lens_px[H_ // 2]
    edges_in = np.sum(np.abs(np.diff(row[inside])) > 0.5)
    plain = render(scene([wall], [], cam, W_, H_), kernel="all").rgb[H_ // 2, :, 0]
    edges_plain = np.sum(np.abs(np.diff(plain[inside])) > 0.5)
    assert edges_in < edges_plain


def test_die_shows_dimples_and_no_speckles_on_coincident_faces():
    """Box minus spheres (dimples), and minus a box sharing its faces: under a parallel
    light every pixel of a flat face has exactly one value, so no stray surface shows."""
    white = material((1, 1, 1), ambient=(0.1, 0.1, 0.1), diffuse=0.8)
    die = obj(ir.Csg("difference", (
        box((-1, -1, -1), (1, 1, 1)),
        sph((0, 0, -1.15), 0.45),                 # a dimple in the front face
        box((0.4, -1, -1), (1.5, 1, 1)))),          # coincident top, bottom, front, back
        white)
    lt = light((2.0, 3.0, -5.0), "parallel", point_at=(0.0, 0.0, 0.0))
    cam = camera((0.0, 0.0, -6.0), (0.0, 0.0, 0.0), 40.0)
    img = render(scene([die], [lt], cam, 96, 72), kernel="all")
    assert img.stats["nan_samples"] == 0
    o, d = (0.0, 0.0, -6.0), (0.0, 0.0, 1.0)
    S = pack(scene([die], [lt], cam, 96, 72))
    W = K.make_work(S, max_csg_leaves(S))
    t, prim = K.closest_hit(S, o, d, 0.0, 1e9, 0, -1, W, np.zeros(N_COUNTERS, np.int64), 0)
    # The ray at the centre goes into the dimple: deeper than the face at t = 5.
    assert S.prim_i[prim, 0] == 0 and np.isclose(t, 6.0 - 1.15 + 0.45)
    # The flat front face (z = -1, left of x = 0.4, outside the dimple) is uniform.
    vals = []
    for j in range(72):
        for i in range(96):
            oo, dd = K.camera_ray(S, i + 0.5, j + 0.5)
            tt, pp = K.closest_hit(S, oo, dd, 0.0, 1e9, 0, -1, W,
                                   np.zeros(N_COUNTERS, np.int64), 0)
            P = np.add(oo, np.multiply(dd, tt))
            if pp >= 0 and abs(P[2] + 1) < 1e-9 and np.hypot(P[0], P[1]) > 0.6 and P[0] < 0.39:
                vals.append(img.rgb[j, i, 0])
    assert len(vals) > 200
    assert np.ptp(vals) < 1e-6


def test_shadows_pass_through_csg_and_transparent_merge():
    """A clear merge casts no shadow; an opaque difference does."""
    floor = obj(ir.Plane((0.0, 1.0, 0.0), -1.0), material((1, 1, 1), ambient=(0, 0, 0),
                                                          diffuse=1.0))
    kids = (sph((-0.3, 0, 0), 0.6), sph((0.3, 0, 0), 0.6))
    cam = camera((0.0, 3.0, -4.0), (0.0, -1.0, 0.0), 60.0)
    lt = light((0.0, 6.0, 0.0))
    clear = render(scene([floor, obj(ir.Csg("merge", kids), material((1, 1, 1), f=1.0))], [lt],
                         cam, W_, H_), kernel="all")
    alone = render(scene([floor], [lt], cam, W_, H_), kernel="all")
    on_floor = clear.object_ids == 0
    assert np.allclose(clear.rgb[on_floor], alone.rgb[on_floor], atol=1e-6)
    opaque = render(scene([floor, obj(ir.Csg("merge", kids), material((1, 1, 1)))], [lt], cam,
                          W_, H_), kernel="all")
    on_floor = opaque.object_ids == 0
    assert np.any(opaque.rgb[on_floor][:, 0] == 0.0)


CULLING_SCENE = """// CSG of many leaf kinds: transformed, inverted, half-spaces, a prism, a mesh
settings { image 96 72  max_trace_level 6 }
camera { location <0, 4, -9>  look_at <0, 0.5, 0>  angle 50 }
light point { location <-5, 9, -7> }
light point { location <6, 5, -6>  color rgb 0.4 }
plane { normal y  offset -1  pigment checker { rgb 0.8, rgb 0.3 } }
difference {
  intersection {
    box { corner1 -1  corner2 1  rotate <10, 20, 30> }
    sphere { center 0  radius 1.35 }
    plane { normal <1, 1, -1>  offset 1.1 }
  }
  cylinder { base <-2, 0, 0>  cap <2, 0, 0>  radius 0.4 }
  torus { major 0.8  minor 0.2  rotate <90, 0, 0>  translate <0, 0, -1> }
  cone { base <0, -2, 0>  base_radius 0.5  cap <0, 2, 0>  cap_radius 0.1  scale <1, 1, 0.5> }
  pigment rgb <0.8, 0.6, 0.3>  finish { phong 0.5  reflection 0.2 }
  translate <-2.2, 0.3, 0>
}
merge {
  sphere { center <0, 0, 0>  radius 0.9 }
  sphere { center <0.7, 0.5, 0>  radius 0.7 }
  prism { height1 -0.5  height2 0.5  points { <-1, -1>, <1, -1>, <1, 1>, <-1, 1>, <-1, -1> }
          rotate <90, 0, 0> }
  material { pigment rgbf <0.9, 1, 0.9, 0.8>  interior { ior 1.4 } }
  translate <0.8, 0.4, -0.5>
}
merge {
  mesh { vertices { <-1, -1, -1>, <1, -1, -1>, <0, 1.5, 0>, <0, -1, 1> }
         faces { <0, 1, 2>, <0, 2, 3>, <1, 3, 2>, <0, 3, 1> } }
  intersection { sphere { center 0  radius 1.2 }  box { corner1 -0.9  corner2 0.9  inverse } }
  pigment rgb <0.3, 0.5, 0.9>
  translate <3, 0.2, 0.5>
}
"""


@pytest.mark.parametrize("source", ["csg", "lenses-prisms", "culling"])
def test_leaf_boxes_skip_tests_and_change_no_pixel(source, monkeypatch):
    """A CSG leaf whose box the ray misses is not tested, and a point outside it is outside
    its primitive: the image is the same bits as with every leaf tested (infinite boxes),
    with fewer tests."""
    import importlib
    from pathlib import Path

    import lang
    R = importlib.import_module("renderer.render")
    if source == "culling":
        scene_ = lang.parse_text(CULLING_SCENE, "t.scene")
    else:
        path = Path(__file__).resolve().parents[1] / "examples" / f"{source}.scene"
        scene_ = lang.parse_file(path)
    culled = render(scene_, width=96, height=72, kernel="all")
    packer = R.P.pack

    def unboxed(*args, **kw):
        S = packer(*args, **kw)
        f = np.zeros_like(S.node_f)
        f[:, :3], f[:, 3:6] = -np.inf, np.inf
        return S._replace(node_f=f)

    monkeypatch.setattr(R.P, "pack", unboxed)
    every = render(scene_, width=96, height=72, kernel="all")
    assert culled.rgb.tobytes() == every.rgb.tobytes()
    assert culled.object_ids.tobytes() == every.object_ids.tobytes()
    tests = lambda img: sum(img.stats["tests"].values())
    assert tests(culled) < tests(every)


POLYTOPE_SCENE = """// Intersections of planes: prisms and gems, turned, moved, cut, inverted, in glass
settings { image 96 72  max_trace_level 8 }
camera { location <0, 5, -10>  look_at <0, 0.5, 0>  angle 55 }
light point { location <-5, 9, -7> }
light point { location <6, 5, -6>  color rgb 0.4 }
plane { normal y  offset -1  pigment checker { rgb 0.8, rgb 0.3 } }
object prism3 = intersection {
  plane { normal <0, 0, 1>  offset 0.5 }
  plane { normal <0.866025, 0, -0.5>  offset 0.5 }
  plane { normal <-0.866025, 0, -0.5>  offset 0.5 }
  plane { normal y  offset 1.2 }
  plane { normal -y  offset 0 }
}
object gem = intersection {
  plane { normal <1, 1, 1>  offset 0.8 }  plane { normal <-1, 1, -1>  offset 0.8 }
  plane { normal <1, -1, -1>  offset 0.8 }  plane { normal <-1, -1, 1>  offset 0.8 }
  plane { normal <1, 0, 0>  offset 0.6 }  plane { normal <-1, 0, 0>  offset 0.6 }
}
use prism3 { rotate <0, 25, 0>  translate <-3, -0.99, 0>  pigment rgb <0.8, 0.3, 0.2> }
use prism3 { rotate <0, -40, 0>  scale <1, 0.5, 2>  translate <-1.2, -0.99, 1.5>
             material { pigment rgbf <0.95, 1, 0.95, 0.9>  interior { ior 1.5 } } }
use gem { rotate <10, 30, 0>  translate <1, 0.2, 0>  pigment rgb <0.2, 0.6, 0.9>
          finish { phong 0.6  reflection 0.3 } }
use gem { scale 0.6  translate <3, 0, -1.5>
          material { pigment rgbf <1, 0.9, 0.9, 0.8>  interior { ior 1.7 } } }
difference {
  box { corner1 -0.8  corner2 0.8 }
  plane { normal <1, 1, 0>  offset 0.3 }
  plane { normal <0, 0, -1>  offset 0.2  inverse }
  rotate <0, 20, 0>  translate <-0.5, -0.2, -2.5>  pigment rgb <0.9, 0.8, 0.2>
}
intersection {
  sphere { center 0  radius 0.9 }
  plane { normal <0, 1, 0.3>  offset 0.2 }
  plane { normal <0, -1, 0.3>  offset 0.2  inverse }
  translate <2.6, 0, 1.8>  pigment rgb <0.4, 0.9, 0.4>
}
sphere { center <0, -0.5, 3>  radius 0.5  pigment rgb 0.7 }
sphere { center <-3, -0.6, -2.5>  radius 0.4  pigment rgb <0.7, 0.2, 0.7> }
"""


def test_half_space_boxes_change_no_pixel(monkeypatch):
    """Trees that planes bound get the box of their half-spaces (renderer/halfspaces.py):
    items with it go into the BVH and rays that miss it skip the tree, and the image is the
    same bits as where such trees have infinite boxes (the way before), with fewer plane
    tests."""
    import importlib

    import lang
    R = importlib.import_module("renderer.render")
    scene_ = lang.parse_text(POLYTOPE_SCENE, "t.scene")
    S = R.P.pack(scene_)
    assert S.bvh_i.shape[0] > 0  # (there is a BVH, and every tree is in it)
    roots = S.item_i[S.item_i[:, 0] == 1, 1]
    assert len(roots) == 6 and np.all(np.isfinite(S.node_f[roots, :6]))
    boxed = render(scene_, kernel="all")
    monkeypatch.setattr(R.P, "halfspace_box",
                        lambda *a: (np.full(3, -np.inf), np.full(3, np.inf), 1.0))
    assert np.all(np.isinf(R.P.pack(scene_).node_f[roots[:4], :6]))
    unboxed = render(scene_, kernel="all")
    assert boxed.rgb.tobytes() == unboxed.rgb.tobytes()
    assert boxed.object_ids.tobytes() == unboxed.object_ids.tobytes()
    assert boxed.stats["tests"]["plane"] < unboxed.stats["tests"]["plane"] / 2


def test_a_disc_bounds_no_intersection_in_the_bvh():
    """A disc's inside is the half-space behind it, not its flat bounds: an intersection
    with one is bounded by its other operands (it was bounded by the disc's bounds too, and
    the BVH then lost the dome of this hemisphere). The same image as the hemisphere made
    with a plane, with many items so that the BVH holds them."""
    import lang

    def text(cut):
        return ("settings { image 64 48 }\ncamera { location <0, 3, -6>  look_at <0, 0.5, 0> }\n"
                "light point { location <-4, 8, -6> }\n"
                + "".join(f"sphere {{ center <{x}, -2, 3>  radius 0.3  pigment rgb 0.5 }}\n"
                          for x in range(-4, 5))
                + f"intersection {{ sphere {{ center 0  radius 1 }}  {cut}  pigment rgb 0.8 }}\n")

    disc = lang.parse_text(text("disc { center 0  normal -y  radius 2 }"), "d.scene")
    plane = lang.parse_text(text("plane { normal -y  offset 0 }"), "p.scene")
    a, b = render(disc, kernel="all"), render(plane, kernel="all")
    assert np.array_equal(a.object_ids, b.object_ids)
    assert np.abs(a.rgb - b.rgb).max() < 1e-6
