"""Torus: in the x-z plane around y, major and minor radii. Its roots come from a quartic,
isolated by its derivatives' roots and refined by safeguarded Newton steps
(docs/robustness.md)."""

from __future__ import annotations

import math

import numpy as np

from lang import ir
from renderer.config import ROOT_TOL, TORUS_OFFSET_REL, jit
from renderer.intersect import sort4
from renderer.shapes.frames import EYE, N_PARAMS, params

NAME, IR = "torus", ir.Torus
INF = math.inf


def pack(shape: ir.Torus):
    e = shape.major + shape.minor
    return (params(shape.major, shape.minor), EYE, np.array([-e, -shape.minor, -e]),
            np.array([e, shape.minor, e]))


def pack_many(shapes: list):
    """`pack` of many tori, the same floats: (rows, no frames, lo, hi)."""
    major = np.array([s.major for s in shapes], float)
    minor = np.array([s.minor for s in shapes], float)
    e = major + minor
    rows = np.zeros((len(shapes), N_PARAMS))
    rows[:, 0], rows[:, 1] = major, minor
    return rows, None, np.stack([-e, -minor, -e], axis=1), np.stack([e, minor, e], axis=1)


@jit
def offset_size(pf, i):
    """Its roots are good to ~1e-10 of its size near tangency (config.TORUS_OFFSET_REL): a
    length in its own space, so a torus far from the origin or scaled down is offset by
    what its own size calls for, not by its distance from the origin."""
    return TORUS_OFFSET_REL * (pf[i, 0] + pf[i, 1])


@jit
def _poly(c4, c3, c2, c1, c0, x):
    return (((c4 * x + c3) * x + c2) * x + c1) * x + c0


@jit
def _poly_slope(c4, c3, c2, c1, c0, x):
    """The polynomial and its derivative at x (Horner's scheme, both at once)."""
    p, dp = c4, 0.0
    for c in (c3, c2, c1, c0):
        dp = dp * x + p
        p = p * x + c
    return p, dp


@jit
def _refine(c4, c3, c2, c1, c0, lo, hi, flo):
    """The root in [lo, hi], where the polynomial changes sign (flo = p(lo)): Newton's steps
    kept inside the shrinking bracket, a bisection wherever a step would leave it or would
    not halve the step before last (Numerical Recipes' rtsafe), until a step is within
    ROOT_TOL. Bisection alone took about 47 evaluations a root, most of a torus test."""
    x = 0.5 * (lo + hi)
    step_old = hi - lo
    step = step_old
    for _ in range(200):
        f, df = _poly_slope(c4, c3, c2, c1, c0, x)
        if f == 0.0:
            return x
        if (f < 0.0) == (flo < 0.0):
            lo = x
        else:
            hi = x
        if df != 0.0 and lo < x - f / df < hi and abs(2.0 * f) <= abs(step_old * df):
            step_old, step = step, f / df
            x_new = x - step
        else:
            step_old, step = step, 0.5 * (hi - lo)
            x_new = lo + step
        if abs(step) <= ROOT_TOL * (1.0 + abs(x_new)) or x_new == x:
            return x_new
        x = x_new
    return x


@jit
def _roots_between(c4, c3, c2, c1, c0, x0, x1, x2, x3, x4):
    """Roots of a polynomial monotone on each of the intervals of the sorted points x0..x4
    (inf marks unused points)."""
    xs = (x0, x1, x2, x3, x4)
    out0, out1, out2, out3 = INF, INF, INF, INF
    n = 0
    for i in range(4):
        a, b = xs[i], xs[i + 1]
        if not b < INF:
            break
        fa, fb = _poly(c4, c3, c2, c1, c0, a), _poly(c4, c3, c2, c1, c0, b)
        if (fa < 0.0) != (fb < 0.0) or fb == 0.0:
            r = b if fb == 0.0 else _refine(c4, c3, c2, c1, c0, a, b, fa)
            if n == 0:
                out0 = r
            elif n == 1:
                out1 = r
            elif n == 2:
                out2 = r
            else:
                out3 = r
            n += 1
    return n, out0, out1, out2, out3


@jit
def _quadratic_critical(a, b, c, lo, hi):
    """Roots of a x^2 + b x + c strictly inside (lo, hi), sorted, inf-padded."""
    r0, r1 = INF, INF
    if a != 0.0:
        disc = b * b - 4.0 * a * c
        if disc >= 0.0:
            q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
            if q != 0.0:
                r0, r1 = q / a, c / q
            else:
                r0 = 0.0
    elif b != 0.0:
        r0 = -c / b
    if r0 > r1:
        r0, r1 = r1, r0
    if not lo < r1 < hi:
        r1 = INF
    if not lo < r0 < hi:
        r0, r1 = r1, INF
    return r0, r1


@jit
def cubic_roots_in(b3, b2, b1, b0, lo, hi):
    k0, k1 = _quadratic_critical(3.0 * b3, 2.0 * b2, b1, lo, hi)
    xs0, xs1, xs2, xs3 = sort4(k0, k1, hi, INF)
    return _roots_between(0.0, b3, b2, b1, b0, lo, xs0, xs1, xs2, xs3)


@jit
def quartic_roots_in(c4, c3, c2, c1, c0, lo, hi):
    """Real roots in [lo, hi]: the derivative's roots split it into monotone pieces."""
    n, k0, k1, k2, _ = cubic_roots_in(4.0 * c4, 3.0 * c3, 2.0 * c2, c1, lo, hi)
    a, b, c, d = sort4(k0 if k0 < hi else INF, k1 if k1 < hi else INF,
                       k2 if k2 < hi else INF, hi)
    return _roots_between(c4, c3, c2, c1, c0, lo, a, b, c, d)


@jit
def torus_hits(o, d, major, minor):
    """Torus in the x-z plane around y. The direction is normalised and the origin moved onto
    the bounding sphere before the quartic is built (POV-Ray's and docs/robustness.md's remedy)."""
    dl = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    dx, dy, dz = d[0] / dl, d[1] / dl, d[2] / dl
    rb = major + minor
    b = o[0] * dx + o[1] * dy + o[2] * dz
    c = o[0] * o[0] + o[1] * o[1] + o[2] * o[2] - rb * rb
    disc = b * b - c
    if not disc > 0.0:
        return 0, INF, INF, INF, INF
    sq = math.sqrt(disc)
    t_out = -b + sq
    if t_out <= 0.0:
        return 0, INF, INF, INF, INF
    shift = max(-b - sq, 0.0)  # start on the bounding sphere (or at o, if inside it)
    ox, oy, oz = o[0] + shift * dx, o[1] + shift * dy, o[2] + shift * dz
    r2 = major * major
    e = ox * ox + oy * oy + oz * oz + r2 - minor * minor
    f = ox * dx + oy * dy + oz * dz
    c3 = 4.0 * f
    c2 = 4.0 * f * f + 2.0 * e - 4.0 * r2 * (dx * dx + dz * dz)
    c1 = 4.0 * f * e - 8.0 * r2 * (ox * dx + oz * dz)
    c0 = e * e - 4.0 * r2 * (ox * ox + oz * oz)
    n, s0, s1, s2, s3 = quartic_roots_in(1.0, c3, c2, c1, c0, 0.0, (t_out - shift) * 1.000001)
    return (n, (shift + s0) / dl, (shift + s1) / dl, (shift + s2) / dl, (shift + s3) / dl)


@jit
def torus_normal(p, major):
    rxz = math.sqrt(p[0] * p[0] + p[2] * p[2])
    if rxz == 0.0:
        return (0.0, 1.0, 0.0)
    k = major / rxz
    return (p[0] - k * p[0], p[1], p[2] - k * p[2])


@jit
def torus_inside(p, major, minor):
    q = math.sqrt(p[0] * p[0] + p[2] * p[2]) - major
    return q * q + p[1] * p[1] < minor * minor


@jit
def hits(pf, i, o, d):
    return torus_hits(o, d, pf[i, 0], pf[i, 1])


@jit
def inside(pf, i, x):
    return torus_inside(x, pf[i, 0], pf[i, 1])


@jit
def normal(pf, i, x):
    return torus_normal(x, pf[i, 0])
