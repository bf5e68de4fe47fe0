"""Prism (POV-Ray's, with straight edges): packed as pieces whose parity is the prism.

For any point c, a point lies inside a polygon by the even-odd rule exactly when it lies in
an odd number of the triangles (c, a, b) over the polygon's edges a -> b (the triangles
containing it are those whose edge a ray from c through the point crosses beyond it). So a
prism is the parity (`pack.OP_XOR`) of one piece per edge: the triangle (c, a, b) swept
along y from height1 to height2, or with conic_sweep the cone from the origin over it cut at
those heights (the outline at height y is the points times y). Each piece is bounded by five
planes, a convex solid (two joined at the apex when a conic sweep spans y = 0), so its hits
are the plane crossings that lie on it. Faces shared by two pieces cancel in the parity.

Parameters of a piece: c, a, b as (x, z), counter-clockwise; height1, height2; conic (0/1);
open (0/1: no caps); the inverse lengths of the edges c->a, a->b, b->c; the triangle's
bounds in (x, z) (umin, umax, vmin, vmax); the slack of its faces' tests (piece_slack). A prism's pieces share one frame (pack), so a
parity is taken in object space at once (kernel/csg.parities).
"""

from __future__ import annotations

import math

import numpy as np

from lang import ir
from renderer.config import PRISM_EDGE_REL, PRISM_SLACK_MARGIN, jit
from renderer.shapes.frames import N_PARAMS

NAME, IR = "prism", ir.Prism
INF = math.inf
# The fan's apex goes near the outline's centre but off its symmetry planes, where cameras
# often are (a ray lying in a face that two pieces share is in neither), and where no edge is
# seen nearly edge-on from it (a sliver piece has faces nearly coincident with its
# neighbours'): the best of these offsets, in units of the outline's size.
_APEX_TRIES = ((0.0137, 0.0291), (-0.0243, 0.0119), (0.0311, -0.0207), (-0.0173, -0.0333),
               (0.137, 0.291), (-0.243, 0.119), (0.311, -0.207), (-0.173, -0.333))
# An edge whose fan triangle's doubled area is below this fraction of the outline's size
# squared is in line with the apex: its piece would have no inside, and is left out.
IN_LINE_REL = 1e-12


def parts(shape: ir.Prism):
    """(parameters (n, 18), object-space bounds lo (n, 3), hi (n, 3)) of the prism's pieces:
    one per edge that is not seen edge-on from the fan's apex."""
    edges = np.array(ir.prism_edges(shape.points), float).reshape(-1, 4)
    a, b = edges[:, 0:2], edges[:, 2:4]
    pts = np.array(shape.points, float)
    lo2, hi2 = pts.min(axis=0), pts.max(axis=0)
    centre, size = (lo2 + hi2) / 2, max(float(np.max(hi2 - lo2)), 1e-300)
    best = None
    for dx, dz in _APEX_TRIES:  # the apex seeing the edges at the widest smallest angle
        c = centre + size * np.array([dx, dz])
        ca, cb = a - c, b - c
        cross = ca[:, 0] * cb[:, 1] - ca[:, 1] * cb[:, 0]
        keep = np.abs(cross) > IN_LINE_REL * size * size  # in line with the apex: no piece
        sines = np.abs(cross) / np.maximum(np.linalg.norm(ca, axis=1)
                                           * np.linalg.norm(cb, axis=1), 1e-300)
        worst = float(np.min(sines[keep])) if keep.any() else 0.0
        if best is None or worst > best[0]:
            best = (worst, c, cross, keep)
    _, c, cross, keep = best
    a, b, cross = a[keep], b[keep], cross[keep]
    ccw = cross > 0
    first = np.where(ccw[:, None], a, b)
    second = np.where(ccw[:, None], b, a)
    n = len(first)
    p = np.zeros((n, N_PARAMS))
    p[:, 0:2] = c
    p[:, 2:4] = first
    p[:, 4:6] = second
    p[:, 6], p[:, 7] = shape.height1, shape.height2
    p[:, 8] = 1.0 if shape.conic else 0.0
    p[:, 9] = 1.0 if shape.open else 0.0
    xz = np.stack([np.broadcast_to(c, (n, 2)), first, second], axis=1)  # (n, 3, 2)
    for k in range(3):
        p[:, 10 + k] = 1.0 / np.linalg.norm(xz[:, (k + 1) % 3] - xz[:, k], axis=1)
    p[:, 13], p[:, 14] = xz[:, :, 0].min(axis=1), xz[:, :, 0].max(axis=1)
    p[:, 15], p[:, 16] = xz[:, :, 1].min(axis=1), xz[:, :, 1].max(axis=1)
    p[:, 17] = PRISM_EDGE_REL * np.abs(xz).reshape(n, 6).max(axis=1)  # the slack (piece_slack)
    if shape.conic:
        hs = [shape.height1, shape.height2] + ([0.0] if shape.height1 < 0.0 < shape.height2
                                                else [])
        corners = np.concatenate([xz * h for h in hs], axis=1)
    else:
        corners = xz
    lo = np.stack([corners[:, :, 0].min(axis=1), np.full(n, shape.height1),
                   corners[:, :, 1].min(axis=1)], axis=1)
    hi = np.stack([corners[:, :, 0].max(axis=1), np.full(n, shape.height2),
                   corners[:, :, 1].max(axis=1)], axis=1)
    return p, lo, hi


@jit(inline='always')
def in_triangle(pf, i, u, v, slack):
    """Is (u, v) within `slack` of the piece's triangle (c, a, b)? (Distances to the left of
    each edge, counter-clockwise: inside is to the left of all three.)"""
    if not (pf[i, 13] - slack <= u <= pf[i, 14] + slack
            and pf[i, 15] - slack <= v <= pf[i, 16] + slack):
        return False
    cx, cz, ax, az, bx, bz = pf[i, 0], pf[i, 1], pf[i, 2], pf[i, 3], pf[i, 4], pf[i, 5]
    return (((ax - cx) * (v - cz) - (az - cz) * (u - cx)) * pf[i, 10] >= -slack
            and ((bx - ax) * (v - az) - (bz - az) * (u - ax)) * pf[i, 11] >= -slack
            and ((cx - bx) * (v - bz) - (cz - bz) * (u - bx)) * pf[i, 12] >= -slack)


@jit
def in_triangle_open(pf, i, u, v):
    """Is (u, v) strictly inside the piece's triangle? (A point on a face that pieces share
    is in none of them, so that the apex, which every piece shares, adds nothing to a
    parity.)"""
    if not (pf[i, 13] < u < pf[i, 14] and pf[i, 15] < v < pf[i, 16]):
        return False
    cx, cz, ax, az, bx, bz = pf[i, 0], pf[i, 1], pf[i, 2], pf[i, 3], pf[i, 4], pf[i, 5]
    return ((ax - cx) * (v - cz) - (az - cz) * (u - cx) > 0.0
            and (bx - ax) * (v - az) - (bz - az) * (u - ax) > 0.0
            and (cx - bx) * (v - bz) - (cz - bz) * (u - bx) > 0.0)


@jit
def offset_size(pf, i):
    """Its faces' tests reach past their edges by the slack (piece_slack), in its own space:
    ray offsets and CSG probes must see past that, by PRISM_SLACK_MARGIN."""
    s, sy = piece_slack(pf, i)
    return PRISM_SLACK_MARGIN * max(s, sy)


@jit(inline='always')
def piece_slack(pf, i):
    """How far the faces' tests reach past their edges, so that a ray through an edge shared
    by two faces meets at least one (PRISM_EDGE_REL of the piece's size)."""
    return pf[i, 17], PRISM_EDGE_REL * max(abs(pf[i, 6]), abs(pf[i, 7]))


@jit(inline='always')
def on_piece(pf, i, x, slack, slack_y):
    """Is the object-space point x (on one of the piece's planes) on the piece, within the
    slack?"""
    y = x[1]
    if not (pf[i, 6] - slack_y <= y <= pf[i, 7] + slack_y):
        return False
    if pf[i, 8] != 0.0:  # conic: the outline at height y is the triangle times y
        if y == 0.0:
            return False
        return in_triangle(pf, i, x[0] / y, x[2] / y, slack)
    return in_triangle(pf, i, x[0], x[2], slack)


@jit(inline='always')
def side_plane(pf, i, k):
    """The plane of side k (0: c->a, 1: a->b, 2: b->c) as (normal, offset): dot(n, x) = w,
    n outward (above y = 0 for a conic piece)."""
    j, m = 2 * k, (2 * k + 2) % 6
    px, pz, rx, rz = pf[i, j], pf[i, j + 1], pf[i, m], pf[i, m + 1]
    if pf[i, 8] != 0.0:  # through the origin and the edge's two corners at y = 1
        n = (rz - pz, pz * rx - px * rz, px - rx)  # (p.x, 1, p.z) x (r.x, 1, r.z)
        # outward: away from the triangle's centroid at y = 1
        gx = (pf[i, 0] + pf[i, 2] + pf[i, 4]) / 3.0
        gz = (pf[i, 1] + pf[i, 3] + pf[i, 5]) / 3.0
        if n[0] * gx + n[1] + n[2] * gz > 0.0:
            n = (-n[0], -n[1], -n[2])
        return n, 0.0
    n = (rz - pz, 0.0, px - rx)  # right of p -> r: outward for a counter-clockwise triangle
    return n, n[0] * px + n[2] * pz


@jit(inline='always')
def order(a, b):
    return (a, b) if a <= b else (b, a)


@jit(inline='always')
def sort5(a, b, c, d, e):
    """The five values in ascending order (a sorting network of nine exchanges)."""
    a, b = order(a, b)
    d, e = order(d, e)
    c, e = order(c, e)
    c, d = order(c, d)
    a, d = order(a, d)
    a, c = order(a, c)
    b, e = order(b, e)
    b, d = order(b, d)
    b, c = order(b, c)
    return a, b, c, d, e


@jit(inline='always')
def cap_hit(pf, i, k, o, d, slack, slack_y):
    """Where the ray meets cap k (0: height1, 1: height2), or inf."""
    if pf[i, 9] != 0.0 or d[1] == 0.0:
        return INF
    h = pf[i, 6 + k]
    t = (h - o[1]) / d[1]
    if on_piece(pf, i, (o[0] + t * d[0], h, o[2] + t * d[2]), slack, slack_y):
        return t
    return INF


@jit(inline='always')
def side_hit(pf, i, k, o, d, slack, slack_y):
    """Where the ray meets side k, or inf."""
    n, w = side_plane(pf, i, k)
    den = n[0] * d[0] + n[1] * d[1] + n[2] * d[2]
    if den == 0.0:
        return INF
    t = (w - (n[0] * o[0] + n[1] * o[1] + n[2] * o[2])) / den
    if on_piece(pf, i, (o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]), slack, slack_y):
        return t
    return INF


@jit(inline='always')
def scaled_range(lo, hi, h1, h2):
    """The range of s * u for u in [lo, hi] and s in [h1, h2]."""
    a, b, c, e = lo * h1, lo * h2, hi * h1, hi * h2
    return min(min(a, b), min(c, e)), max(max(a, b), max(c, e))


@jit(inline='always')
def misses_box(pf, i, o, d, slack, slack_y):
    """Does the ray miss the piece's bounds (grown by the slack)? A cheap test first, with no
    division: most of a prism's pieces are far from a ray that meets the prism. The ray
    misses if it heads away from the bounds along an axis (POV-Ray's test of each segment's
    rectangle), or if in (x, z) all four corners lie to one side of it."""
    h1, h2 = pf[i, 6], pf[i, 7]
    if pf[i, 8] != 0.0:  # conic: the triangle's bounds times every height in [h1, h2]
        x0, x1 = scaled_range(pf[i, 13], pf[i, 14], h1, h2)
        z0, z1 = scaled_range(pf[i, 15], pf[i, 16], h1, h2)
        pad = slack * max(abs(h1), abs(h2))
    else:
        x0, x1, z0, z1 = pf[i, 13], pf[i, 14], pf[i, 15], pf[i, 16]
        pad = slack
    x0, x1, z0, z1 = x0 - pad, x1 + pad, z0 - pad, z1 + pad
    dx, dz = d[0], d[2]
    if ((dx >= 0.0 and o[0] > x1) or (dx <= 0.0 and o[0] < x0) or (dz >= 0.0 and o[2] > z1)
            or (dz <= 0.0 and o[2] < z0) or (d[1] >= 0.0 and o[1] > h2 + slack_y)
            or (d[1] <= 0.0 and o[1] < h1 - slack_y)):
        return True
    a = dx * (z0 - o[2]) - dz * (x0 - o[0])
    b = dx * (z0 - o[2]) - dz * (x1 - o[0])
    c = dx * (z1 - o[2]) - dz * (x0 - o[0])
    e = dx * (z1 - o[2]) - dz * (x1 - o[0])
    return (a > 0.0 and b > 0.0 and c > 0.0 and e > 0.0) or (a < 0.0 and b < 0.0 and c < 0.0
                                                            and e < 0.0)


@jit
def hits(pf, i, o, d):
    slack, slack_y = piece_slack(pf, i)
    if misses_box(pf, i, o, d, slack, slack_y):
        return 0, INF, INF, INF, INF
    t0, t1, t2, t3, t4 = sort5(cap_hit(pf, i, 0, o, d, slack, slack_y),
                               cap_hit(pf, i, 1, o, d, slack, slack_y),
                               side_hit(pf, i, 0, o, d, slack, slack_y),
                               side_hit(pf, i, 1, o, d, slack, slack_y),
                               side_hit(pf, i, 2, o, d, slack, slack_y))
    n = int(t0 < INF) + int(t1 < INF) + int(t2 < INF) + int(t3 < INF)
    return n, t0, t1, t2, t3


@jit
def inside(pf, i, x):
    y = x[1]
    if not (pf[i, 6] < y < pf[i, 7]):
        return False
    if pf[i, 8] != 0.0:
        if y == 0.0:
            return False
        return in_triangle_open(pf, i, x[0] / y, x[2] / y)
    return in_triangle_open(pf, i, x[0], x[2])


@jit
def normal(pf, i, x):
    """The outward normal of the face nearest x."""
    best = INF
    out = (0.0, 1.0, 0.0)
    if pf[i, 9] == 0.0:
        d1, d2 = abs(x[1] - pf[i, 6]), abs(x[1] - pf[i, 7])
        if d1 < d2:
            best, out = d1, (0.0, -1.0, 0.0)
        else:
            best, out = d2, (0.0, 1.0, 0.0)
    for k in range(3):
        n, w = side_plane(pf, i, k)
        length = math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2])
        dist = abs(n[0] * x[0] + n[1] * x[1] + n[2] * x[2] - w) / length
        if dist < best:
            best = dist
            out = n if (pf[i, 8] == 0.0 or x[1] >= 0.0) else (-n[0], -n[1], -n[2])
    return out
