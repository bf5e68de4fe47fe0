"""Smooth triangle: a triangle with a unit normal per vertex (parameters 9-17), which the
shading normal interpolates."""

from __future__ import annotations

import numpy as np

from lang import ir
from renderer.config import jit
from renderer.shapes import triangle
from renderer.shapes.frames import EYE, params
from renderer.shapes.triangle import barycentric

NAME, IR = "smooth_triangle", ir.SmoothTriangle
hits, inside, normal = triangle.hits, triangle.inside, triangle.normal
SOLID = False


def pack(shape: ir.SmoothTriangle):
    ns = np.array([shape.na, shape.nb, shape.nc], float)
    ns = ns / np.linalg.norm(ns, axis=1, keepdims=True)
    return (params(*np.array([shape.a, shape.b, shape.c], float).reshape(9), *ns.reshape(9)),
            EYE, None, None)


def bake(p, m):
    """As the triangle's, and the normals by m's inverse transpose (unit again)."""
    p, lo, hi = triangle.bake(p, m)
    ns = p[9:18].reshape(3, 3) @ np.linalg.inv(m[:3, :3])
    ns /= np.linalg.norm(ns, axis=1, keepdims=True)
    p[9:18] = ns.reshape(9)
    return p, lo, hi


@jit
def shading_normal(pf, i, x):
    """The vertex normals interpolated at x (barycentric weights)."""
    u, v, w = barycentric(x, (pf[i, 0], pf[i, 1], pf[i, 2]), (pf[i, 3], pf[i, 4], pf[i, 5]),
                          (pf[i, 6], pf[i, 7], pf[i, 8]))
    return (u * pf[i, 9] + v * pf[i, 12] + w * pf[i, 15],
            u * pf[i, 10] + v * pf[i, 13] + w * pf[i, 16],
            u * pf[i, 11] + v * pf[i, 14] + w * pf[i, 17])
