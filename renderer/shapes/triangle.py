"""Triangle: vertices a, b, c in world coordinates (a transform is baked into them); it
has no inside."""

from __future__ import annotations

import math

import numpy as np

from lang import ir
from renderer.config import jit
from renderer.shapes.frames import EYE, params

NAME, IR = "triangle", ir.Triangle
SOLID = False  # no inside: `inside` is always False
INF = math.inf


def pack(shape: ir.Triangle):
    return params(*np.array([shape.a, shape.b, shape.c], float).reshape(9)), EYE, None, None


def bake(p, m):
    """(parameters, bounds lo, hi) with the transform m applied: world-space vertices."""
    p = p.copy()
    pts = p[:9].reshape(3, 3) @ m[:3, :3].T + m[:3, 3]
    p[:9] = pts.reshape(9)
    return p, pts.min(axis=0), pts.max(axis=0)


@jit
def triangle_hit(o, d, a, b, c):
    """Woop, Benthin and Wald's watertight test. Returns (t, u, v, w): barycentrics of a, b, c
    (t = inf on a miss). Shared edges never crack: e(a, b) = -e(b, a) exactly."""
    ax, ay, az = abs(d[0]), abs(d[1]), abs(d[2])
    kz = 0
    if ay > ax:
        kz = 1
    if az > max(ax, ay):
        kz = 2
    kx = (kz + 1) % 3
    ky = (kx + 1) % 3
    if d[kz] < 0.0:
        kx, ky = ky, kx
    dz = d[kz]
    if dz == 0.0:
        return INF, 0.0, 0.0, 0.0
    sx, sy, sz = d[kx] / dz, d[ky] / dz, 1.0 / dz
    a0, a1, a2 = a[kx] - o[kx], a[ky] - o[ky], a[kz] - o[kz]
    b0, b1, b2 = b[kx] - o[kx], b[ky] - o[ky], b[kz] - o[kz]
    c0, c1, c2 = c[kx] - o[kx], c[ky] - o[ky], c[kz] - o[kz]
    ax_, ay_ = a0 - sx * a2, a1 - sy * a2
    bx_, by_ = b0 - sx * b2, b1 - sy * b2
    cx_, cy_ = c0 - sx * c2, c1 - sy * c2
    u = cx_ * by_ - cy_ * bx_
    v = ax_ * cy_ - ay_ * cx_
    w = bx_ * ay_ - by_ * ax_
    if (u < 0.0 or v < 0.0 or w < 0.0) and (u > 0.0 or v > 0.0 or w > 0.0):
        return INF, 0.0, 0.0, 0.0
    det = u + v + w
    if det == 0.0:
        return INF, 0.0, 0.0, 0.0
    t = (u * sz * a2 + v * sz * b2 + w * sz * c2) / det
    return t, u / det, v / det, w / det


@jit
def triangle_hits(o, d, a, b, c):
    t, _, _, _ = triangle_hit(o, d, a, b, c)
    if t < INF:
        return 1, t, INF, INF, INF
    return 0, INF, INF, INF, INF


@jit
def triangle_normal(a, b, c):
    e1 = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    e2 = (c[0] - a[0], c[1] - a[1], c[2] - a[2])
    return (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0])


@jit
def barycentric(p, a, b, c):
    """Barycentric weights of p (on the triangle's plane) for a, b, c."""
    e1 = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    e2 = (c[0] - a[0], c[1] - a[1], c[2] - a[2])
    e = (p[0] - a[0], p[1] - a[1], p[2] - a[2])
    d11 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]
    d12 = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2]
    d22 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]
    d1 = e[0] * e1[0] + e[1] * e1[1] + e[2] * e1[2]
    d2 = e[0] * e2[0] + e[1] * e2[1] + e[2] * e2[2]
    den = d11 * d22 - d12 * d12
    if den == 0.0:
        return 1.0, 0.0, 0.0
    v = (d22 * d1 - d12 * d2) / den
    w = (d11 * d2 - d12 * d1) / den
    return 1.0 - v - w, v, w


@jit
def hits(pf, i, o, d):
    return triangle_hits(o, d, (pf[i, 0], pf[i, 1], pf[i, 2]), (pf[i, 3], pf[i, 4], pf[i, 5]),
                         (pf[i, 6], pf[i, 7], pf[i, 8]))


@jit
def inside(pf, i, x):
    return False


@jit
def normal(pf, i, x):
    return triangle_normal((pf[i, 0], pf[i, 1], pf[i, 2]), (pf[i, 3], pf[i, 4], pf[i, 5]),
                           (pf[i, 6], pf[i, 7], pf[i, 8]))
