"""3-vectors as tuples of floats: the small arithmetic every kernel uses."""

from __future__ import annotations

import math

from renderer.config import jit


@jit
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@jit
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@jit
def mul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


@jit
def hadamard(a, b):
    return (a[0] * b[0], a[1] * b[1], a[2] * b[2])


@jit
def madd(a, b, s):
    """a + b * s"""
    return (a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s)


@jit
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@jit
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@jit
def length(a):
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@jit
def normalize(a):
    n = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    if n == 0.0:
        return a
    k = 1.0 / n  # one division, not three: the kernel waits on its divider (perf)
    return (a[0] * k, a[1] * k, a[2] * k)


@jit
def neg(a):
    return (-a[0], -a[1], -a[2])


@jit
def max3(a):
    return max(a[0], max(a[1], a[2]))


@jit
def max_abs(a):
    return max(abs(a[0]), max(abs(a[1]), abs(a[2])))


@jit
def xform_point(m, i, c, p):
    """Columns c..c+11 of row i of m hold a 3x4 row-major affine matrix; apply it to p."""
    return (m[i, c] * p[0] + m[i, c + 1] * p[1] + m[i, c + 2] * p[2] + m[i, c + 3],
            m[i, c + 4] * p[0] + m[i, c + 5] * p[1] + m[i, c + 6] * p[2] + m[i, c + 7],
            m[i, c + 8] * p[0] + m[i, c + 9] * p[1] + m[i, c + 10] * p[2] + m[i, c + 11])


@jit
def xform_vector(m, i, c, v):
    return (m[i, c] * v[0] + m[i, c + 1] * v[1] + m[i, c + 2] * v[2],
            m[i, c + 4] * v[0] + m[i, c + 5] * v[1] + m[i, c + 6] * v[2],
            m[i, c + 8] * v[0] + m[i, c + 9] * v[1] + m[i, c + 10] * v[2])


@jit
def xform_normal(m, i, c, n):
    """Normals go by the inverse transpose: pass the object_from_world matrix."""
    return (m[i, c] * n[0] + m[i, c + 4] * n[1] + m[i, c + 8] * n[2],
            m[i, c + 1] * n[0] + m[i, c + 5] * n[1] + m[i, c + 9] * n[2],
            m[i, c + 2] * n[0] + m[i, c + 6] * n[1] + m[i, c + 10] * n[2])
