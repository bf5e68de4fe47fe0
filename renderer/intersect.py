"""Ray-primitive intersection, normals and inside tests, in each primitive's own space.

Every `*_hits` returns `(n, t0, t1, t2, t3)`: all roots of the ray with the surface, sorted,
padded with inf (callers keep the range they want). Directions need not be unit: object
space rays keep the world t. Methods follow docs/robustness.md: Haines' sphere
discriminant and stable roots, a watertight triangle test, slabs with zero components handled,
the torus origin moved onto its bounding sphere and its quartic isolated by derivatives.
"""

from __future__ import annotations

import math

from renderer.config import ROOT_TOL, SLAB_PAD, jit

INF = math.inf

# Primitive kinds (the packed `prim_i[:, I_KIND]` values); KIND_NAMES is their order in stats.
K_SPHERE, K_PLANE, K_BOX, K_CYLINDER, K_CONE, K_DISC, K_TORUS, K_TRIANGLE, K_SMOOTH = range(9)
KIND_NAMES = ("sphere", "plane", "box", "cylinder", "cone", "disc", "torus", "triangle",
              "smooth_triangle")
N_KINDS = len(KIND_NAMES)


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
def _pack(t0, t1, t2, t3):
    t0, t1, t2, t3 = sort4(t0, t1, t2, t3)
    n = (t0 < INF) + (t1 < INF) + (t2 < INF) + (t3 < INF)
    return n, t0, t1, t2, t3


# ------------------------------------------------------------------------------------ sphere
@jit
def sphere_hits(o, d, c, r):
    """Haines et al. (Ray Tracing Gems, ch. 7): discriminant a (r^2 - |v|^2) with
    v = f - (f.d/a) d, which has no cancellation of b^2 against a c (and is as accurate near
    tangency as the factored a (r + |v|)(r - |v|), without its square root on a miss);
    stable roots. One reciprocal of a serves both divisions by a."""
    f0, f1, f2 = o[0] - c[0], o[1] - c[1], o[2] - c[2]
    a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    ia = 1.0 / a
    b = f0 * d[0] + f1 * d[1] + f2 * d[2]  # half the usual b
    k = b * ia
    v0, v1, v2 = f0 - k * d[0], f1 - k * d[1], f2 - k * d[2]
    disc = a * (r * r - (v0 * v0 + v1 * v1 + v2 * v2))
    if not disc >= 0.0:
        return 0, INF, INF, INF, INF
    cc = f0 * f0 + f1 * f1 + f2 * f2 - r * r
    q = -(b + math.copysign(math.sqrt(disc), b))
    if q == 0.0:
        return 1, 0.0, INF, INF, INF
    t0, t1 = q * ia, cc / q
    if t0 > t1:
        t0, t1 = t1, t0
    return 2, t0, t1, INF, INF


@jit
def sphere_normal(p, c):
    return (p[0] - c[0], p[1] - c[1], p[2] - c[2])


@jit
def sphere_inside(p, c, r):
    x, y, z = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    return x * x + y * y + z * z < r * r


# ------------------------------------------------------------------------------------- plane
@jit
def plane_hits(o, d, n, offset):
    """dot(n, p) = offset; inside is dot(n, p) < offset."""
    dn = n[0] * d[0] + n[1] * d[1] + n[2] * d[2]
    if dn == 0.0:
        return 0, INF, INF, INF, INF
    t = (offset - (n[0] * o[0] + n[1] * o[1] + n[2] * o[2])) / dn
    return 1, t, INF, INF, INF


@jit
def plane_inside(p, n, offset):
    return n[0] * p[0] + n[1] * p[1] + n[2] * p[2] < offset


# --------------------------------------------------------------------------------------- box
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


@jit
def box_hits(o, d, lo, hi):
    t0, t1 = -INF, INF
    for k in range(3):
        if d[k] == 0.0:
            if not lo[k] <= o[k] <= hi[k]:  # (NaN origins miss too)
                return 0, INF, INF, INF, INF
            continue
        tn = (lo[k] - o[k]) / d[k]
        tf = (hi[k] - o[k]) / d[k]
        if tn > tf:
            tn, tf = tf, tn
        if not tn <= t0:  # written so that NaN propagates (and then misses)
            t0 = tn
        if not tf >= t1:
            t1 = tf
    if not t0 <= t1:
        return 0, INF, INF, INF, INF
    return 2, t0, t1, INF, INF


@jit
def box_normal(p, lo, hi):
    """The outward normal of the face nearest p."""
    best, axis, sign = INF, 0, 1.0
    for k in range(3):
        dl, dh = abs(p[k] - lo[k]), abs(p[k] - hi[k])
        if dl < best:
            best, axis, sign = dl, k, -1.0
        if dh < best:
            best, axis, sign = dh, k, 1.0
    if axis == 0:
        return (sign, 0.0, 0.0)
    if axis == 1:
        return (0.0, sign, 0.0)
    return (0.0, 0.0, sign)


@jit
def box_inside(p, lo, hi):
    return (lo[0] < p[0] < hi[0]) and (lo[1] < p[1] < hi[1]) and (lo[2] < p[2] < hi[2])


# ---------------------------------------------------------------- cone and cylinder (canonical)
@jit
def cone_hits(o, d, r1, r2, is_open):
    """Canonical cone: axis z in [0, 1], radius r1 + (r2 - r1) z; a cylinder is r1 = r2 = 1."""
    k = r2 - r1
    rz = r1 + k * o[2]
    a = d[0] * d[0] + d[1] * d[1] - k * k * d[2] * d[2]
    b = o[0] * d[0] + o[1] * d[1] - k * d[2] * rz  # half b
    c = o[0] * o[0] + o[1] * o[1] - rz * rz
    s0, s1 = INF, INF
    if a != 0.0:
        disc = b * b - a * c
        if disc >= 0.0:
            q = -(b + math.copysign(math.sqrt(disc), b))
            if q != 0.0:
                s0, s1 = q / a, c / q
            else:
                s0 = 0.0
    elif b != 0.0:
        s0 = -c / (2.0 * b)
    # Keep side roots within the axis range.
    if s0 < INF:
        z = o[2] + s0 * d[2]
        if not (0.0 <= z <= 1.0):
            s0 = INF
    if s1 < INF:
        z = o[2] + s1 * d[2]
        if not (0.0 <= z <= 1.0):
            s1 = INF
    c0, c1 = INF, INF
    if not is_open and d[2] != 0.0:
        t = -o[2] / d[2]
        x, y = o[0] + t * d[0], o[1] + t * d[1]
        if x * x + y * y <= r1 * r1 and r1 > 0.0:
            c0 = t
        t = (1.0 - o[2]) / d[2]
        x, y = o[0] + t * d[0], o[1] + t * d[1]
        if x * x + y * y <= r2 * r2 and r2 > 0.0:
            c1 = t
    return _pack(s0, s1, c0, c1)


@jit
def cone_normal(p, r1, r2, is_open):
    k = r2 - r1
    rz = r1 + k * p[2]
    side = (p[0], p[1], -k * rz)
    if is_open:
        return side
    dside = abs(math.sqrt(p[0] * p[0] + p[1] * p[1]) - rz) / math.sqrt(1.0 + k * k)
    if abs(p[2]) < dside and abs(p[2]) <= abs(p[2] - 1.0):
        return (0.0, 0.0, -1.0)
    if abs(p[2] - 1.0) < dside:
        return (0.0, 0.0, 1.0)
    return side


@jit
def cone_inside(p, r1, r2):
    rz = r1 + (r2 - r1) * p[2]
    return 0.0 < p[2] < 1.0 and p[0] * p[0] + p[1] * p[1] < rz * rz


# --------------------------------------------------------------------------- disc (canonical)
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


# --------------------------------------------------------------------------------------- torus
@jit
def _poly(c4, c3, c2, c1, c0, x):
    return (((c4 * x + c3) * x + c2) * x + c1) * x + c0


@jit
def _bisect(c4, c3, c2, c1, c0, lo, hi, flo):
    """The root of the polynomial in [lo, hi], where it changes sign (flo = p(lo))."""
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if hi - lo <= ROOT_TOL * (1.0 + abs(mid)) or mid == lo or mid == hi:
            break
        fm = _poly(c4, c3, c2, c1, c0, mid)
        if (fm < 0.0) == (flo < 0.0) and fm != 0.0:
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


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
            r = b if fb == 0.0 else _bisect(c4, c3, c2, c1, c0, a, b, fa)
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


# ------------------------------------------------------------------------------------ triangle
@jit
def triangle_hit(o, d, a, b, c):
    """Woop, Benthin and Wald's watertight test. Returns (t, u, v, w): barycentrics of a, b, c
    (t = inf on a miss). Shared edges never crack: e(a, b) = -e(b, a) exactly."""
    ax, ay, az = abs(d[0]), abs(d[1]), abs(d[2])
    kz = 0
    if ay > ax:
        kz = 1
    if az > max(ax, ay):
        kz = 2
    kx = (kz + 1) % 3
    ky = (kx + 1) % 3
    if d[kz] < 0.0:
        kx, ky = ky, kx
    dz = d[kz]
    if dz == 0.0:
        return INF, 0.0, 0.0, 0.0
    sx, sy, sz = d[kx] / dz, d[ky] / dz, 1.0 / dz
    a0, a1, a2 = a[kx] - o[kx], a[ky] - o[ky], a[kz] - o[kz]
    b0, b1, b2 = b[kx] - o[kx], b[ky] - o[ky], b[kz] - o[kz]
    c0, c1, c2 = c[kx] - o[kx], c[ky] - o[ky], c[kz] - o[kz]
    ax_, ay_ = a0 - sx * a2, a1 - sy * a2
    bx_, by_ = b0 - sx * b2, b1 - sy * b2
    cx_, cy_ = c0 - sx * c2, c1 - sy * c2
    u = cx_ * by_ - cy_ * bx_
    v = ax_ * cy_ - ay_ * cx_
    w = bx_ * ay_ - by_ * ax_
    if (u < 0.0 or v < 0.0 or w < 0.0) and (u > 0.0 or v > 0.0 or w > 0.0):
        return INF, 0.0, 0.0, 0.0
    det = u + v + w
    if det == 0.0:
        return INF, 0.0, 0.0, 0.0
    t = (u * sz * a2 + v * sz * b2 + w * sz * c2) / det
    return t, u / det, v / det, w / det


@jit
def triangle_hits(o, d, a, b, c):
    t, _, _, _ = triangle_hit(o, d, a, b, c)
    if t < INF:
        return 1, t, INF, INF, INF
    return 0, INF, INF, INF, INF


@jit
def triangle_normal(a, b, c):
    e1 = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    e2 = (c[0] - a[0], c[1] - a[1], c[2] - a[2])
    return (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0])


@jit
def barycentric(p, a, b, c):
    """Barycentric weights of p (on the triangle's plane) for a, b, c."""
    e1 = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
    e2 = (c[0] - a[0], c[1] - a[1], c[2] - a[2])
    e = (p[0] - a[0], p[1] - a[1], p[2] - a[2])
    d11 = e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]
    d12 = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2]
    d22 = e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]
    d1 = e[0] * e1[0] + e[1] * e1[1] + e[2] * e1[2]
    d2 = e[0] * e2[0] + e[1] * e2[1] + e[2] * e2[2]
    den = d11 * d22 - d12 * d12
    if den == 0.0:
        return 1.0, 0.0, 0.0
    v = (d22 * d1 - d12 * d2) / den
    w = (d11 * d2 - d12 * d1) / den
    return 1.0 - v - w, v, w
