"""Cylinder: the canonical cone of radius 1 at both ends, scaled by its frame (parameter
open); its routines are the cone's."""

from __future__ import annotations

import numpy as np

from lang import ir
from renderer.config import jit
from renderer.shapes.cone import cone_hits, cone_inside, cone_normal
from renderer.shapes.frames import frame, params, perpendicular_basis

NAME, IR = "cylinder", ir.Cylinder


def pack(shape: ir.Cylinder):
    base, cap = np.array(shape.base, float), np.array(shape.cap, float)
    axis = cap - base
    e1, e2 = perpendicular_basis(axis)
    r = shape.radius
    return (params(1.0 if shape.open else 0.0), frame(base, e1 * r, e2 * r, axis),
            np.array([-1.0, -1.0, 0.0]), np.array([1.0, 1.0, 1.0]))


@jit
def hits(pf, i, o, d):
    return cone_hits(o, d, 1.0, 1.0, pf[i, 0] != 0.0)


@jit
def inside(pf, i, x):
    return cone_inside(x, 1.0, 1.0)


@jit
def normal(pf, i, x):
    return cone_normal(x, 1.0, 1.0, pf[i, 0] != 0.0)
