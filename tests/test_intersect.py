"""Each primitive's intersections, normals and inside test against slow plain-Python
references on random rays: hits, misses, grazing rays and rays from inside, with and
without transforms (through the packed scene, as the kernel sees it)."""

from __future__ import annotations

import math
import random
import zlib

import numpy as np
import pytest

from lang import ir
from lang.transform import compose
from renderer import intersect as X
from renderer import shapes
from renderer.shapes import box, cone, sphere, triangle
from renderer.specialise import kernel_module
from renderer.pack import pack

from test_render_helpers import obj, scene

K = kernel_module(python_calls=True)  # the all-features kernel, callable from Python

N_RAYS = 300
TOL = 1e-7


# ------------------------------------------------------------------- plain-Python references
def ref_quadratic(a, b, c):
    """Naive roots of a t^2 + b t + c (fine for the well-conditioned random rays here)."""
    if a == 0:
        return [] if b == 0 else [-c / b]
    disc = b * b - 4 * a * c
    if disc < 0:
        return []
    s = math.sqrt(disc)
    return sorted([(-b - s) / (2 * a), (-b + s) / (2 * a)])


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def at(o, d, t):
    return tuple(oi + t * di for oi, di in zip(o, d))


def ref_sphere(o, d, c, r):
    f = [oi - ci for oi, ci in zip(o, c)]
    return ref_quadratic(dot(d, d), 2 * dot(f, d), dot(f, f) - r * r)


def ref_box(o, d, lo, hi):
    # Brute force: every face plane, keep points on the face.
    ts = []
    for k in range(3):
        if d[k] == 0:
            continue
        for v in (lo[k], hi[k]):
            t = (v - o[k]) / d[k]
            p = at(o, d, t)
            if all(lo[j] - 1e-12 <= p[j] <= hi[j] + 1e-12 for j in range(3) if j != k):
                ts.append(t)
    ts = sorted(ts)
    out = []
    for t in ts:  # merge edge duplicates
        if not out or abs(t - out[-1]) > 1e-9:
            out.append(t)
    return out


def ref_cone(o, d, r1, r2, is_open):
    k = r2 - r1
    # x^2 + y^2 = (r1 + k z)^2
    a = d[0] ** 2 + d[1] ** 2 - (k * d[2]) ** 2
    b = 2 * (o[0] * d[0] + o[1] * d[1] - k * d[2] * (r1 + k * o[2]))
    c = o[0] ** 2 + o[1] ** 2 - (r1 + k * o[2]) ** 2
    ts = [t for t in ref_quadratic(a, b, c) if 0 <= o[2] + t * d[2] <= 1]
    if not is_open and d[2] != 0:
        for z, r in ((0.0, r1), (1.0, r2)):
            t = (z - o[2]) / d[2]
            p = at(o, d, t)
            if p[0] ** 2 + p[1] ** 2 <= r * r and r > 0:
                ts.append(t)
    return sorted(ts)


def ref_torus(o, d, R, r):
    # (|p|^2 + R^2 - r^2)^2 - 4 R^2 (x^2 + z^2) as a polynomial in t, via numpy.
    P = np.polynomial.Polynomial
    px, py, pz = (P([o[i], d[i]]) for i in range(3))
    g = px * px + py * py + pz * pz + (R * R - r * r)
    q = g * g - 4 * R * R * (px * px + pz * pz)
    roots = q.roots()
    return sorted(float(x.real) for x in roots if abs(x.imag) < 1e-6)


def ref_triangle(o, d, a, b, c):
    # Moller-Trumbore, a different method from the kernel's watertight test.
    e1 = [b[i] - a[i] for i in range(3)]
    e2 = [c[i] - a[i] for i in range(3)]
    p = np.cross(d, e2)
    det = dot(e1, p)
    if abs(det) < 1e-14:
        return []
    s = [o[i] - a[i] for i in range(3)]
    u = dot(s, p) / det
    q = np.cross(s, e1)
    v = dot(d, q) / det
    if u < 0 or v < 0 or u + v > 1:
        return []
    return [dot(e2, q) / det]


# ---------------------------------------------------------------------------- random rays
def rays(rng: random.Random, radius: float, n: int):
    """Rays aimed at points near the object (mostly hits), random ones (mostly misses),
    grazing ones and ones starting inside."""
    out = []
    for i in range(n):
        o = tuple(rng.uniform(-3, 3) * radius for _ in range(3))
        if i % 4 == 3:  # from inside (near the centre of the shape's bounds)
            o = tuple(rng.uniform(-0.3, 0.3) * radius for _ in range(3))
        target = tuple(rng.uniform(-1.2, 1.2) * radius for _ in range(3))
        if i % 4 == 2:
            target = tuple(rng.uniform(-5, 5) * radius for _ in range(3))
        d = [t - oi for t, oi in zip(target, o)]
        ln = math.sqrt(dot(d, d)) or 1.0
        out.append((o, tuple(x / ln for x in d)))
    return out


def kernel_hits(S, i, o, d):
    n, *ts = K.prim_hits(S, i, o, d)
    return [t for t in ts if t < math.inf]


def close_lists(a, b, tol=TOL, scale=1.0):
    if len(a) != len(b):
        return False
    return all(abs(x - y) <= tol * (scale + abs(y)) for x, y in zip(a, b))


def grazing_safe(ts_ref, tol=1e-6):
    """Near-tangent rays (two roots almost equal) may legitimately differ in count."""
    return any(abs(a - b) < tol for a, b in zip(ts_ref, ts_ref[1:]))


# --------------------------------------------------------------------------------- cases
SCALE = ir.Scale((1.5, 0.7, 1.2))
ROT = ir.Rotate((30.0, 45.0, 10.0))
MOVE = ir.Translate((0.3, -0.2, 0.5))
TRANSFORM_SETS = [(), (SCALE, ROT, MOVE)]

SHAPES = [
    ("sphere", ir.Sphere((0.2, -0.1, 0.3), 1.0)),
    ("box", ir.Box((-1.0, -0.5, -0.8), (0.9, 1.1, 0.7))),
    ("cylinder", ir.Cylinder((0.0, -1.0, 0.0), (0.2, 1.0, 0.1), 0.7)),
    ("cylinder_open", ir.Cylinder((0.0, -1.0, 0.0), (0.0, 1.0, 0.0), 0.7, open=True)),
    ("cone", ir.Cone((0.0, -1.0, 0.0), 1.0, (0.0, 1.0, 0.3), 0.3)),
    ("cone_open", ir.Cone((0.0, -1.0, 0.0), 0.9, (0.0, 1.0, 0.0), 0.2, open=True)),
    ("disc", ir.Disc((0.1, 0.0, 0.0), (0.3, 1.0, 0.2), 1.0, 0.3)),
    ("torus", ir.Torus(1.0, 0.35)),
    ("plane", ir.Plane((0.0, 0.6, 0.8), 0.2)),
    ("triangle", ir.Triangle((-1.0, -1.0, 0.2), (1.2, -0.8, 0.0), (0.0, 1.0, -0.3))),
]


def to_object(S, i, o, d):
    """The ray in the primitive's canonical space, computed independently in numpy."""
    m = np.eye(4)
    m[:3, :4] = S.prim_f[i, 18:30].reshape(3, 4)
    oo = m[:3, :3] @ np.array(o) + m[:3, 3]
    dd = m[:3, :3] @ np.array(d)
    return tuple(oo), tuple(dd)


def reference_hits(S, i, shape, o, d):
    oo, dd = to_object(S, i, o, d)
    p = S.prim_f[i]
    if isinstance(shape, ir.Sphere):
        return ref_sphere(oo, dd, p[:3], p[3])
    if isinstance(shape, ir.Box):
        return ref_box(oo, dd, p[:3], p[3:6])
    if isinstance(shape, ir.Cylinder):
        return ref_cone(oo, dd, 1.0, 1.0, shape.open)
    if isinstance(shape, ir.Cone):
        return ref_cone(oo, dd, p[0], p[1], shape.open)
    if isinstance(shape, ir.Disc):
        if dd[2] == 0:
            return []
        t = -oo[2] / dd[2]
        q = at(oo, dd, t)
        r2 = q[0] ** 2 + q[1] ** 2
        return [t] if p[1] ** 2 <= r2 <= p[0] ** 2 else []
    if isinstance(shape, ir.Torus):
        return ref_torus(oo, dd, p[0], p[1])
    if isinstance(shape, ir.Plane):
        dn = dot(p[:3], dd)
        return [] if dn == 0 else [(p[3] - dot(p[:3], oo)) / dn]
    if isinstance(shape, ir.Triangle):
        v = p[:9].reshape(3, 3)  # baked into world space
        return ref_triangle(o, d, *v)
    raise TypeError(shape)


def reference_inside(shape, x):
    """Inside test in the IR's own terms, on the point mapped back by the inverse of the
    object's transforms (numpy, independent of the packed matrices)."""
    if isinstance(shape, ir.Sphere):
        return sum((a - b) ** 2 for a, b in zip(x, shape.center)) < shape.radius ** 2
    if isinstance(shape, ir.Box):
        lo = np.minimum(shape.corner1, shape.corner2)
        hi = np.maximum(shape.corner1, shape.corner2)
        return bool(np.all(lo < x) and np.all(x < hi))
    if isinstance(shape, (ir.Cylinder, ir.Cone)):
        base, cap = np.array(shape.base), np.array(shape.cap)
        ax = cap - base
        h = np.dot(np.array(x) - base, ax) / np.dot(ax, ax)
        if not 0 < h < 1:
            return False
        r1, r2 = ((shape.radius, shape.radius) if isinstance(shape, ir.Cylinder)
                  else (shape.base_radius, shape.cap_radius))
        radial = np.linalg.norm(np.array(x) - (base + h * ax))
        return radial < r1 + (r2 - r1) * h
    if isinstance(shape, ir.Disc):
        n = np.array(shape.normal) / np.linalg.norm(shape.normal)
        return float(np.dot(np.array(x) - np.array(shape.center), n)) < 0
    if isinstance(shape, ir.Torus):
        q = math.hypot(x[0], x[2]) - shape.major
        return q * q + x[1] ** 2 < shape.minor ** 2
    if isinstance(shape, ir.Plane):
        n = np.array(shape.normal) / np.linalg.norm(shape.normal)
        return float(np.dot(n, x)) < shape.offset
    if isinstance(shape, ir.Prism):
        return prism_inside(shape, x)
    return False


def prism_inside(shape: ir.Prism, x) -> bool:
    """POV-Ray's Prism::Inside in plain Python: between the heights, and the (x, z) point
    (divided by y for a conic sweep) inside the outline by counting the edges crossed by a
    ray towards +x (the even-odd rule), edges read from the points as POV-Ray reads them."""
    y = x[1]
    if not shape.height1 < y < shape.height2:
        return False
    u, v = x[0], x[2]
    if shape.conic:
        if y == 0.0:
            return False
        u, v = u / y, v / y
    crossings = 0
    for (ax, az), (bx, bz) in ir.prism_edges(shape.points):
        if (az > v) != (bz > v):
            if ax + (v - az) * (bx - ax) / (bz - az) > u:
                crossings += 1
    return crossings % 2 == 1


def reference_normal(shape, x):
    """Outward normal in the shape's own space, by central differences of a signed
    implicit function (slow and independent of the kernel's analytic normals)."""
    def f(p):
        p = np.array(p)
        if isinstance(shape, ir.Sphere):
            return np.linalg.norm(p - shape.center) - shape.radius
        if isinstance(shape, ir.Torus):
            return math.hypot(math.hypot(p[0], p[2]) - shape.major, p[1]) - shape.minor
        if isinstance(shape, (ir.Plane, ir.Disc)):
            n = np.array(shape.normal) / np.linalg.norm(shape.normal)
            base = shape.offset * n if isinstance(shape, ir.Plane) else np.array(shape.center)
            return float(np.dot(p - base, n))
        raise TypeError
    h = 1e-6
    g = np.array([(f(np.add(x, e)) - f(np.subtract(x, e))) / (2 * h)
                  for e in np.eye(3) * h])
    return g / np.linalg.norm(g)


@pytest.mark.parametrize("transforms", TRANSFORM_SETS, ids=["plain", "transformed"])
@pytest.mark.parametrize("name,shape", SHAPES, ids=[s[0] for s in SHAPES])
def test_hits_match_reference(name, shape, transforms):
    S = pack(scene([obj(shape, transforms=transforms)]))
    rng = random.Random(zlib.crc32(name.encode()))
    world_m = np.array(compose(transforms))
    checked = hits = 0
    for o, d in rays(rng, 1.0, N_RAYS):
        # Rays in world space: map the sample rays through the object's transform.
        ow = tuple(world_m[:3, :3] @ o + world_m[:3, 3])
        dw = world_m[:3, :3] @ d
        dw = tuple(dw / np.linalg.norm(dw))
        got = kernel_hits(S, 0, ow, dw)
        want = reference_hits(S, 0, shape, ow, dw)
        if name == "torus":  # the torus reports roots ahead of the origin only
            want = [t for t in want if t > 1e-9]
        if grazing_safe(want):
            continue
        assert close_lists(got, want, tol=1e-6 if name == "torus" else TOL), (o, d, got, want)
        checked += 1
        hits += bool(want)
    assert checked > 0.9 * N_RAYS and hits > 0.2 * checked  # the rays exercise both cases


@pytest.mark.parametrize("transforms", TRANSFORM_SETS, ids=["plain", "transformed"])
@pytest.mark.parametrize("name,shape", [s for s in SHAPES if s[0] != "triangle"],
                         ids=[s[0] for s in SHAPES if s[0] != "triangle"])
def test_inside_matches_reference(name, shape, transforms):
    S = pack(scene([obj(shape, transforms=transforms)]))
    inv = np.linalg.inv(np.array(compose(transforms)))
    rng = random.Random(7)
    inside_count = 0
    for _ in range(400):
        pw = tuple(rng.uniform(-2.5, 2.5) for _ in range(3))
        x = tuple(inv[:3, :3] @ pw + inv[:3, 3])
        want = reference_inside(shape, x)
        assert K.prim_inside(S, 0, pw) == want, (pw, x)
        inside_count += want
    assert 0 < inside_count < 400


@pytest.mark.parametrize("transforms", TRANSFORM_SETS, ids=["plain", "transformed"])
@pytest.mark.parametrize("shape", [ir.Sphere((0.2, -0.1, 0.3), 1.0), ir.Torus(1.0, 0.35),
                                   ir.Disc((0.1, 0.0, 0.0), (0.3, 1.0, 0.2), 1.0, 0.3),
                                   ir.Plane((0.0, 0.6, 0.8), 0.2)],
                         ids=["sphere", "torus", "disc", "plane"])
def test_normals_match_reference(shape, transforms):
    """Outward unit normals, carried by the inverse transpose and renormalised."""
    S = pack(scene([obj(shape, transforms=transforms)]))
    m = np.array(compose(transforms))
    inv = np.linalg.inv(m)
    rng = random.Random(3)
    n_checked = 0
    for o, d in rays(rng, 1.0, 200):
        ow = tuple(m[:3, :3] @ o + m[:3, 3])
        dw = m[:3, :3] @ d
        dw = tuple(dw / np.linalg.norm(dw))
        ts = kernel_hits(S, 0, ow, dw)
        for t in ts:
            if t <= 0:
                continue
            P = K.hit_point(S, 0, ow, dw, t)
            ng, ns = K.prim_normals(S, 0, P)
            x = inv[:3, :3] @ np.array(P) + inv[:3, 3]
            n_obj = reference_normal(shape, x)
            want = inv[:3, :3].T @ n_obj
            want /= np.linalg.norm(want)
            assert np.allclose(ng, want, atol=1e-5), (P, ng, want)
            assert abs(np.linalg.norm(ng) - 1) < 1e-12
            n_checked += 1
    assert n_checked > 30


def test_box_and_cone_normals_are_the_face_normals():
    lo, hi = (-1.0, -2.0, -3.0), (1.0, 2.0, 3.0)
    assert box.box_normal((1.0, 0.3, 0.2), lo, hi) == (1.0, 0.0, 0.0)
    assert box.box_normal((0.2, -2.0, 0.1), lo, hi) == (0.0, -1.0, 0.0)
    assert box.box_normal((0.2, 0.5, 3.0), lo, hi) == (0.0, 0.0, 1.0)
    assert cone.cone_normal((0.2, 0.1, 0.0), 1.0, 1.0, False) == (0.0, 0.0, -1.0)
    assert cone.cone_normal((0.2, 0.1, 1.0), 1.0, 1.0, False) == (0.0, 0.0, 1.0)
    assert cone.cone_normal((1.0, 0.0, 0.5), 1.0, 1.0, False) == (1.0, 0.0, 0.0)


def test_sphere_far_away_keeps_hitting():
    """Haines' discriminant: a unit sphere 1e5 away is still hit by rays at its centre."""
    c = (1e5, 2e4, -3e4)
    rng = random.Random(5)
    for _ in range(200):
        o = (0.0, 0.0, 0.0)
        off = [rng.uniform(-0.55, 0.55) for _ in range(3)]  # |off| < 0.96: inside the ball
        target = tuple(ci + oi for ci, oi in zip(c, off))
        ln = math.sqrt(dot(target, target))
        d = tuple(x / ln for x in target)
        n, t0, t1, _, _ = sphere.sphere_hits(o, d, c, 1.0)
        assert n == 2 and t0 < t1


def test_watertight_triangles_never_crack_on_shared_edges():
    """Rays aimed exactly at the shared edge and vertex of a fan hit at least one triangle."""
    centre = (0.0, 0.0, 0.0)
    ring = [(math.cos(a), math.sin(a), 0.3 * math.sin(3 * a))
            for a in np.linspace(0, 2 * math.pi, 9)[:-1]]
    tris = [(centre, ring[i], ring[(i + 1) % 8]) for i in range(8)]
    rng = random.Random(11)
    for _ in range(500):
        i = rng.randrange(8)
        s = rng.random()
        edge_pt = tuple(s * r for r in ring[i])  # on the edge centre -> ring[i]
        o = (rng.uniform(-2, 2), rng.uniform(-2, 2), -3.0)
        d = np.subtract(edge_pt, o)
        d = tuple(d / np.linalg.norm(d))
        hit = any(triangle.triangle_hit(o, d, *t)[0] < math.inf for t in tris)
        assert hit, (o, d, edge_pt)


def test_slab_handles_zero_direction_components():
    lo, hi = (0.0, 0.0, 0.0), (1.0, 1.0, 1.0)
    # A ray lying in the box's face plane x = 0, with zero x component: inside the slab.
    hit, t0, t1 = X.slab((0.0, 0.5, -1.0), (0.0, 0.0, 1.0), lo, hi, 10.0)
    assert hit and math.isfinite(t0) and math.isfinite(t1)
    hit, _, _ = X.slab((-0.1, 0.5, -1.0), (0.0, 0.0, 1.0), lo, hi, 10.0)
    assert not hit
    hit, _, _ = X.slab((0.5, 0.5, -1.0), (-0.0, 0.0, 1.0), lo, hi, 10.0)
    assert hit


def test_degenerate_and_nan_rays_miss_quietly():
    nan = float("nan")
    assert sphere.sphere_hits((nan, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), 1.0)[0] == 0
    assert triangle.triangle_hit((0.0, 0.0, -1.0), (1.0, 0.0, 0.0), (0.0, 0.0, 0.0), (1.0, 0.0, 0.0),
                          (2.0, 0.0, 0.0))[0] == math.inf
    assert box.box_hits((nan, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))[0] == 0


def test_smooth_triangle_normals_interpolate_and_meshes_expand():
    na, nb, nc = (0.0, 0.0, -1.0), (0.6, 0.0, -0.8), (0.0, 0.6, -0.8)
    tri = ir.SmoothTriangle((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), na, nb, nc)
    S = pack(scene([obj(tri, transforms=(ir.Translate((0.0, 0.0, 2.0)),))]))
    for bary in [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.2, 0.3, 0.5), (1 / 3, 1 / 3, 1 / 3)]:
        p = np.array([bary[1], bary[2], 2.0])
        ng, ns = K.prim_normals(S, 0, tuple(p))
        want = sum(w * np.array(n) for w, n in zip(bary, (na, nb, nc)))
        assert np.allclose(ns, want / np.linalg.norm(want), atol=1e-12)
        assert np.allclose(np.abs(ng), (0.0, 0.0, 1.0))
    mesh = ir.Mesh(vertices=((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0)),
                   faces=((0, 1, 2), (0, 2, 3)))
    S = pack(scene([obj(mesh, transforms=(ir.Scale((2.0, 2.0, 2.0)),))]))
    assert list(S.prim_i[:, 0]) == [shapes.CODE["triangle"], shapes.CODE["triangle"]]
    assert list(S.prim_i[:, 4]) == [0, 0]  # one object id for the whole mesh
    # A ray down the shared diagonal hits (watertight), at the scaled position.
    hits = [kernel_hits(S, k, (1.0, 1.0, -1.0), (0.0, 0.0, 1.0)) for k in range(2)]
    assert any(h == [1.0] for h in hits)


@pytest.mark.parametrize("offset", [0.0, 1e3, 1e6], ids=["at0", "at1e3", "at1e6"])
@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3], ids=["s1e-3", "s1", "s1e3"])
@pytest.mark.parametrize("name", ["sphere", "box", "triangle"])
def test_spawned_rays_never_rehit_their_surface(name, scale, offset):
    """docs/robustness.md 7.1-7.2: rays spawned from hit points (offset along the geometric
    normal) leaving a convex surface never hit it again; rays into a sphere hit it once, on
    the far side. Over scales and distances from the origin."""
    shape = dict(SHAPES)[name]
    tf = (ir.Scale((scale,) * 3), ir.Translate((offset, -offset, 0.5 * offset)))
    S = pack(scene([obj(shape, transforms=tf)]))
    m = np.array(compose(tf))
    rng = random.Random(99)
    spawned = 0
    for o, d in rays(rng, 1.0, 200):
        ow = tuple(m[:3, :3] @ o + m[:3, 3])
        dw = m[:3, :3] @ d
        dw = tuple(dw / np.linalg.norm(dw))
        for t in kernel_hits(S, 0, ow, dw):
            if t <= 0:
                continue
            P = K.hit_point(S, 0, ow, dw, t)
            ng, _ = K.prim_normals(S, 0, P)
            for _ in range(5):
                v = np.array([rng.gauss(0, 1) for _ in range(3)])
                v /= np.linalg.norm(v)
                if abs(np.dot(v, ng)) < 1e-3:
                    continue  # (a grazing ray may cross a neighbouring face legitimately)
                outward = np.dot(v, ng) > 0
                o2 = K.offset_origin(S, 0, P, ng, tuple(v))
                again = [u for u in kernel_hits(S, 0, o2, tuple(v)) if u > 0]
                if outward and name != "triangle":
                    assert again == [], (P, v, again)
                elif name == "triangle":
                    assert again == [], (P, v, again)  # either side: a plane is never re-hit
                elif name == "sphere":
                    assert len(again) == 1 and again[0] > 1e-6 * scale, (P, v, again)
                spawned += 1
    assert spawned > 200
