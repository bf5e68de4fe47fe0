"""Box: corners lo and hi (parameters lo, hi), axis-aligned in object space."""

from __future__ import annotations

import math

import numpy as np

from lang import ir
from renderer.config import jit
from renderer.shapes.frames import EYE, N_PARAMS, params

NAME, IR = "box", ir.Box
INF = math.inf


def pack(shape: ir.Box):
    lo = np.minimum(shape.corner1, shape.corner2)
    hi = np.maximum(shape.corner1, shape.corner2)
    return params(*lo, *hi), EYE, lo, hi


def pack_many(shapes: list):
    """`pack` of many boxes, the same floats: (rows, no frames, lo, hi)."""
    c1 = np.array([s.corner1 for s in shapes], float).reshape(-1, 3)
    c2 = np.array([s.corner2 for s in shapes], float).reshape(-1, 3)
    lo, hi = np.minimum(c1, c2), np.maximum(c1, c2)
    rows = np.zeros((len(shapes), N_PARAMS))
    rows[:, :3], rows[:, 3:6] = lo, hi
    return rows, None, lo, hi


@jit
def box_hits(o, d, lo, hi):
    t0, t1 = -INF, INF
    for k in range(3):
        if d[k] == 0.0:
            if not lo[k] <= o[k] <= hi[k]:  # (NaN origins miss too)
                return 0, INF, INF, INF, INF
            continue
        tn = (lo[k] - o[k]) / d[k]
        tf = (hi[k] - o[k]) / d[k]
        if tn > tf:
            tn, tf = tf, tn
        if not tn <= t0:  # written so that NaN propagates (and then misses)
            t0 = tn
        if not tf >= t1:
            t1 = tf
    if not t0 <= t1:
        return 0, INF, INF, INF, INF
    return 2, t0, t1, INF, INF


@jit
def box_normal(p, lo, hi):
    """The outward normal of the face nearest p."""
    best, axis, sign = INF, 0, 1.0
    for k in range(3):
        dl, dh = abs(p[k] - lo[k]), abs(p[k] - hi[k])
        if dl < best:
            best, axis, sign = dl, k, -1.0
        if dh < best:
            best, axis, sign = dh, k, 1.0
    if axis == 0:
        return (sign, 0.0, 0.0)
    if axis == 1:
        return (0.0, sign, 0.0)
    return (0.0, 0.0, sign)


@jit
def box_inside(p, lo, hi):
    return (lo[0] < p[0] < hi[0]) and (lo[1] < p[1] < hi[1]) and (lo[2] < p[2] < hi[2])


@jit
def hits(pf, i, o, d):
    return box_hits(o, d, (pf[i, 0], pf[i, 1], pf[i, 2]), (pf[i, 3], pf[i, 4], pf[i, 5]))


@jit
def inside(pf, i, x):
    return box_inside(x, (pf[i, 0], pf[i, 1], pf[i, 2]), (pf[i, 3], pf[i, 4], pf[i, 5]))


@jit
def normal(pf, i, x):
    return box_normal(x, (pf[i, 0], pf[i, 1], pf[i, 2]), (pf[i, 3], pf[i, 4], pf[i, 5]))
