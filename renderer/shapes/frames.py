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


def frames(origins, ex, ey, ez) -> np.ndarray:
    """`frame` of many at once, (n, 4, 4): rows (n, 3) each."""
    m = np.zeros((len(origins), 4, 4))
    m[:, :3, 0], m[:, :3, 1], m[:, :3, 2], m[:, :3, 3] = ex, ey, ez, origins
    m[:, 3, 3] = 1.0
    return m


def cross(a, b) -> np.ndarray:
    """np.cross of 3-vectors (rows of (n, 3) arrays), the same floats (each component a
    product minus a product) without its axis handling, which cost 80 microseconds a
    cylinder."""
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _length(a) -> np.ndarray:
    """|a| of rows: the squares summed in order, one square root (no BLAS dot, whose
    summation order is its own), so that one row and many give the same floats."""
    return np.sqrt(a[..., 0] * a[..., 0] + a[..., 1] * a[..., 1] + a[..., 2] * a[..., 2])


def perpendicular_bases(axes) -> tuple[np.ndarray, np.ndarray]:
    """Unit e1, e2 perpendicular to each row of `axes` (n, 3) and to each other."""
    a = np.asarray(axes, float)
    a = a / _length(a)[:, None]
    t = np.zeros_like(a)
    wide = np.abs(a[:, 0]) < 0.9
    t[wide, 0], t[~wide, 1] = 1.0, 1.0
    e1 = cross(a, t)
    e1 /= _length(e1)[:, None]
    return e1, cross(a, e1)


def axial(shapes: list):
    """(base (n, 3), axis cap - base, unit e1, e2 perpendicular to it) of shapes placed by
    a base and a cap (cylinders, cones)."""
    base = np.array([s.base for s in shapes], float).reshape(-1, 3)
    axis = np.array([s.cap for s in shapes], float).reshape(-1, 3) - base
    return (base, axis, *perpendicular_bases(axis))


def first(packed: tuple) -> tuple:
    """`pack` of one shape from its kind's `pack_many` of [shape]: each part's first row."""
    return tuple(part[0] for part in packed)


def perpendicular_basis(axis):
    e1, e2 = perpendicular_bases(np.asarray(axis, float)[None])
    return e1[0], e2[0]
