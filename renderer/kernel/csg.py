"""Constructive solid geometry: the inside test of a subtree, every operand hit of a tree,
and POV-Ray's rule for which of them the tree keeps."""

from __future__ import annotations

import math

from renderer.config import CSG_PROBE_REL
from renderer.pack import (FLAG_INVERSE, I_KIND, I_NODE, N_END, N_FLAGS, N_OP, N_PARENT, N_PRIM,
                           OP_DIFFERENCE, OP_INTERSECTION, OP_LEAF, OP_MERGE, X_SCALE)
from renderer.stats import C_HITS, C_TESTS
from renderer.vec import dot, madd, max_abs

from .flags import internal
from .primitives import prim_hits, prim_inside, prim_normals
from .scratch import W_HIT_PRIM, W_HIT_T, W_NODE_VAL

INF = math.inf


@internal
def node_inside(S, k, P, val):
    """Inside test of the CSG subtree at node k (with inverse flags), bottom-up over its
    pre-order range; `val` is scratch indexed by node."""
    for j in range(S.node_i[k, N_END] - 1, k - 1, -1):
        op = S.node_i[j, N_OP]
        if op == OP_LEAF:
            v = prim_inside(S, S.node_i[j, N_PRIM], P)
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
    """POV-Ray's CSG rule for one operand hit, robust on coincident faces: the other operands
    are classified at a point probed just off the surface, on the side that matters."""
    P = madd(o, d, t)
    ng, _ = prim_normals(S, prim, P)
    probe = CSG_PROBE_REL * (1.0 + max(max_abs(P), S.prim_f[prim, X_SCALE]))
    child = S.prim_i[prim, I_NODE]
    s = -1.0 if dot(ng, d) > 0.0 else 1.0  # side (along d) where the operand is inside
    if S.node_i[child, N_FLAGS] & FLAG_INVERSE:
        s = -s
    while child != root:
        node = S.node_i[child, N_PARENT]
        op = S.node_i[node, N_OP]
        if op == OP_MERGE:
            q = madd(P, d, -s * probe)  # just outside this operand: nobody else may be there
            k = node + 1
            while k < S.node_i[node, N_END]:
                if k != child and node_inside(S, k, q, val):
                    return False
                k = S.node_i[k, N_END]
        elif op == OP_INTERSECTION or op == OP_DIFFERENCE:
            if op == OP_DIFFERENCE and child != node + 1:
                s = -s  # a subtracted operand bounds the result with its outside
            q = madd(P, d, s * probe)
            k = node + 1
            while k < S.node_i[node, N_END]:
                if k != child:
                    inside = node_inside(S, k, q, val)
                    if op == OP_DIFFERENCE and k != node + 1:
                        inside = not inside
                    if not inside:
                        return False
                k = S.node_i[k, N_END]
        if S.node_i[node, N_FLAGS] & FLAG_INVERSE:
            s = -s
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
