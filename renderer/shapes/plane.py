"""Plane: unit normal n and offset, dot(n, p) = offset; inside is dot(n, p) < offset."""

from __future__ import annotations

import math

import numpy as np

from lang import ir
from renderer.config import jit
from renderer.shapes.frames import EYE, params

NAME, IR = "plane", ir.Plane
INF = math.inf


def pack(shape: ir.Plane):
    n = np.array(shape.normal, float)
    return params(*(n / np.linalg.norm(n)), shape.offset), EYE, None, None


def scale(p) -> float:
    """The coordinate magnitude the plane stands for (for ray offsets): its offset."""
    return abs(p[3])


@jit
def plane_hits(o, d, n, offset):
    """dot(n, p) = offset; inside is dot(n, p) < offset."""
    dn = n[0] * d[0] + n[1] * d[1] + n[2] * d[2]
    if dn == 0.0:
        return 0, INF, INF, INF, INF
    t = (offset - (n[0] * o[0] + n[1] * o[1] + n[2] * o[2])) / dn
    return 1, t, INF, INF, INF


@jit
def plane_inside(p, n, offset):
    return n[0] * p[0] + n[1] * p[1] + n[2] * p[2] < offset


@jit
def hits(pf, i, o, d):
    return plane_hits(o, d, (pf[i, 0], pf[i, 1], pf[i, 2]), pf[i, 3])


@jit
def inside(pf, i, x):
    return plane_inside(x, (pf[i, 0], pf[i, 1], pf[i, 2]), pf[i, 3])


@jit
def normal(pf, i, x):
    return (pf[i, 0], pf[i, 1], pf[i, 2])
