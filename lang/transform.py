"""Transform composition. Column-vector 4x4 matrices as nested tuples: p' = M p.

POV-Ray composes in the order written (row vectors, p' = p * A * B); here that is B @ A.
"""

from __future__ import annotations

import math

from lang.ir import Matrix, Rotate, Scale, Transform, Translate

Mat4 = tuple[tuple[float, float, float, float], ...]

IDENTITY: Mat4 = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0),
                  (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))


def matmul(a: Mat4, b: Mat4) -> Mat4:
    return tuple(tuple(sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4))
                 for i in range(4))


def _rotation(axis: int, degrees: float) -> Mat4:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    m = [list(r) for r in IDENTITY]
    i, j = [(1, 2), (2, 0), (0, 1)][axis]  # Rx, Ry, Rz in standard right-handed form
    m[i][i], m[i][j], m[j][i], m[j][j] = c, -s, s, c
    return tuple(tuple(r) for r in m)


def matrix_of(t: Transform) -> Mat4:
    """One transform as a column-vector matrix."""
    if isinstance(t, Translate):
        x, y, z = t.v
        return ((1.0, 0.0, 0.0, x), (0.0, 1.0, 0.0, y), (0.0, 0.0, 1.0, z), (0.0, 0.0, 0.0, 1.0))
    if isinstance(t, Scale):
        x, y, z = t.v
        return ((x, 0.0, 0.0, 0.0), (0.0, y, 0.0, 0.0), (0.0, 0.0, z, 0.0), (0.0, 0.0, 0.0, 1.0))
    if isinstance(t, Rotate):
        m = IDENTITY
        for axis in range(3):  # x first, then y, then z
            if t.v[axis] != 0.0:
                m = matmul(_rotation(axis, t.v[axis]), m)
        return m
    if isinstance(t, Matrix):
        r = t.m  # row-major 4x3, row vectors: transpose into column form
        return ((r[0], r[3], r[6], r[9]), (r[1], r[4], r[7], r[10]),
                (r[2], r[5], r[8], r[11]), (0.0, 0.0, 0.0, 1.0))
    raise TypeError(t)


def compose(transforms) -> Mat4:
    """The matrix of transforms applied in the order written (first one first)."""
    m = IDENTITY
    for t in transforms:
        m = matmul(matrix_of(t), m)
    return m
