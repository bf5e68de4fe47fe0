"""Cylinder: the canonical cone of radius 1 at both ends, scaled by its frame (parameter
open); its routines are the cone's."""

from __future__ import annotations

import numpy as np

from lang import ir
from renderer.config import jit
from renderer.shapes.cone import cone_hits, cone_inside, cone_normal
from renderer.shapes.frames import N_PARAMS, axial, first, frames

NAME, IR = "cylinder", ir.Cylinder


def pack(shape: ir.Cylinder):
    return first(pack_many([shape]))


def pack_many(shapes: list):
    """`pack` of many: rows (n, 18), frames (n, 4, 4), canonical bounds lo, hi (n, 3)."""
    base, axis, e1, e2 = axial(shapes)
    r = np.array([s.radius for s in shapes], float)[:, None]
    rows = np.zeros((len(shapes), N_PARAMS))
    rows[:, 0] = [1.0 if s.open else 0.0 for s in shapes]
    n = len(shapes)
    return (rows, frames(base, e1 * r, e2 * r, axis), np.tile([-1.0, -1.0, 0.0], (n, 1)),
            np.ones((n, 3)))


@jit
def hits(pf, i, o, d):
    return cone_hits(o, d, 1.0, 1.0, pf[i, 0] != 0.0)


@jit
def inside(pf, i, x):
    return cone_inside(x, 1.0, 1.0)


@jit
def normal(pf, i, x):
    return cone_normal(x, 1.0, 1.0, pf[i, 0] != 0.0)
