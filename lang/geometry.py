"""Small vector helpers and the degeneracy tests of shapes, shared by the builder's two
readers (lang/build.py, the general one, and lang/literal.py, its fast path for literal
objects), so that both refuse exactly the same geometry."""

from __future__ import annotations

import math
import sys

# Geometry is degenerate when a length falls below this fraction of the sizes involved:
# a relative test, so a scene in millimetres and one in kilometres are judged alike.
DEGENERATE_REL = 1e-12

# A vector this close to unit length is kept as it is, so that normalising is idempotent and
# the canonical printer's output parses back to the very same floats.
UNIT_TOLERANCE = 4 * sys.float_info.epsilon


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def length(a) -> float:
    return math.hypot(a[0], a[1], a[2])


def normalize(a):
    n = length(a)
    if abs(n - 1.0) <= UNIT_TOLERANCE:
        return a
    return (a[0] / n, a[1] / n, a[2] / n)


def flat_axis(c1, c2) -> str | None:
    """The first axis ('x', 'y', 'z') along which a box from c1 to c2 has no size, or None."""
    for axis, u, v in zip("xyz", c1, c2):
        if abs(u - v) <= DEGENERATE_REL * max(abs(u), abs(v), 1e-300):
            return axis
    return None


def zero_axis(base, cap) -> bool:
    """Whether a cylinder's or cone's axis from base to cap has no length."""
    scale = max(length(base), length(cap), 1e-300)
    return length(sub(cap, base)) <= DEGENERATE_REL * scale


def collinear(a, b, c) -> bool:
    """Whether a triangle's corners are collinear (within DEGENERATE_REL of its size)."""
    ab, ac = sub(b, a), sub(c, a)
    scale = max(length(ab), length(ac), 1e-300)
    return length(cross(ab, ac)) <= DEGENERATE_REL * scale * scale
