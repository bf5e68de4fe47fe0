"""The bounding box of an intersection of half-spaces w . x <= c: what a CSG intersection of
planes (a prism, a gem, a die cut by planes) encloses, which the planes' own infinite
bounds do not say. Pure numpy, at packing time.

A bounded face of the box is attained at a corner of the region, and each corner is where
three of its faces meet: every triple of faces is solved, and the solutions that lie in all
the half-spaces are the corners. A direction u is bounded where u is a non-negative sum of
at most three of the faces' normals (Farkas' lemma, with Caratheodory's: three
independent ones, two, or one); the others are infinite. A huge box around
everything is added as six more faces, so that a region with few faces has corners too.
"""

from __future__ import annotations

import itertools

import numpy as np

# Three faces whose normals' triple product, over the product of their lengths, is below
# this meet in no corner that is worth solving for: they (nearly) share a direction, as
# parallel faces or the vertical faces of a prism do, whose triple products round to about
# 1e-17 rather than 0. (A corner made only by faces meeting at under 1e-8 radians would be
# missed: no scene of ours has one.)
SINGULAR = 1e-8

# A solved corner may lie outside the other faces by this much of its size and of their
# offsets: the solve's rounding, at most about 1e-8 of the corner's size for triples above
# SINGULAR, with room to spare (a stray near-corner can only widen the box).
FEASIBLE_REL = 1e-6

# The surrounding box's half-size, over the region's scale (1 + the faces' largest
# distance from the origin); a corner beyond half of it is taken as unbounded.
FAR = 1e8

# A direction is bounded where its weights on three normals are all >= -this (of the
# largest): axis-aligned faces give weights of exactly 0 that may round to -1e-17.
WEIGHT_TOL = 1e-12

# A direction lies in the plane of two normals, or along one, where it is off it by less
# than this of their lengths (the zero components of turned normals round to about 1e-17).
PLANAR_TOL = 1e-12

# More faces than this are not worth the triples (C(n, 3) of them): no box.
MAX_FACES = 48


def halfspace_box(w, c, slack=None):
    """(lo, hi, grow) of the region {x : w[i] . x <= c[i] for all i} (w (n, 3), c (n,)):
    its bounding box, inf where it is unbounded (and for more than MAX_FACES faces, or a
    region found empty, whose box is left infinite, never empty); grow bounds how far a
    corner moves, in the infinity norm, per unit by which every face i moves out by
    slack[i] (default |w[i]|_1: a point within e of the region in each coordinate), so
    that a box padded by grow * e holds the region grown by e."""
    w = np.asarray(w, float).reshape(-1, 3)
    c = np.asarray(c, float).reshape(-1)
    n = len(w)
    inf = (np.full(3, -np.inf), np.full(3, np.inf), 1.0)
    if n == 0 or n > MAX_FACES or not (np.all(np.isfinite(w)) and np.all(np.isfinite(c))):
        return inf
    length = np.sqrt((w * w).sum(axis=1))
    if np.any(length == 0.0):
        return inf
    slack = np.abs(w).sum(axis=1) if slack is None else np.asarray(slack, float)
    far = FAR * (1.0 + np.max(np.abs(c) / length))
    # the faces and the surrounding box's six, which do not move (slack 0)
    W = np.concatenate([w, np.eye(3), -np.eye(3)])
    C = np.concatenate([c, np.full(6, far)])
    s = np.concatenate([slack, np.zeros(6)])
    L = np.concatenate([length, np.ones(6)])
    tri = np.array(list(itertools.combinations(range(n + 6), 3)), np.int64)
    tri = tri[tri[:, 0] < n]  # (at least one real face: the box's own corners are far)
    A = W[tri]  # (t, 3, 3), rows the faces' normals
    det = np.linalg.det(A)
    ok = np.abs(det) > SINGULAR * L[tri].prod(axis=1)
    A, tri = A[ok], tri[ok]
    if not len(tri):
        return inf
    inv = np.linalg.inv(A)
    x = np.einsum("tij,tj->ti", inv, C[tri])
    size = np.abs(x).max(axis=1)
    tol = FEASIBLE_REL * (size[:, None] * L[None, :] + np.abs(C)[None, :])
    inside = np.all(x @ W.T <= C[None, :] + tol, axis=1)
    if not np.any(inside):
        return inf
    corners = x[inside]
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    up, down = _bounded(w, length, inv[np.all(tri < n, axis=1)])
    lo = np.where(down & (lo > -far / 2), lo, -np.inf)
    hi = np.where(up & (hi < far / 2), hi, np.inf)
    grow = np.abs(np.einsum("tij,tj->ti", inv[inside], s[tri[inside]])).max()
    return lo, hi, max(1.0, float(grow))


def _bounded(w, length, inv):
    """(up, down): for each axis a, whether the region is bounded toward +e_a and -e_a: the
    axis is a non-negative sum of one normal, two, or three independent ones (`inv`: the
    inverses of the triples of real faces whose normals are independent, rows the weights
    of each axis)."""
    up, down = np.zeros(3, bool), np.zeros(3, bool)
    if len(inv):
        scale = np.abs(inv).max(axis=2, keepdims=True)
        up |= np.any(np.all(inv >= -WEIGHT_TOL * scale, axis=2), axis=0)
        down |= np.any(np.all(inv <= WEIGHT_TOL * scale, axis=2), axis=0)
    unit = w / length[:, None]
    for a in range(3):  # one normal along the axis
        off = np.sqrt(np.maximum(0.0, 1.0 - unit[:, a] ** 2))
        along = off <= PLANAR_TOL
        up[a] |= np.any(along & (unit[:, a] > 0))
        down[a] |= np.any(along & (unit[:, a] < 0))
    for i, j in itertools.combinations(range(len(w)), 2):  # two, the axis in their plane
        cross = np.cross(unit[i], unit[j])
        sin = np.sqrt(cross @ cross)
        if sin <= SINGULAR:
            continue
        g = unit[i] @ unit[j]
        for a in range(3):
            if abs(cross[a]) > PLANAR_TOL * sin:
                continue  # (the axis is off their plane)
            # the axis's weights on unit[i], unit[j]: the 2x2 normal equations
            wi = (unit[i, a] - g * unit[j, a]) / (1.0 - g * g)
            wj = (unit[j, a] - g * unit[i, a]) / (1.0 - g * g)
            big = max(abs(wi), abs(wj))
            if wi >= -WEIGHT_TOL * big and wj >= -WEIGHT_TOL * big:
                up[a] = True
            if wi <= WEIGHT_TOL * big and wj <= WEIGHT_TOL * big:
                down[a] = True
    return up, down
