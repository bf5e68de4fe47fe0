"""Constructive solid geometry: the inside test of a subtree, every operand hit of a tree,
and POV-Ray's rule for which of them the tree keeps."""

from __future__ import annotations

import math
from collections import namedtuple

from renderer.bvh import node_slab, slab
from renderer.config import CSG_BOX_PAD_REL, CSG_PROBE_FLOOR, CSG_PROBE_REL
from renderer.pack import (FLAG_INVERSE, I_KIND, I_NODE, N_END, N_FLAGS, N_OP, N_PARENT, N_PRIM,
                           N_REACH, N_SCALE, OP_DIFFERENCE, OP_INTERSECTION, OP_LEAF, OP_MERGE,
                           OP_XOR, X_SCALE)
from renderer.stats import C_HITS, C_TESTS
from renderer.vec import madd, max_abs

from .flags import F_PRISM, internal
from .primitives import (kind_error, prim_hits, prim_hits_object, prim_inside,
                         prim_inside_object, ray_to_object, to_object)

INF = math.inf

# The arrays the CSG routines read. A call between compiled functions passes every field of
# every array argument one by one (nine for a 2-d array): the whole packed scene is about
# 230 of them, these four 36, and the routines are too large for the compiler to inline.
# (The other routines they call read the same names from it as from the packed scene.)
CsgScene = namedtuple("CsgScene", ("prim_f", "prim_i", "node_i", "node_f"))


@internal(inline='always')
def csg_scene(S):
    """The packed scene's CsgScene."""
    return CsgScene(S.prim_f, S.prim_i, S.node_i, S.node_f)


# The rules below need the inside of an operand at a surface point P, where POV-Ray counts
# a primitive's surface as inside it (and so as outside its inverse). An operand holds P if
# it holds a point h after P along the ray, or one h before it. The two differ only where a
# surface of the operand passes between them, and then it has a hit within h of P's in the
# tree's sorted hit list (`window`): only then is the second point tested.


@internal
def probe_distance(S, prim, o, P, d):
    """How far (in t) from a hit P the operands are probed: CSG_PROBE_REL of the largest of
    the coordinates involved (the hit's, the ray origin's, the primitive's), so that it
    exceeds the hit point's rounding at any scene size (a floor keeps it above zero), plus
    what the primitive's kind may be off by in its own space, moved into world space along
    the ray (as offset_point does along the normal)."""
    return (CSG_PROBE_REL * max(max(max_abs(P), max_abs(o)),
                                max(S.prim_f[prim, X_SCALE], CSG_PROBE_FLOOR))
            + kind_error(S.prim_f, S.prim_i, prim, d))


@internal
def window(hit_t, nh, k, h):
    """The range [lo, hi] of the sorted hits within 2h of hit k (k among them)."""
    t = hit_t[k]
    lo, hi = k, k
    while lo > 0 and hit_t[lo - 1] >= t - 2.0 * h:
        lo -= 1
    while hi + 1 < nh and hit_t[hi + 1] <= t + 2.0 * h:
        hi += 1
    return lo, hi


@internal
def in_leaf_box(nf, j, q):
    """Whether point q may be inside leaf j's primitive: within its box, widened by
    CSG_BOX_PAD_REL of the coordinates (the box's corners are rounded, as q is)."""
    for a in range(3):
        lo, hi = nf[j, a], nf[j, 3 + a]
        pad = CSG_BOX_PAD_REL * (abs(lo) + abs(hi) + abs(q[a]))
        if not (lo - pad <= q[a] <= hi + pad):
            return False
    return True


@internal(inline='always')
def node_inside(S, k, P, d, s, val):
    """Inside test of the CSG subtree at node k (with inverse flags) at the point q = P + s d,
    bottom-up over its pre-order range; `val` is scratch indexed by node. A parity node (a
    prism's pieces) is inside where an odd number of its leaves is."""
    q = madd(P, d, s)
    for j in range(S.node_i[k, N_END] - 1, k - 1, -1):
        op = S.node_i[j, N_OP]
        if op == OP_LEAF:
            if F_PRISM and j > k and S.node_i[S.node_i[j, N_PARENT], N_OP] == OP_XOR:
                continue  # its parity node tests it
            v = in_leaf_box(S.node_f, j, q) and prim_inside(S, S.node_i[j, N_PRIM], q)
        elif F_PRISM and op == OP_XOR:
            x = to_object(S, S.node_i[j + 1, N_PRIM], q)  # the leaves share one frame
            v = False
            c = j + 1
            while c < S.node_i[j, N_END]:
                if in_leaf_box(S.node_f, c, q) and prim_inside_object(S, S.node_i[c, N_PRIM], x):
                    v = not v
                c += 1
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
def parity_flips(S, hit_p, lo, hi, node, own, P, d, h):
    """Whether the parity of parity node `node`'s leaves other than prim `own` differs h
    before and h after P along d: only leaves with a hit in the window [lo, hi] can, each
    counted once. The leaves share one frame (a prism's pieces): the points go into object
    space once."""
    first = S.node_i[node + 1, N_PRIM]
    xa = to_object(S, first, madd(P, d, h))
    xb = to_object(S, first, madd(P, d, -h))
    flip = False
    for m in range(lo, hi + 1):
        q = hit_p[m]
        if q == own or S.node_i[S.prim_i[q, I_NODE], N_PARENT] != node:
            continue
        seen = False
        for m2 in range(lo, m):
            if hit_p[m2] == q:
                seen = True
        if not seen and prim_inside_object(S, q, xa) != prim_inside_object(S, q, xb):
            flip = not flip
    return flip


NEAR = 2  # csg_keep's answer where other hits lie within the probe distance: ask csg_keep_near


@internal
def csg_keep(S, root, hit_t, hit_p, val, nh, k, o, d):
    """POV-Ray's CSG rule for hit k of the tree's sorted hit list (csg_hits), with its
    boundary rule: a merge keeps the hit if no other operand holds it, an intersection if all
    others do, a difference if the first does and no subtracted one does, where an operand
    holds a surface point it lies on (see above). So a face of a subtracted operand that lies
    on a face of the first stays as a skin, as in POV-Ray, and coincident faces are decided
    the same way at every pixel. A parity node keeps the hit where the other pieces' parity
    is the same on both sides of it (so faces that two pieces share cancel).
    1 (keep) or 0 where no other hit lies within h of this one: the point h after P decides,
    and parity nodes keep every hit. Else NEAR: the caller asks `csg_keep_near`, which tests
    both points. (The rare case is the caller's call: as a branch in here, or behind one
    wrapper called from both callers, it made the common case 25 % slower on lenses-prisms:
    the compiler then stops inlining the inside tests.)"""
    prim, t = hit_p[k], hit_t[k]
    P = madd(o, d, t)
    h = probe_distance(S, prim, o, P, d)
    if (k > 0 and hit_t[k - 1] >= t - 2.0 * h) or (k + 1 < nh and hit_t[k + 1] <= t + 2.0 * h):
        return NEAR  # (window's test, its neighbours only: is the window more than hit k?)
    child = S.prim_i[prim, I_NODE]
    while child != root:
        node = S.node_i[child, N_PARENT]
        op = S.node_i[node, N_OP]
        if op == OP_MERGE or op == OP_INTERSECTION or op == OP_DIFFERENCE:
            kid = node + 1
            while kid < S.node_i[node, N_END]:
                if kid != child:
                    inside = node_inside(S, kid, P, d, h, val)
                    if op == OP_MERGE:
                        if inside:
                            return 0
                    elif inside != (op == OP_INTERSECTION or kid == node + 1):
                        return 0  # a subtracted operand must not hold it, the others must
                kid = S.node_i[kid, N_END]
        child = node
    return 1


@internal
def csg_keep_near(S, root, hit_t, hit_p, val, nh, k, o, d):
    """csg_keep where other hits lie within h of hit k: an operand holds P if it holds
    P + h d or P - h d; a parity node looks at the pieces with a hit that close."""
    prim, t = hit_p[k], hit_t[k]
    P = madd(o, d, t)
    h = probe_distance(S, prim, o, P, d)
    lo, hi = window(hit_t, nh, k, h)
    child = S.prim_i[prim, I_NODE]
    while child != root:
        node = S.node_i[child, N_PARENT]
        op = S.node_i[node, N_OP]
        if F_PRISM and op == OP_XOR:
            if parity_flips(S, hit_p, lo, hi, node, prim, P, d, h):
                return False
        elif op == OP_MERGE or op == OP_INTERSECTION or op == OP_DIFFERENCE:
            kid = node + 1
            while kid < S.node_i[node, N_END]:
                if kid != child:
                    inside = (node_inside(S, kid, P, d, h, val)
                              or node_inside(S, kid, P, d, -h, val))
                    if op == OP_MERGE:
                        if inside:
                            return False
                    elif inside != (op == OP_INTERSECTION or kid == node + 1):
                        return False
                kid = S.node_i[kid, N_END]
        child = node
    return True


@internal
def misses_tree(o, d, inv, nf, root, tmax):
    """Whether the ray over [0, tmax] misses the box of the tree's surfaces (pack's node_f
    at its root: planes bound an intersection of them), widened by what the keep rule's
    probes may reach beyond it: N_REACH of the larger of the coordinates of the ray's origin
    and of the tree (N_SCALE), as probe_distance's reach is. Such a ray has no hit that the
    tree keeps. (node_slab's test on the widened box; an infinite box is never missed.)"""
    pad = nf[root, N_REACH] * max(max_abs(o), nf[root, N_SCALE]) * max(max_abs(d), 1.0)
    return not slab(o, d, inv, (nf[root, 0] - pad, nf[root, 1] - pad, nf[root, 2] - pad),
                    (nf[root, 3] + pad, nf[root, 4] + pad, nf[root, 5] + pad), tmax)[0]


@internal
def csg_hits(S, root, o, d, tmin, tmax, hit_t, hit_p, cnt):
    """Every operand hit of the CSG tree at `root` in (tmin, tmax), sorted: counts into the
    scratch hit_t, hit_p (scratch.W_HIT_T, W_HIT_PRIM). None where the ray misses the tree's
    box (misses_tree). S: a CsgScene."""
    nh = 0
    shared, oo, dd = -1, o, d  # a parity node's leaves share one frame: the ray moved once
    inv = (1.0 / d[0], 1.0 / d[1], 1.0 / d[2])
    if misses_tree(o, d, inv, S.node_f, root, tmax):
        return 0
    for j in range(root, S.node_i[root, N_END]):
        prim = S.node_i[j, N_PRIM]
        if prim < 0:
            continue
        if not node_slab(o, d, inv, S.node_f, j, tmax)[0]:
            continue  # (it misses the leaf's box: its primitive has no hit to give)
        parent = S.node_i[j, N_PARENT]
        if F_PRISM and j > root and S.node_i[parent, N_OP] == OP_XOR:
            if parent != shared:
                shared = parent
                oo, dd = ray_to_object(S, prim, o, d)
            n, t0, t1, t2, t3 = prim_hits_object(S, prim, oo, dd)
        else:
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
def csg_closest(S, root, o, d, tmin, tmax, hit_t, hit_p, val, cnt):
    """The nearest hit (t, prim) the CSG tree at `root` keeps in (tmin, tmax), or (inf, -1);
    S: a CsgScene, the rest scratch (scratch.W_HIT_T, W_HIT_PRIM, W_NODE_VAL)."""
    nh = csg_hits(S, root, o, d, tmin, tmax, hit_t, hit_p, cnt)
    for k in range(nh):
        r = csg_keep(S, root, hit_t, hit_p, val, nh, k, o, d)
        if r == 1 or (r == NEAR and csg_keep_near(S, root, hit_t, hit_p, val, nh, k, o, d)):
            return hit_t[k], hit_p[k]
    return INF, -1
