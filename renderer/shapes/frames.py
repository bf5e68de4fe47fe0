"""Frames for shapes packed in a canonical space of their own (cylinder, cone, disc)."""

from __future__ import annotations

import numpy as np

N_PARAMS = 18  # the parameter columns of a primitive row (pack.prim_f[:, :18])
EYE = np.eye(4)


def params(*values) -> np.ndarray:
    """A primitive's parameter row: `values` first, zeros after."""
    p = np.zeros(N_PARAMS)
    p[:len(values)] = values
    return p


def frame(origin, ex, ey, ez) -> np.ndarray:
    """The matrix taking canonical coordinates to the frame (columns ex, ey, ez, origin)."""
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = ex, ey, ez, origin
    return m


def cross(a, b) -> np.ndarray:
    """np.cross of two 3-vectors, the same floats (each component a product minus a product)
    without its axis handling, which cost 80 microseconds a cylinder."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def perpendicular_basis(axis):
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    t = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = cross(a, t)
    e1 /= np.linalg.norm(e1)
    return e1, cross(a, e1)
