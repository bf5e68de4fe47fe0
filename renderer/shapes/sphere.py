"""Sphere: centre and radius, in world coordinates (parameters c, r)."""

from __future__ import annotations

import math

import numpy as np

from lang import ir
from renderer.config import jit
from renderer.shapes.frames import EYE, N_PARAMS
from renderer.vec import dot, madd, sub

NAME, IR = "sphere", ir.Sphere
INF = math.inf


def pack(shape: ir.Sphere):
    """(parameters, object_from_canonical, canonical bounds lo, hi)."""
    rows, lo, hi = pack_rows(np.array([shape.center], float), np.array([shape.radius], float))
    return rows[0], EYE, lo[0], hi[0]


def pack_many(shapes: list):
    """`pack` of many spheres, the same floats: (rows, no frames, lo, hi)."""
    rows, lo, hi = pack_rows(np.array([s.center for s in shapes], float).reshape(-1, 3),
                             np.array([s.radius for s in shapes], float))
    return rows, None, lo, hi


def pack_rows(centres: np.ndarray, radii: np.ndarray):
    """`pack` of many spheres at once, in world coordinates: (parameter rows (n, 18), bounds
    lo, hi (n, 3))."""
    rows = np.zeros((len(radii), N_PARAMS))
    rows[:, :3], rows[:, 3] = centres, radii
    r = radii[:, None]
    return rows, centres - r, centres + r


@jit
def sphere_hits(o, d, c, r):
    """Haines et al. (Ray Tracing Gems, ch. 7): discriminant a (r^2 - |v|^2) with
    v = f - (f.d/a) d, which has no cancellation of b^2 against a c (and is as accurate near
    tangency as the factored a (r + |v|)(r - |v|), without its square root on a miss);
    stable roots. One reciprocal of a serves both divisions by a."""
    f0, f1, f2 = o[0] - c[0], o[1] - c[1], o[2] - c[2]
    a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    ia = 1.0 / a
    b = f0 * d[0] + f1 * d[1] + f2 * d[2]  # half the usual b
    k = b * ia
    v0, v1, v2 = f0 - k * d[0], f1 - k * d[1], f2 - k * d[2]
    disc = a * (r * r - (v0 * v0 + v1 * v1 + v2 * v2))
    if not disc >= 0.0:
        return 0, INF, INF, INF, INF
    cc = f0 * f0 + f1 * f1 + f2 * f2 - r * r
    q = -(b + math.copysign(math.sqrt(disc), b))
    if q == 0.0:
        return 1, 0.0, INF, INF, INF
    t0, t1 = q * ia, cc / q
    if t0 > t1:
        t0, t1 = t1, t0
    return 2, t0, t1, INF, INF


@jit
def sphere_normal(p, c):
    return (p[0] - c[0], p[1] - c[1], p[2] - c[2])


@jit
def sphere_inside(p, c, r):
    x, y, z = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    return x * x + y * y + z * z < r * r


@jit
def sphere_project(c, r, x):
    """x moved radially onto the sphere (c, r) and the unit outward normal there
    (docs/robustness.md 1: hit points re-projected onto the surface); (x, zero) at the centre
    itself."""
    q = sub(x, c)
    lq = math.sqrt(dot(q, q))
    if lq > 0.0:
        k = 1.0 / lq
        n = (q[0] * k, q[1] * k, q[2] * k)
        return madd(c, n, r), n
    return x, (0.0, 0.0, 0.0)


# The kernel's hooks: row i of the primitives' parameters pf, in object coordinates.
@jit
def hits(pf, i, o, d):
    return sphere_hits(o, d, (pf[i, 0], pf[i, 1], pf[i, 2]), pf[i, 3])


@jit
def inside(pf, i, x):
    return sphere_inside(x, (pf[i, 0], pf[i, 1], pf[i, 2]), pf[i, 3])


@jit
def normal(pf, i, x):
    return sphere_normal(x, (pf[i, 0], pf[i, 1], pf[i, 2]))
