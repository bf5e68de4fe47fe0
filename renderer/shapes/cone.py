"""Cone (and, through it, the cylinder): canonical axis z in [0, 1], radius
r1 + (r2 - r1) z, capped unless open (parameters r1, r2, open)."""

from __future__ import annotations

import math

import numpy as np

from lang import ir
from renderer.config import jit
from renderer.intersect import sort_roots
from renderer.shapes.frames import N_PARAMS, axial, first, frames

NAME, IR = "cone", ir.Cone
INF = math.inf


def pack(shape: ir.Cone):
    return first(pack_many([shape]))


def pack_many(shapes: list):
    """`pack` of many: rows (n, 18), frames (n, 4, 4), canonical bounds lo, hi (n, 3)."""
    base, axis, e1, e2 = axial(shapes)
    r1 = np.array([s.base_radius for s in shapes], float)
    r2 = np.array([s.cap_radius for s in shapes], float)
    rm = np.maximum(r1, r2)
    rows = np.zeros((len(shapes), N_PARAMS))
    rows[:, 0], rows[:, 1] = r1, r2
    rows[:, 2] = [1.0 if s.open else 0.0 for s in shapes]
    zero, one = np.zeros(len(shapes)), np.ones(len(shapes))
    return (rows, frames(base, e1, e2, axis), np.stack([-rm, -rm, zero], axis=1),
            np.stack([rm, rm, one], axis=1))


@jit
def cone_hits(o, d, r1, r2, is_open):
    """Canonical cone: axis z in [0, 1], radius r1 + (r2 - r1) z; a cylinder is r1 = r2 = 1."""
    k = r2 - r1
    rz = r1 + k * o[2]
    a = d[0] * d[0] + d[1] * d[1] - k * k * d[2] * d[2]
    b = o[0] * d[0] + o[1] * d[1] - k * d[2] * rz  # half b
    c = o[0] * o[0] + o[1] * o[1] - rz * rz
    s0, s1 = INF, INF
    if a != 0.0:
        disc = b * b - a * c
        if disc >= 0.0:
            q = -(b + math.copysign(math.sqrt(disc), b))
            if q != 0.0:
                s0, s1 = q / a, c / q
            else:
                s0 = 0.0
    elif b != 0.0:
        s0 = -c / (2.0 * b)
    # Keep side roots within the axis range.
    if s0 < INF:
        z = o[2] + s0 * d[2]
        if not (0.0 <= z <= 1.0):
            s0 = INF
    if s1 < INF:
        z = o[2] + s1 * d[2]
        if not (0.0 <= z <= 1.0):
            s1 = INF
    c0, c1 = INF, INF
    if not is_open and d[2] != 0.0:
        t = -o[2] / d[2]
        x, y = o[0] + t * d[0], o[1] + t * d[1]
        if x * x + y * y <= r1 * r1 and r1 > 0.0:
            c0 = t
        t = (1.0 - o[2]) / d[2]
        x, y = o[0] + t * d[0], o[1] + t * d[1]
        if x * x + y * y <= r2 * r2 and r2 > 0.0:
            c1 = t
    return sort_roots(s0, s1, c0, c1)


@jit
def cone_normal(p, r1, r2, is_open):
    k = r2 - r1
    rz = r1 + k * p[2]
    side = (p[0], p[1], -k * rz)
    if is_open:
        return side
    dside = abs(math.sqrt(p[0] * p[0] + p[1] * p[1]) - rz) / math.sqrt(1.0 + k * k)
    if abs(p[2]) < dside and abs(p[2]) <= abs(p[2] - 1.0):
        return (0.0, 0.0, -1.0)
    if abs(p[2] - 1.0) < dside:
        return (0.0, 0.0, 1.0)
    return side


@jit
def cone_inside(p, r1, r2):
    rz = r1 + (r2 - r1) * p[2]
    return 0.0 < p[2] < 1.0 and p[0] * p[0] + p[1] * p[1] < rz * rz


@jit
def hits(pf, i, o, d):
    return cone_hits(o, d, pf[i, 0], pf[i, 1], pf[i, 2] != 0.0)


@jit
def inside(pf, i, x):
    return cone_inside(x, pf[i, 0], pf[i, 1])


@jit
def normal(pf, i, x):
    return cone_normal(x, pf[i, 0], pf[i, 1], pf[i, 2] != 0.0)
