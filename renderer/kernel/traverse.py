"""Acceleration traversal: the items a ray can meet (direct spheres and planes, unbounded
items, the BVH), walked for the closest hit, and for the light a shadow ray lets through
(the product of every crossing's filter)."""

from __future__ import annotations

import math

import numpy as np

from renderer.bvh import node_slab
from renderer.optics import transmitted
from renderer.pack import I_KIND, I_MAT, ITEM_CSG, M_OPAQUE, M_PIGMENT, P_SOLID
from renderer.shapes import K_PLANE, K_SPHERE
from renderer.shapes.plane import plane_hits
from renderer.shapes.sphere import sphere_hits
from renderer.stats import C_BVH_NODES, C_HITS, C_TESTS
from renderer.vec import hadamard, max3

from .csg import NEAR, csg_closest, csg_hits, csg_keep, csg_keep_near
from .flags import (F_BVH, F_CSG, F_GENERIC, F_NO_SHADOW, F_PLANE, F_SPHERE, F_TRANSPARENCY,
                    internal)
from .pigments import pigment_at
from .primitives import hit_point, prim_hits
from .scratch import W_BVH_STACK, W_HIT_PRIM, W_HIT_T, W_NODE_VAL

INF = math.inf


@internal
def item_hit(S, it, o, d, tmin, tmax, W, cnt):
    """Nearest hit of top-level item `it` in (tmin, tmax): (t, prim) or (inf, -1)."""
    idx = S.item_i[it, 1]
    if F_CSG and S.item_i[it, 0] == ITEM_CSG:
        return csg_closest(S, idx, o, d, tmin, tmax, W, cnt)
    n, t0, t1, t2, t3 = prim_hits(S, idx, o, d)
    kind = S.prim_i[idx, I_KIND]
    cnt[C_TESTS + kind] += 1
    for t in (t0, t1, t2, t3):
        if tmin < t < tmax:
            cnt[C_HITS + kind] += 1
            return t, idx
    return INF, -1


@internal(inline='always')
def direct_sphere(df, u, o, d, cnt):
    """The two roots of direct sphere u (`direct_f` row: centre, radius), counted."""
    n, t0, t1, t2, t3 = sphere_hits(o, d, (df[u, 0], df[u, 1], df[u, 2]), df[u, 3])
    cnt[C_TESTS + K_SPHERE] += 1
    return t0, t1


@internal(inline='always')
def direct_plane(df, u, o, d, cnt):
    """The root of direct plane u (`direct_f` row: unit normal, offset), counted."""
    n, t0, t1, t2, t3 = plane_hits(o, d, (df[u, 0], df[u, 1], df[u, 2]), df[u, 3])
    cnt[C_TESTS + K_PLANE] += 1
    return t0


@internal(inline='always')
def direct_closest(df, di, dn, o, d, tmin, tmax, skip, origin, cnt):
    """`closest_hit` over the direct spheres and planes (pack's direct_f, direct_i,
    direct_n): one loop per kind, so the test is known in each (a dispatch per item cost
    15 % of the classic scene's time)."""
    best_t, best_p = tmax, np.int64(-1)
    ns, npl = dn[0], dn[1]
    if F_SPHERE:
        for u in range(ns):
            if (F_NO_SHADOW and (di[u, 1] & skip)) or di[u, 0] == origin:
                continue
            t0, t1 = direct_sphere(df, u, o, d, cnt)
            if tmin < t0 < best_t:
                cnt[C_HITS + K_SPHERE] += 1
                best_t, best_p = t0, di[u, 0]
            elif tmin < t1 < best_t:
                cnt[C_HITS + K_SPHERE] += 1
                best_t, best_p = t1, di[u, 0]
    if F_PLANE:
        for u in range(ns, ns + npl):
            if (F_NO_SHADOW and (di[u, 1] & skip)) or di[u, 0] == origin:
                continue
            t0 = direct_plane(df, u, o, d, cnt)
            if tmin < t0 < best_t:
                cnt[C_HITS + K_PLANE] += 1
                best_t, best_p = t0, di[u, 0]
    return best_t, best_p


@internal(inline='always')
def closest_hit(S, o, d, tmin, tmax, skip, origin, W, cnt):
    """Nearest hit along the ray in (tmin, tmax): (t, prim), prim -1 on a miss. Items with
    any of the flags `skip` are ignored (shadow rays skip `no_shadow` objects), and so is the
    direct primitive `origin` the ray leaves and cannot meet again (`leaving`; -1 for none).
    Inlined (see `trace`)."""
    best_t, best_p = direct_closest(S.direct_f, S.direct_i, S.direct_n, o, d, np.float64(tmin),
                                    np.float64(tmax), np.int64(skip), np.int64(origin), cnt)
    for u in range(S.unbounded.shape[0] if F_GENERIC else 0):
        it = S.unbounded[u]
        if F_NO_SHADOW and (S.item_i[it, 2] & skip):
            continue
        t, p = item_hit(S, it, o, d, tmin, best_t, W, cnt)
        if p >= 0:
            best_t, best_p = t, p
    if not F_BVH or S.bvh_i.shape[0] == 0:
        return best_t, best_p
    inv = (1.0 / d[0], 1.0 / d[1], 1.0 / d[2])
    stack = W[W_BVH_STACK]
    sp = 0
    node = 0
    while True:
        cnt[C_BVH_NODES] += 1
        hit, tn = node_slab(o, d, inv, S.bvh_f, node, best_t)
        if hit:
            n = S.bvh_i[node, 1]
            if n == 0:
                # Visit the near child first: the sign of 1/d (not d) handles -0.0.
                if inv[S.bvh_i[node, 2]] < 0.0:
                    near, far = S.bvh_i[node, 0], node + 1
                else:
                    near, far = node + 1, S.bvh_i[node, 0]
                if sp < stack.shape[0]:
                    stack[sp] = far
                    sp += 1
                node = near
                continue
            a = S.bvh_i[node, 0]
            for k in range(a, a + n):
                it = S.bvh_items[k]
                if F_NO_SHADOW and (S.item_i[it, 2] & skip):
                    continue
                t, p = item_hit(S, it, o, d, tmin, best_t, W, cnt)
                if p >= 0:
                    best_t, best_p = t, p
        if sp == 0:
            break
        sp -= 1
        node = stack[sp]
    return best_t, best_p


@internal
def pattern_crossing(S, prim, o, d, t):
    """`crossing_filter` of a patterned pigment: a real call (it is rare, and inlining the
    pigment code at every crossing site doubled compile time)."""
    return transmitted(pigment_at(S, prim, hit_point(S, prim, o, d, t)))


@internal(inline='always')
def crossing_filter(S, prim, o, d, t):
    """`pig * filter + transmit` where a shadow ray crosses primitive prim at t; 0 where prim
    is opaque."""
    mat = S.prim_i[prim, I_MAT]
    if not F_TRANSPARENCY or S.mat_f[mat, M_OPAQUE] != 0.0:
        return (0.0, 0.0, 0.0)
    node = int(S.mat_f[mat, M_PIGMENT])
    if S.pig_i[node, 0] == P_SOLID:  # the same everywhere: no need for the point
        c = S.pig_f
        return transmitted((c[node, 0], c[node, 1], c[node, 2], c[node, 3], c[node, 4]))
    return pattern_crossing(S, np.int64(prim), o, d, np.float64(t))


@internal(inline='always')
def item_filter(S, it, o, d, tmax, W, cnt):
    """The product of `crossing_filter` over every surface of top-level item `it` on the
    segment (0, tmax) (the kept hits of a CSG item); 0 as soon as one is opaque."""
    f = (1.0, 1.0, 1.0)
    idx = S.item_i[it, 1]
    if F_CSG and S.item_i[it, 0] == ITEM_CSG:
        nh = csg_hits(S, idx, o, d, 0.0, tmax, W, cnt)
        hit_t, hit_p, val = W[W_HIT_T], W[W_HIT_PRIM], W[W_NODE_VAL]
        for k in range(nh):
            prim, t = hit_p[k], hit_t[k]
            r = csg_keep(S, idx, hit_t, hit_p, val, nh, k, o, d)
            if r == 1 or (r == NEAR and csg_keep_near(S, idx, hit_t, hit_p, val, nh, k, o, d)):
                f = hadamard(f, crossing_filter(S, prim, o, d, t))
                if max3(f) <= 0.0:
                    return (0.0, 0.0, 0.0)
        return f
    n, t0, t1, t2, t3 = prim_hits(S, idx, o, d)
    kind = S.prim_i[idx, I_KIND]
    cnt[C_TESTS + kind] += 1
    hit = False
    for t in (t0, t1, t2, t3):
        if 0.0 < t < tmax:
            hit = True
            f = hadamard(f, crossing_filter(S, idx, o, d, t))
            if max3(f) <= 0.0:
                break
    if hit:
        cnt[C_HITS + kind] += 1
    return f


@internal(inline='always')
def direct_filter(S, o, d, tmax, skip, origin, cnt):
    """`shadow_pass` over the direct spheres and planes (see `direct_closest`)."""
    f = (1.0, 1.0, 1.0)
    df, di = S.direct_f, S.direct_i
    ns, npl = S.direct_n[0], S.direct_n[1]
    for u in range(ns + npl):
        if (F_NO_SHADOW and (di[u, 1] & skip)) or di[u, 0] == origin:
            continue
        if F_SPHERE and u < ns:
            t0, t1 = direct_sphere(df, u, o, d, cnt)
            kind = K_SPHERE
        else:
            t0, t1 = direct_plane(df, u, o, d, cnt), INF
            kind = K_PLANE
        hit = False
        for t in (t0, t1):
            if 0.0 < t < tmax:
                hit = True
                f = hadamard(f, crossing_filter(S, di[u, 0], o, d, t))
        if hit:
            cnt[C_HITS + kind] += 1
            if max3(f) <= 0.0:
                return (0.0, 0.0, 0.0)
    return f


@internal(inline='always')
def shadow_pass(S, o, d, tmax, skip, origin, W, cnt):
    """Light fraction along the segment (0, tmax) in one traversal, without order: the
    product of every crossing's filter, 0 at the first opaque one. Right when no interior
    fade is involved (the product does not depend on order then). The direct items come
    first (`origin` as in `closest_hit`), then the unbounded ones as a pseudo-leaf, so
    `item_filter` is reached from one site."""
    f = direct_filter(S, o, d, tmax, skip, origin, cnt)
    if max3(f) <= 0.0 or not (F_GENERIC or F_BVH):
        return f
    inv = (0.0, 0.0, 0.0)  # 1/d, once the BVH is reached (three divisions)
    stack = W[W_BVH_STACK]
    sp = 0
    node = 0
    bvh = False  # False while visiting the unbounded items
    a, n = 0, S.unbounded.shape[0]
    while True:
        if bvh:
            cnt[C_BVH_NODES] += 1
            hit, tn = node_slab(o, d, inv, S.bvh_f, node, tmax)
            n = 0
            if hit:
                if S.bvh_i[node, 1] == 0:
                    if sp < stack.shape[0]:
                        stack[sp] = S.bvh_i[node, 0]
                        sp += 1
                    node = node + 1
                    continue
                a, n = S.bvh_i[node, 0], S.bvh_i[node, 1]
        for k in range(a, a + n):
            it = S.bvh_items[k] if bvh else S.unbounded[k]
            if F_NO_SHADOW and (S.item_i[it, 2] & skip):
                continue
            f = hadamard(f, item_filter(S, it, o, d, tmax, W, cnt))
            if max3(f) <= 0.0:
                return (0.0, 0.0, 0.0)
        if not bvh:
            if not F_BVH or S.bvh_i.shape[0] == 0:
                return f
            bvh = True
            inv = (1.0 / d[0], 1.0 / d[1], 1.0 / d[2])
            continue
        if sp == 0:
            return f
        sp -= 1
        node = stack[sp]
