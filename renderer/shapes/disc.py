"""Disc: canonical, in z = 0 with normal +z, radius and hole radius; inside is z < 0."""

from __future__ import annotations

import math

import numpy as np

from lang import ir
from renderer.config import jit
from renderer.shapes.frames import frame, params, perpendicular_basis

NAME, IR = "disc", ir.Disc
INSIDE_BOUNDED = False  # (inside: the half-space behind it, as POV-Ray's)
INF = math.inf


def pack(shape: ir.Disc):
    n = np.array(shape.normal, float)
    n /= np.linalg.norm(n)
    e1, e2 = perpendicular_basis(n)
    r = shape.radius
    return (params(shape.radius, shape.hole_radius),
            frame(np.array(shape.center, float), e1, e2, n),
            np.array([-r, -r, 0.0]), np.array([r, r, 0.0]))


@jit
def disc_hits(o, d, radius, hole):
    """Canonical disc in z = 0 with normal +z; inside is z < 0."""
    if d[2] == 0.0:
        return 0, INF, INF, INF, INF
    t = -o[2] / d[2]
    x, y = o[0] + t * d[0], o[1] + t * d[1]
    r2 = x * x + y * y
    if r2 > radius * radius or r2 < hole * hole:
        return 0, INF, INF, INF, INF
    return 1, t, INF, INF, INF


@jit
def hits(pf, i, o, d):
    return disc_hits(o, d, pf[i, 0], pf[i, 1])


@jit
def inside(pf, i, x):
    return x[2] < 0.0


@jit
def normal(pf, i, x):
    return (0.0, 0.0, 1.0)
