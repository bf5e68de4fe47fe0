"""Acceleration traversal: the items a ray can meet (direct spheres and planes, unbounded
items, the BVH), walked for the closest hit, and for the light a shadow ray lets through
(the product of every crossing's filter)."""

from __future__ import annotations

import math

import numpy as np

from renderer.bvh import node_slab
from renderer.optics import transmitted
from renderer.pack import (I_FLAGS, I_HASX, I_INTERIOR, I_KIND, I_MAT, I_NODE, I_OBJECT,
                           I_PATTERN, ITEM_CSG, ITEM_INSTANCE, M_OPAQUE, M_PIGMENT, N_PRIM_F,
                           P_SOLID, X_OFW, X_SCALE, X_WFO)
from renderer.shapes import K_PLANE, K_SPHERE
from renderer.shapes.plane import plane_hits
from renderer.shapes.sphere import sphere_hits
from renderer.stats import C_BVH_NODES, C_HITS, C_SHADOW_CACHED, C_TESTS
from renderer.vec import hadamard, max3

from .csg import NEAR, csg_closest, csg_hits, csg_keep, csg_keep_near, csg_scene
from .flags import (F_BVH, F_CSG, F_GENERIC, F_INSTANCE, F_NO_SHADOW, F_PLANE, F_SPHERE,
                    F_TRANSPARENCY, INLINE_LARGE, internal)
from .pigments import pigment_at
from .primitives import hit_point, prim_hits, ray_to_object
from .scratch import (BVH_STACK, MESH_STACK_AT, SLOT_SHADOW, W_BVH_STACK, W_HIT_PRIM,
                      W_HIT_T, W_NODE_VAL)

INF = math.inf
PASS_CACHED, PASS_UNBOUNDED, PASS_BVH = 0, 1, 2  # shadow_pass's item sources, in turn


@internal(inline='always')
def item_hit(S, it, o, d, tmin, tmax, W, cnt):
    """Nearest hit of top-level item `it` in (tmin, tmax): (t, prim) or (inf, -1); for an
    instance, prim is its mesh's triangle (see `instance_slot`). Inlined, so that a CSG tree
    is called with the four arrays it reads (csg.CsgScene), not the whole packed scene: a
    call passes every field of every array one by one, and a CSG scene spent most of its
    time passing them (see the README, Speed)."""
    if F_CSG and S.item_i[it, 0] == ITEM_CSG:
        return csg_closest(csg_scene(S), S.item_i[it, 1], o, d, tmin, tmax, W[W_HIT_T],
                           W[W_HIT_PRIM], W[W_NODE_VAL], cnt)
    return other_item_hit(S, it, o, d, tmin, tmax, W, cnt)


@internal
def other_item_hit(S, it, o, d, tmin, tmax, W, cnt):
    """item_hit of a primitive or an instance: small, and the compiler inlines it. (Its
    primitive branch as a call of its own, given the packed scene or its primitive arrays
    alone, made `asymmetric` or `stress-many-10k` render 1.5 times as long: the compiler
    then stopped inlining it.)"""
    idx = S.item_i[it, 1]
    if F_INSTANCE and S.item_i[it, 0] == ITEM_INSTANCE:
        t, p, _ = instance_walk(S, idx, o, d, tmin, tmax, W, cnt, np.bool_(False))
        return t, p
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
def bvh_step(S, node, o, d, inv, tmax, stack, at, sp, ordered):
    """One node of a depth-first walk of the BVH arrays (the top-level tree, or an instanced
    mesh's), its pending nodes at stack[at:at + sp]: (node, sp, a, n). n < 0: go on at
    `node` (a child; the other one is pushed, the near one first when `ordered`: the sign of
    1/d, not d, handles -0.0); n >= 0: the node was missed (n = 0) or is a leaf whose
    entries are bvh_items[a:a + n]; then pop."""
    hit, tn = node_slab(o, d, inv, S.bvh_f, node, tmax)
    if not hit:
        return node, sp, 0, 0
    n = S.bvh_i[node, 1]
    if n > 0:
        return node, sp, S.bvh_i[node, 0], n
    near, far = node + 1, S.bvh_i[node, 0]
    if ordered and inv[S.bvh_i[node, 2]] < 0.0:
        near, far = far, near
    if sp < BVH_STACK:
        stack[at + sp] = far
        sp += 1
    return near, sp, 0, -1


@internal(inline=INLINE_LARGE)
def closest_hit(S, o, d, tmin, tmax, skip, origin, W, cnt, slot):
    """Nearest hit along the ray in (tmin, tmax): (t, prim), prim -1 on a miss. Items with
    any of the flags `skip` are ignored (shadow rays skip `no_shadow` objects), and so is the
    direct primitive `origin` the ray leaves and cannot meet again (`leaving`; -1 for none).
    Inlined (see `trace`), but for the all-features kernel (flags.INLINE_LARGE). A hit on
    an instanced mesh is returned as this thread's slot row `slot` (scratch.SLOT_CLOSEST or
    SLOT_SHADOW), filled by `instance_slot`."""
    best_t, best_p = direct_closest(S.direct_f, S.direct_i, S.direct_n, o, d, np.float64(tmin),
                                    np.float64(tmax), np.int64(skip), np.int64(origin), cnt)
    best_it = -1  # the item of the hit (instances only)
    for u in range(S.unbounded.shape[0] if F_GENERIC else 0):
        it = S.unbounded[u]
        if F_NO_SHADOW and (S.item_i[it, 2] & skip):
            continue
        t, p = item_hit(S, it, o, d, tmin, best_t, W, cnt)
        if p >= 0:
            best_t, best_p = t, p
            if F_INSTANCE:
                best_it = it
    if not F_BVH or S.bvh_i.shape[0] == 0:
        return in_world(S, best_t, best_p, best_it, W, slot)
    inv = (1.0 / d[0], 1.0 / d[1], 1.0 / d[2])
    stack = W[W_BVH_STACK]
    sp = 0
    node = 0
    while True:
        cnt[C_BVH_NODES] += 1
        node, sp, a, n = bvh_step(S, node, o, d, inv, best_t, stack, 0, sp, True)
        if n < 0:
            continue
        for k in range(a, a + n):
            it = S.bvh_items[k]
            if F_NO_SHADOW and (S.item_i[it, 2] & skip):
                continue
            t, p = item_hit(S, it, o, d, tmin, best_t, W, cnt)
            if p >= 0:
                best_t, best_p = t, p
                if F_INSTANCE:
                    best_it = it
        if sp == 0:
            break
        sp -= 1
        node = stack[sp]
    return in_world(S, best_t, best_p, best_it, W, slot)


@internal(inline='always')
def in_world(S, t, p, it, W, slot):
    """closest_hit's result: (t, p), where a hit on an instance's triangle p becomes the
    thread's slot row `slot` holding that triangle as the instance places it."""
    if F_INSTANCE and it >= 0 and S.item_i[it, 0] == ITEM_INSTANCE:
        return t, instance_slot(S.prim_f, S.prim_i, np.int64(S.item_i[it, 1]), np.int64(p),
                                np.int64(W[W_BVH_STACK][slot]))
    return t, p


@internal
def instance_slot(pf, pi, inst, p, row):
    """Fill slot row `row` with primitive p of an instanced definition (a mesh's triangle,
    or a primitive of a named union, in the definition's space) as instance `inst` places
    it: p's parameters, its transform composed with the instance's, its own material or
    (I_MAT -1) the instance's, and the instance's interior, pattern space, object and flags.
    Everything after the hit (normals, pigments, shading, ray offsets) then reads the row
    as any transformed primitive's."""
    for c in range(18):
        pf[row, c] = pf[p, c]
    if pi[p, I_HASX]:
        wfo, ofw = np.int64(X_WFO), np.int64(X_OFW)  # typed, not literals: one compile
        compose_rows(pf, row, wfo, pf, inst, wfo, pf, p, wfo)
        compose_rows(pf, row, ofw, pf, p, ofw, pf, inst, ofw)
        pf[row, X_SCALE] = pf[inst, X_SCALE]
        pi[row, I_HASX] = 1
    else:
        for c in range(X_OFW, N_PRIM_F):
            pf[row, c] = pf[inst, c]
        pi[row, I_HASX] = pi[inst, I_HASX]
    pi[row, I_KIND] = pi[p, I_KIND]
    pi[row, I_MAT] = pi[p, I_MAT] if pi[p, I_MAT] >= 0 else pi[inst, I_MAT]
    pi[row, I_INTERIOR] = pi[inst, I_INTERIOR]
    pi[row, I_OBJECT] = pi[inst, I_OBJECT]
    pi[row, I_FLAGS] = pi[inst, I_FLAGS]
    pi[row, I_PATTERN] = pi[inst, I_PATTERN]
    pi[row, I_NODE] = -1
    return row


@internal
def compose_rows(out, r, c, a, i, ca, b, j, cb):
    """out[r, c:c+12] = A B, the 3x4 row-major affine matrices A = a[i, ca:ca+12] and
    B = b[j, cb:cb+12] (B applied first)."""
    for y in range(3):
        a0, a1, a2, a3 = a[i, ca + 4 * y], a[i, ca + 4 * y + 1], a[i, ca + 4 * y + 2], \
            a[i, ca + 4 * y + 3]
        for x in range(4):
            v = a0 * b[j, cb + x] + a1 * b[j, cb + 4 + x] + a2 * b[j, cb + 8 + x]
            out[r, c + 4 * y + x] = v + a3 if x == 3 else v


@internal
def instance_walk(S, inst, o, d, tmin, tmax, W, cnt, shadow):
    """Instance `inst` (its prim_f row) along the ray: the ray moved into its mesh's space
    (t is unchanged: the direction is transformed, not normalised), then that mesh's own
    tree walked. (t, triangle, filter):
    * not `shadow`: the nearest hit in (tmin, tmax), near child first: (t, triangle, 1), or
      (inf, -1, 1) on a miss (see `instance_slot` for what the triangle becomes);
    * `shadow`: `item_filter` of the instance, the product of its triangles' crossing
      filters on (tmin, tmax), in any order; 0 at the first crossing of an opaque instance
      (an any-hit walk). (`shadow` is a value, not a literal: one compile serves both.)"""
    mat = S.prim_i[inst, I_MAT]
    # (a primitive's own material, where it has one, is opaque: pack.instanceable)
    opaque = not F_TRANSPARENCY or S.mat_f[mat, M_OPAQUE] != 0.0
    wo, wd = o, d
    o, d = ray_to_object(S, inst, o, d)
    inv = (1.0 / d[0], 1.0 / d[1], 1.0 / d[2])
    stack = W[W_BVH_STACK]
    best_t, best_p = tmax, np.int64(-1)
    f = (1.0, 1.0, 1.0)
    sp = 0
    node = S.prim_i[inst, I_NODE]
    while True:
        cnt[C_BVH_NODES] += 1
        node, sp, a, n = bvh_step(S, node, o, d, inv, best_t, stack, MESH_STACK_AT, sp,
                                  not shadow)
        if n < 0:
            continue
        for k in range(a, a + n):
            p = S.bvh_items[k]
            m, t0, t1, t2, t3 = prim_hits(S, p, o, d)  # (in the definition's space)
            kind = S.prim_i[p, I_KIND]
            cnt[C_TESTS + kind] += 1
            for t in (t0, t1, t2, t3):
                if tmin < t < best_t:
                    cnt[C_HITS + kind] += 1
                    if not shadow:
                        best_t, best_p = t, np.int64(p)
                        break
                    if opaque or S.prim_i[p, I_MAT] >= 0:
                        return INF, best_p, (0.0, 0.0, 0.0)
                    f = hadamard(f, instance_crossing(S, np.int64(inst), np.int64(p),
                                                      np.int64(stack[SLOT_SHADOW]), wo, wd, t))
                    if max3(f) <= 0.0:
                        return INF, best_p, (0.0, 0.0, 0.0)
        if sp == 0:
            break
        sp -= 1
        node = stack[MESH_STACK_AT + sp]
    return (best_t if best_p >= 0 else INF), best_p, f


@internal
def instance_crossing(S, inst, p, row, o, d, t):
    """`crossing_filter` of triangle p of instance `inst` where the world ray (o, d) crosses
    it at t, through slot row `row`: a real call (transparent instances are rare; the
    filter's code inlined into `instance_walk` cost compile time)."""
    return crossing_filter(S, instance_slot(S.prim_f, S.prim_i, inst, p, row), o, d, t)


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
    if F_INSTANCE and S.item_i[it, 0] == ITEM_INSTANCE:
        return instance_walk(S, idx, o, d, 0.0, tmax, W, cnt, np.bool_(True))[2]
    if F_CSG and S.item_i[it, 0] == ITEM_CSG:
        C = csg_scene(S)
        hit_t, hit_p, val = W[W_HIT_T], W[W_HIT_PRIM], W[W_NODE_VAL]
        nh = csg_hits(C, idx, o, d, 0.0, tmax, hit_t, hit_p, cnt)
        for k in range(nh):
            prim, t = hit_p[k], hit_t[k]
            r = csg_keep(C, idx, hit_t, hit_p, val, nh, k, o, d)
            if r == 1 or (r == NEAR and csg_keep_near(C, idx, hit_t, hit_p, val, nh, k, o, d)):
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
def shadow_pass(S, o, d, tmax, skip, origin, cache, W, cnt):
    """Light fraction along the segment (0, tmax) in one traversal, without order: the
    product of every crossing's filter, 0 at the first opaque one. Right when no interior
    fade is involved (the product does not depend on order then). The direct items come
    first (`origin` as in `closest_hit`), then the unbounded ones as a pseudo-leaf, so
    `item_filter` is reached from one site.

    `cache` (the scratch entry of this ray's light, or -1) is POV-Ray's shadow cache: the
    item that last blocked a ray towards the light is a first pseudo-leaf of its own. Where
    it blocks this ray too (a filter of exactly 0), the answer is 0, as the whole pass would
    find (it meets that item, and any product with a 0 is 0), without walking the BVH; where
    it does not, its filter is not kept (the pass meets the item again) and the entry is
    forgotten."""
    f = direct_filter(S, o, d, tmax, skip, origin, cnt)
    if max3(f) <= 0.0 or not (F_GENERIC or F_BVH):
        return f
    inv = (0.0, 0.0, 0.0)  # 1/d, once the BVH is reached (three divisions)
    stack = W[W_BVH_STACK]
    sp = 0
    node = 0
    cached = stack[cache] if cache >= 0 else -1
    phase = PASS_CACHED if cached >= 0 else PASS_UNBOUNDED
    a, n = 0, 1 if cached >= 0 else S.unbounded.shape[0]
    while True:
        if phase == PASS_BVH:
            cnt[C_BVH_NODES] += 1
            hit, tn = node_slab(o, d, inv, S.bvh_f, node, tmax)
            n = 0
            if hit:
                if S.bvh_i[node, 1] == 0:
                    if sp < BVH_STACK:
                        stack[sp] = S.bvh_i[node, 0]
                        sp += 1
                    node = node + 1
                    continue
                a, n = S.bvh_i[node, 0], S.bvh_i[node, 1]
        for k in range(a, a + n):
            it = (S.bvh_items[k] if phase == PASS_BVH else
                  S.unbounded[k] if phase == PASS_UNBOUNDED else cached)
            if F_NO_SHADOW and (S.item_i[it, 2] & skip):
                continue
            g = item_filter(S, it, o, d, tmax, W, cnt)
            # (exactly 0, not just <= 0: with negative colours a product of factors <= 0
            # can come out positive)
            blocks = g[0] == 0.0 and g[1] == 0.0 and g[2] == 0.0
            if phase == PASS_CACHED:
                if blocks:
                    cnt[C_SHADOW_CACHED] += 1
                    return (0.0, 0.0, 0.0)
                continue
            f = hadamard(f, g)
            if max3(f) <= 0.0:
                if cache >= 0 and blocks:
                    stack[cache] = it
                return (0.0, 0.0, 0.0)
        if phase == PASS_CACHED:
            stack[cache] = -1
            phase, a, n = PASS_UNBOUNDED, 0, S.unbounded.shape[0]
            continue
        if phase == PASS_UNBOUNDED:
            if not F_BVH or S.bvh_i.shape[0] == 0:
                return f
            phase = PASS_BVH
            inv = (1.0 / d[0], 1.0 / d[1], 1.0 / d[2])
            continue
        if sp == 0:
            return f
        sp -= 1
        node = stack[sp]
