"""Constructive solid geometry: the inside test of a subtree, every operand hit of a tree,
and POV-Ray's rule for which of them the tree keeps."""

from __future__ import annotations

import math

from renderer.config import CSG_PROBE_REL
from renderer.pack import (FLAG_INVERSE, I_KIND, I_NODE, N_END, N_FLAGS, N_OP, N_PARENT, N_PRIM,
                           OP_DIFFERENCE, OP_INTERSECTION, OP_LEAF, OP_MERGE, X_SCALE)
from renderer.stats import C_HITS, C_TESTS
from renderer.vec import madd, max_abs

from .flags import internal
from .primitives import prim_hits, prim_inside, prim_normals
from .scratch import W_HIT_PRIM, W_HIT_T, W_NODE_VAL

INF = math.inf


@internal
def node_inside(S, k, P, n, h, val):
    """Inside test of the CSG subtree at node k (with inverse flags) at a point P of a
    surface with normal n, bottom-up over its pre-order range; `val` is scratch indexed by
    node. As in POV-Ray, a primitive's inside is closed (its surface counts as inside it, and
    so as outside its inverse): P is inside a primitive if a point h to either side of P
    along n is."""
    for j in range(S.node_i[k, N_END] - 1, k - 1, -1):
        op = S.node_i[j, N_OP]
        if op == OP_LEAF:
            prim = S.node_i[j, N_PRIM]
            v = prim_inside(S, prim, madd(P, n, h)) or prim_inside(S, prim, madd(P, n, -h))
        else:
            c = j + 1
            first = True
            v = op == OP_INTERSECTION
            while c < S.node_i[j, N_END]:
                cv = val[c]
                if op == OP_INTERSECTION:
                    v = v and cv
                elif op == OP_DIFFERENCE:
                    v = cv if first else (v and not cv)
                else:
                    v = v or cv
                first = False
                c = S.node_i[c, N_END]
        if S.node_i[j, N_FLAGS] & FLAG_INVERSE:
            v = not v
        val[j] = v
    return val[k]


@internal
def csg_keep(S, root, prim, o, d, t, val):
    """POV-Ray's CSG rule for one operand hit, with its boundary rule: a merge keeps the hit
    if no other operand holds it, an intersection if all others do, a difference if the first
    does and no subtracted one does, where a surface point is held by a primitive it lies on
    (node_inside). So a face of a subtracted operand that lies on a face of the first stays
    as a skin, as in POV-Ray, and coincident faces are decided the same way at every pixel."""
    P = madd(o, d, t)
    n, _ = prim_normals(S, prim, P)
    h = CSG_PROBE_REL * (1.0 + max(max_abs(P), S.prim_f[prim, X_SCALE]))
    child = S.prim_i[prim, I_NODE]
    while child != root:
        node = S.node_i[child, N_PARENT]
        op = S.node_i[node, N_OP]
        if op == OP_MERGE or op == OP_INTERSECTION or op == OP_DIFFERENCE:
            k = node + 1
            while k < S.node_i[node, N_END]:
                if k != child:
                    inside = node_inside(S, k, P, n, h, val)
                    if op == OP_MERGE:
                        if inside:
                            return False
                    elif inside != (op == OP_INTERSECTION or k == node + 1):
                        return False  # a subtracted operand must not hold it, the others must
                k = S.node_i[k, N_END]
        child = node
    return True


@internal
def csg_hits(S, root, o, d, tmin, tmax, W, cnt):
    """Every operand hit of the CSG tree at `root` in (tmin, tmax), sorted: counts into
    W's scratch (hit_t, hit_p)."""
    hit_t, hit_p = W[W_HIT_T], W[W_HIT_PRIM]
    nh = 0
    for j in range(root, S.node_i[root, N_END]):
        prim = S.node_i[j, N_PRIM]
        if prim < 0:
            continue
        n, t0, t1, t2, t3 = prim_hits(S, prim, o, d)
        cnt[C_TESTS + S.prim_i[prim, I_KIND]] += 1
        found = False
        for t in (t0, t1, t2, t3):
            if tmin < t < tmax and nh < hit_t.shape[0]:
                # insertion into the sorted list
                k = nh
                while k > 0 and hit_t[k - 1] > t:
                    hit_t[k] = hit_t[k - 1]
                    hit_p[k] = hit_p[k - 1]
                    k -= 1
                hit_t[k] = t
                hit_p[k] = prim
                nh += 1
                found = True
        if found:
            cnt[C_HITS + S.prim_i[prim, I_KIND]] += 1
    return nh


@internal
def csg_closest(S, root, o, d, tmin, tmax, W, cnt):
    nh = csg_hits(S, root, o, d, tmin, tmax, W, cnt)
    for k in range(nh):
        if csg_keep(S, root, W[W_HIT_PRIM][k], o, d, W[W_HIT_T][k], W[W_NODE_VAL]):
            return W[W_HIT_T][k], W[W_HIT_PRIM][k]
    return INF, -1
