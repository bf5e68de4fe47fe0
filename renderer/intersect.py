"""Numerics shared by the shapes (renderer/shapes/): sorting roots, and the robust slab test.

Every shape's `hits` returns `(n, t0, t1, t2, t3)`: all roots of the ray with the surface,
sorted, padded with inf (callers keep the range they want). Directions need not be unit:
object space rays keep the world t. Methods follow docs/robustness.md: Haines' sphere
discriminant and stable roots, a watertight triangle test, slabs with zero components handled,
the torus origin moved onto its bounding sphere and its quartic isolated by derivatives.
"""

from __future__ import annotations

import math

from renderer.config import SLAB_PAD, jit

INF = math.inf


@jit
def sort4(a, b, c, d):
    """The four values in ascending order (a sorting network)."""
    if a > b:
        a, b = b, a
    if c > d:
        c, d = d, c
    if a > c:
        a, c = c, a
    if b > d:
        b, d = d, b
    if b > c:
        b, c = c, b
    return a, b, c, d


@jit
def sort_roots(t0, t1, t2, t3):
    """(n, roots sorted): the number of finite roots among four (inf: none)."""
    t0, t1, t2, t3 = sort4(t0, t1, t2, t3)
    n = (t0 < INF) + (t1 < INF) + (t2 < INF) + (t3 < INF)
    return n, t0, t1, t2, t3


@jit
def slab(o, d, lo, hi, tmax):
    """Robust slab test: (hit, t_near, t_far) over [0, tmax]. Zero direction components are
    handled explicitly (0 * inf would be NaN) and t_far is padded (Ize 2013)."""
    t0, t1 = -INF, INF
    for k in range(3):
        if d[k] == 0.0:
            if not lo[k] <= o[k] <= hi[k]:  # (NaN origins miss too)
                return False, INF, -INF
            continue
        inv = 1.0 / d[k]
        tn = (lo[k] - o[k]) * inv
        tf = (hi[k] - o[k]) * inv
        if tn > tf:
            tn, tf = tf, tn
        tf *= SLAB_PAD
        if not tn <= t0:  # written so that NaN propagates (and then misses)
            t0 = tn
        if not tf >= t1:
            t1 = tf
    return t0 <= t1 and t1 >= 0.0 and t0 <= tmax, t0, t1
