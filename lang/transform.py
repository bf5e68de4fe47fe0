"""Transform composition. Column-vector 4x4 matrices as nested tuples: p' = M p.

POV-Ray composes in the order written (row vectors, p' = p * A * B); here that is B @ A.
"""

from __future__ import annotations

import math
from itertools import chain
from operator import attrgetter, itemgetter

from lang.ir import Matrix, Rotate, Scale, Transform, Translate

Mat4 = tuple[tuple[float, float, float, float], ...]

IDENTITY: Mat4 = ((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0),
                  (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))


def matmul(a: Mat4, b: Mat4) -> Mat4:
    # Unrolled entry by entry (a generator per entry took 2.7 times as long, a sum per entry
    # 4 times that: 100,000 objects compose); the same sums in the same order, the same bits.
    (b00, b01, b02, b03), (b10, b11, b12, b13), (b20, b21, b22, b23), (b30, b31, b32, b33) = b
    out = []
    for r0, r1, r2, r3 in a:
        out.append((0.0 + r0 * b00 + r1 * b10 + r2 * b20 + r3 * b30,
                    0.0 + r0 * b01 + r1 * b11 + r2 * b21 + r3 * b31,
                    0.0 + r0 * b02 + r1 * b12 + r2 * b22 + r3 * b32,
                    0.0 + r0 * b03 + r1 * b13 + r2 * b23 + r3 * b33))
    return tuple(out)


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


def compose_stack(transform_lists):
    """`compose` of each list of transforms, as an (n, 4, 4) float64 array, for many at
    once: lists whose transforms are of the same kinds (and rotations about the same axes)
    are composed together, each product the same sums in the same order as `matmul` and
    each rotation's cosine and sine from `math`, so every entry is the same bits as
    `compose` gives (tests/test_pack_shortcuts.py)."""
    import numpy as np

    out = np.empty((len(transform_lists), 4, 4))
    groups: dict[tuple, list[int]] = {}
    for i, ts in enumerate(transform_lists):  # (by type: a call each per transform cost more)
        groups.setdefault(tuple(map(type, ts)), []).append(i)
    for types, rows in groups.items():
        lists = [transform_lists[i] for i in rows]
        values = []
        for at, t in enumerate(types):  # (flattened: numpy reads a list of tuples slowly)
            width = 12 if t is Matrix else 3
            each = map(attrgetter("m" if t is Matrix else "v"), map(itemgetter(at), lists))
            values.append(np.fromiter(chain.from_iterable(each), float, len(rows) * width)
                          .reshape(len(rows), width))
        # each rotation by the axes it turns about (matrix_of's test, v != 0): a column each
        axes = np.stack([(v[:, 0] != 0.0) + 2 * (v[:, 1] != 0.0) + 4 * (v[:, 2] != 0.0)
                         for t, v in zip(types, values) if t is Rotate]
                        or [np.zeros(len(rows), np.int64)], axis=1)
        _, group = np.unique(axes, axis=0, return_inverse=True)
        for g in range(int(group.max()) + 1):
            sub = np.flatnonzero(group.reshape(-1) == g)
            m = np.broadcast_to(np.array(IDENTITY), (len(sub), 4, 4))
            for t, v in zip(types, values):
                m = _matmul_stack(_matrix_stack(t, v[sub]), m)
            out[np.asarray(rows)[sub]] = m
    return out


def _matmul_stack(a, b):
    """`matmul` of stacks of matrices (n, 4, 4): the same operations on every entry."""
    return (0.0 + a[:, :, 0, None] * b[:, None, 0, :] + a[:, :, 1, None] * b[:, None, 1, :]
            + a[:, :, 2, None] * b[:, None, 2, :] + a[:, :, 3, None] * b[:, None, 3, :])


def _matrix_stack(kind, v):
    """`matrix_of` of transforms of one type, (n, 4, 4), from their values v (n, 3), or
    (n, 12) for matrices; rotations all about the same axes (those of v's first row)."""
    import numpy as np

    m = np.zeros((len(v), 4, 4))
    m[:, 3, 3] = 1.0
    if kind is Translate:
        m[:, 0, 0] = m[:, 1, 1] = m[:, 2, 2] = 1.0
        m[:, :3, 3] = v
        return m
    if kind is Scale:
        m[:, 0, 0], m[:, 1, 1], m[:, 2, 2] = v[:, 0], v[:, 1], v[:, 2]
        return m
    if kind is Matrix:  # row-major 4x3 row vectors, transposed
        m[:, :3, :] = v.reshape(-1, 4, 3).transpose(0, 2, 1)
        return m
    m[:, 0, 0] = m[:, 1, 1] = m[:, 2, 2] = 1.0
    for axis in range(3):  # as matrix_of: x first, then y, then z, each onto the last
        if len(v) == 0 or not v[0, axis] != 0.0:
            continue
        r = np.zeros((len(v), 4, 4))
        r[:, 0, 0] = r[:, 1, 1] = r[:, 2, 2] = r[:, 3, 3] = 1.0
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        rad = list(map(math.radians, v[:, axis].tolist()))
        c = np.array(list(map(math.cos, rad)))
        s = np.array(list(map(math.sin, rad)))
        r[:, i, i], r[:, i, j], r[:, j, i], r[:, j, j] = c, -s, s, c
        m = _matmul_stack(r, m)
    return m


# ------------------------------------------------------------------ limits on transforms
# The renderer inverts every primitive's combined transform (its transforms and those of
# every object around it, and the frame it places a cylinder or cone in) in float64, and
# refuses one whose determinant is 0 (renderer/pack.py). The builder refuses, at the
# transform that crosses them, combinations that could come near that:
#
# No direction may shrink by more than this: the determinant then stays above
# MIN_TRANSFORM_SCALE ** 3 = 1e-300, inside float64's range (about 1e-308), so the inverse
# exists; no real scene shrinks by more than 1e-20.
MIN_TRANSFORM_SCALE = 1e-100
# No direction may stretch by more than this, and no translation reach further: the matrix,
# its inverse and the points it moves stay finite (float64 ends near 1.8e308).
MAX_TRANSFORM_SCALE = 1e100

LOG_MIN_SCALE = math.log(MIN_TRANSFORM_SCALE)
LOG_MAX_SCALE = math.log(MAX_TRANSFORM_SCALE)


def _log(x: float) -> float:
    return math.log(x) if x > 0.0 else -math.inf


def log_add(a: float, b: float) -> float:
    """log(e^a + e^b), without overflow."""
    if a < b:
        a, b = b, a
    if b == -math.inf:
        return a
    return a + math.log1p(math.exp(b - a))


def log_bounds(t: Transform) -> tuple[float, float, float]:
    """(log of the least factor by which `t` shrinks a direction, log of the greatest by
    which it stretches one, log of the length of its translation), computed without
    overflow: bounds that compose by adding, whatever the values."""
    if isinstance(t, Translate):
        return 0.0, 0.0, _log(math.hypot(*t.v))
    if isinstance(t, Rotate):
        return 0.0, 0.0, -math.inf
    if isinstance(t, Scale):
        a = [abs(c) for c in t.v]
        return _log(min(a)), _log(max(a)), -math.inf
    if isinstance(t, Matrix):
        import numpy as np
        m = t.m
        linear = np.array(m[:9], dtype=np.float64).reshape(3, 3)
        size = float(np.abs(linear).max())
        move = max(abs(c) for c in m[9:])
        log_move = _log(move) + _log(math.hypot(*(c / move for c in m[9:]))) if move else -math.inf
        if size == 0.0:
            return -math.inf, -math.inf, log_move
        s = np.linalg.svd(linear / size, compute_uv=False)  # singular values, largest first
        return _log(size) + _log(float(s[-1])), _log(size) + _log(float(s[0])), log_move
    raise TypeError(t)


def describe_factor(log_x: float) -> str:
    """A factor given by its natural log, for a message: '1e-110'."""
    if log_x == -math.inf:
        return "0"
    return f"1e{log_x / math.log(10.0):.0f}"
