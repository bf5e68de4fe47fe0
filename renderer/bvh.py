"""A SAH bounding volume hierarchy over item bounds, flattened depth first.

Node i's left child is i + 1 and its right child `a[i]`; a leaf has `n[i] > 0` items at
`items[a[i]:a[i] + n[i]]`. Up to BINNED_FROM items the builder sweeps every split of the
centroid order on each axis (exact SAH): numpy-vectorised per node for a few items, compiled
(`_build_compiled`, the same tree node for node, tested) for many, where the per-node Python
cost dominated (the Stanford bunny's 69,451 triangles took 6 s). From BINNED_FROM items it
costs only the splits between 32 slices of each node's centroid extent (`_build_binned`):
linear work per node where the sweep sorts, in two passes over a node's items: one bins
them on all three axes, one partitions them and gathers each side's bounds for its child
(the same tree as one pass for the bounds and one per axis, 0.7x of its time on a million
triangles), reading each item's box and centroid from one row of `records`, kept in the
partitions' order (in memory order however the items came, so a mesh whose triangles are
in no spatial order builds as fast as one whose are), and with no more bins than a node has
items. The traversal lives in the kernel; `node_slab` is its box test.
"""

from __future__ import annotations

import numpy as np

from renderer.config import SLAB_PAD, jit, jit_alloc, load_cached

LEAF_SIZE = 4          # a node with at most this many items is always a leaf
TRAVERSAL_COST = 1.0   # SAH cost of visiting a node, relative to one primitive test
COMPILED_FROM = 2048   # items from which the compiled builder runs (its compile, once per
                       # cache, costs about what the Python one takes for this many)
BINNED_FROM = 32768    # items from which the binned build runs: measured on the Stanford
                       # bunny, a 100k-triangle scan and a 1M-triangle sphere, its SAH cost
                       # is within 0.3-0.6 % of the exact sweep's, built 5x faster (1M
                       # triangles: 1.0 s against 5.2 s)
BINS = 32              # bins a node's centroid extent is cut into, per axis
BUILD_THREADS = 2      # threads the binned build uses at most (the machine's cores)
TASK_SIZE = 8192       # below this many items a binned build stays on one thread


def _area(lo, hi):
    e = np.maximum(hi - lo, 0.0)
    return e[..., 0] * e[..., 1] + e[..., 1] * e[..., 2] + e[..., 2] * e[..., 0]


def build(lo: np.ndarray, hi: np.ndarray):
    """Build over item boxes (n, 3) each; returns (node_lo, node_hi, a, n, axis, items)."""
    count = len(lo)
    if count >= BINNED_FROM:
        lo, hi = np.ascontiguousarray(lo, np.float64), np.ascontiguousarray(hi, np.float64)
        return build_binned(lo, hi)
    # (Fewer items too where its machine code is in this process already, as in a warm
    # server's children (`load_builders`): the same tree, without the numpy sweep's 60 ms
    # for a thousand items.)
    if count >= COMPILED_FROM or (count > LEAF_SIZE and _build_compiled.signatures):
        lo, hi = np.ascontiguousarray(lo, np.float64), np.ascontiguousarray(hi, np.float64)
        return _build_compiled(lo, hi, LEAF_SIZE, TRAVERSAL_COST)
    return build_swept(lo, hi)


def build_swept(lo: np.ndarray, hi: np.ndarray):
    """`build`'s exact sweep in numpy (the reference the compiled one is tested against)."""
    count = len(lo)
    node_lo, node_hi, node_a, node_n, node_axis = [], [], [], [], []
    items_out: list[int] = []
    if count == 0:
        empty = np.zeros((0, 3))
        return (empty, empty.copy(), np.zeros(0, np.int32), np.zeros(0, np.int32),
                np.zeros(0, np.int32), np.zeros(0, np.int32))
    cent = 0.5 * (lo + hi)

    def emit(idx):
        me = len(node_lo)
        node_lo.append(lo[idx].min(axis=0))
        node_hi.append(hi[idx].max(axis=0))
        node_a.append(0)
        node_n.append(0)
        node_axis.append(0)
        return me

    # Explicit stack of (item indices, node slot to fill): parents before children.
    stack = [(np.arange(count), None, None)]
    while stack:
        idx, parent, _ = stack.pop()
        me = emit(idx)
        if parent is not None:
            node_a[parent] = me  # right children are emitted after the whole left subtree
        split = _best_split(lo, hi, cent, idx) if len(idx) > LEAF_SIZE else None
        if split is None:
            node_a[me] = len(items_out)
            node_n[me] = len(idx)
            items_out.extend(int(i) for i in idx)
            continue
        axis, left, right = split
        node_axis[me] = axis
        # Right pushed first so the left subtree is emitted right after `me` (left = me + 1).
        stack.append((right, me, "right"))
        stack.append((left, None, "left"))
    return (np.array(node_lo, np.float64), np.array(node_hi, np.float64),
            np.array(node_a, np.int32), np.array(node_n, np.int32),
            np.array(node_axis, np.int32), np.array(items_out, np.int32))


def _best_split(lo, hi, cent, idx):
    n = len(idx)
    parent_area = _area(lo[idx].min(axis=0), hi[idx].max(axis=0))
    best = (np.inf, None, None)
    for axis in range(3):
        order = idx[np.argsort(cent[idx, axis], kind="stable")]
        l_lo = np.minimum.accumulate(lo[order], axis=0)
        l_hi = np.maximum.accumulate(hi[order], axis=0)
        r_lo = np.minimum.accumulate(lo[order][::-1], axis=0)[::-1]
        r_hi = np.maximum.accumulate(hi[order][::-1], axis=0)[::-1]
        k = np.arange(1, n)
        cost = (_area(l_lo[:-1], l_hi[:-1]) * k + _area(r_lo[1:], r_hi[1:]) * (n - k))
        j = int(np.argmin(cost))
        if cost[j] < best[0]:
            best = (cost[j], axis, (order, j + 1))
    cost, axis, (order, cut) = best[0], best[1], best[2]
    if parent_area > 0 and TRAVERSAL_COST + cost / parent_area >= n:
        return None  # splitting does not pay: keep one leaf
    return axis, order[:cut], order[cut:]


@jit_alloc
def _build_compiled(lo, hi, leaf_size, traversal_cost):
    """`build` compiled: the same sweeps, ties and order (stable sorts, the first minimum),
    so the same tree, without a Python step per node."""
    cent = 0.5 * (lo + hi)
    buf = np.arange(lo.shape[0])
    return _build_segment(lo, hi, cent, buf, np.empty((0, N_REC)), 0, lo.shape[0], leaf_size,
                          traversal_cost, 0)


@jit_alloc
def _build_binned(lo, hi, leaf_size, traversal_cost, bins):
    """A binned SAH build (Wald 2007; pbrt-v3 4.3.1): each node's items go into `bins`
    equal slices of their centroids' extent on each axis, and only the splits between
    slices are costed: linear work per node, O(n log n) in all, where the exact sweep sorts
    every node's items on every axis. A node whose centroids coincide, or that no split
    pays for, is a leaf (as the sweep makes one: halving equal boxes gains nothing)."""
    buf = np.arange(lo.shape[0])
    return _build_segment(lo, hi, np.empty((0, 3)), buf, records(lo, hi), 0, lo.shape[0],
                          leaf_size, traversal_cost, bins)


# A binned build's item records, rec[j] for the item buf[j]: its box (lo, hi) and centroid.
N_REC = 9


@jit_alloc
def records(lo, hi):
    """Each item's box and centroid in one row, kept in buf's order by the partitions: the
    passes over a node read its rows in order, where reading lo, hi and centroid through
    buf jumps about memory once the top levels have shuffled it."""
    rec = np.empty((lo.shape[0], N_REC))
    for i in range(lo.shape[0]):
        for k in range(3):
            rec[i, k], rec[i, 3 + k] = lo[i, k], hi[i, k]
            rec[i, 6 + k] = 0.5 * (lo[i, k] + hi[i, k])
    return rec


@jit_alloc
def _build_segment(lo, hi, cent, buf, rec, s0, e0, leaf_size, traversal_cost, bins):
    """The hierarchy over the items buf[s0:e0] (reordered in place), depth first, nodes and
    item positions numbered from 0; each node split by the exact sweep (bins 0) or binned
    (over the records rec[s0:e0], reordered with buf)."""
    count = e0 - s0
    cap = 2 * count
    node_lo, node_hi = np.empty((cap, 3)), np.empty((cap, 3))
    node_a, node_n = np.zeros(cap, np.int32), np.zeros(cap, np.int32)
    node_axis = np.zeros(cap, np.int32)
    items_out = np.empty(count, np.int32)
    scratch = _binned_scratch(max(bins, 1))
    sweep = _sweep_scratch(count if bins == 0 else 0)
    st_s, st_e, st_p = np.empty(cap, np.int64), np.empty(cap, np.int64), np.empty(cap, np.int64)
    st_b = np.empty((cap, N_BOUNDS))  # pending nodes' bounds (binned: from their parent)
    st_s[0], st_e[0], st_p[0] = s0, e0, -1
    if bins > 0:
        _segment_bounds(rec, s0, e0, st_b, 0)
    sp, nodes, n_items = 1, 0, 0
    while sp > 0:
        sp -= 1
        a0, b0, parent = st_s[sp], st_e[sp], st_p[sp]
        me = nodes
        nodes += 1
        if parent >= 0:
            node_a[parent] = me
        if bins == 0:
            cut, axis = _sweep_split(lo, hi, cent, buf, a0, b0, leaf_size, traversal_cost,
                                     node_lo, node_hi, me, sweep)
        else:
            cut, axis = _binned_split(rec, buf, a0, b0, leaf_size, traversal_cost, bins,
                                      node_lo, node_hi, me, st_b[sp], scratch)
        if cut <= 0:
            node_a[me] = n_items
            node_n[me] = b0 - a0
            for j in range(a0, b0):
                items_out[n_items] = buf[j]
                n_items += 1
            continue
        node_axis[me] = axis
        sp = _push_children(st_s, st_e, st_p, st_b, sp, a0, a0 + cut, b0, me, scratch[-1])
    return (node_lo[:nodes].copy(), node_hi[:nodes].copy(), node_a[:nodes].copy(),
            node_n[:nodes].copy(), node_axis[:nodes].copy(), items_out)


@jit
def _push_children(st_s, st_e, st_p, st_b, sp, s0, cut, e0, me, kids):
    """Push node me's children [s0, cut) and [cut, e0), with their bounds kids[0], kids[1]
    (read by binned builds only; the sweep finds its own): the right one first, so that the
    left is visited (and numbered) next, the right after the whole left subtree."""
    st_s[sp], st_e[sp], st_p[sp] = cut, e0, me
    st_s[sp + 1], st_e[sp + 1], st_p[sp + 1] = s0, cut, -1
    for k in range(N_BOUNDS):
        st_b[sp, k] = kids[1, k]
        st_b[sp + 1, k] = kids[0, k]
    return sp + 2


@jit_alloc
def _sweep_scratch(count):
    return (np.empty(count, np.int64), np.empty((count, 3)), np.empty((count, 3)),
            np.empty((count, 3)), np.empty((count, 3)))


@jit
def _node_bounds(lo, hi, buf, s0, e0, node_lo, node_hi, me):
    for k in range(3):
        node_lo[me, k], node_hi[me, k] = np.inf, -np.inf
    for j in range(s0, e0):
        for k in range(3):
            node_lo[me, k] = min(node_lo[me, k], lo[buf[j], k])
            node_hi[me, k] = max(node_hi[me, k], hi[buf[j], k])


@jit_alloc
def _sweep_split(lo, hi, cent, buf, s0, e0, leaf_size, traversal_cost, node_lo, node_hi, me,
                 sweep):
    """Node `me` over buf[s0:e0]: its bounds, and the exact SAH split (every cut of the
    centroid order on each axis): (items going left, axis), buf[s0:e0] put in that axis's
    order; (-1, -1) for a leaf."""
    best_order, l_lo, l_hi, r_lo, r_hi = sweep
    _node_bounds(lo, hi, buf, s0, e0, node_lo, node_hi, me)
    n = e0 - s0
    if n <= leaf_size:
        return -1, -1
    cut = -1
    best, best_axis = np.inf, -1
    for axis in range(3):
        keys = np.empty(n)
        for j in range(n):
            keys[j] = cent[buf[s0 + j], axis]
        order = np.argsort(keys, kind="mergesort")
        for j in range(n):
            it = buf[s0 + order[j]]
            for k in range(3):
                a, b = lo[it, k], hi[it, k]
                l_lo[j, k] = a if j == 0 else min(l_lo[j - 1, k], a)
                l_hi[j, k] = b if j == 0 else max(l_hi[j - 1, k], b)
        for j in range(n - 1, -1, -1):
            it = buf[s0 + order[j]]
            for k in range(3):
                a, b = lo[it, k], hi[it, k]
                r_lo[j, k] = a if j == n - 1 else min(r_lo[j + 1, k], a)
                r_hi[j, k] = b if j == n - 1 else max(r_hi[j + 1, k], b)
        jbest, cbest = -1, np.inf
        for j in range(n - 1):  # j + 1 items on the left
            cost = (_box_area(l_lo, l_hi, j) * (j + 1)
                    + _box_area(r_lo, r_hi, j + 1) * (n - j - 1))
            if cost < cbest or jbest < 0:
                jbest, cbest = j, cost
        if cbest < best:
            best, best_axis, cut = cbest, axis, jbest + 1
            for j in range(n):
                best_order[j] = buf[s0 + order[j]]
    parent_area = _box_area(node_lo, node_hi, me)
    if parent_area > 0 and traversal_cost + best / parent_area >= n:
        return -1, -1
    if cut <= 0:
        return -1, -1
    for j in range(n):
        buf[s0 + j] = best_order[j]
    return cut, best_axis


# A pending node's bounds in a binned build: its box (lo, hi) and its centroids' box (lo, hi).
N_BOUNDS = 12


@jit_alloc
def _binned_scratch(bins):
    """Per axis and bin: item count, box lo, hi; sweep areas and counts; the node's bounds
    while it is split (the stack row it came from is reused by its children); the
    children's bounds, gathered by the partition."""
    return (np.zeros((3, bins), np.int64), np.empty((3, bins, 3)), np.empty((3, bins, 3)),
            np.empty(bins), np.empty(bins, np.int64), np.empty(N_BOUNDS),
            np.empty((2, N_BOUNDS)))


@jit
def _segment_bounds(rec, s0, e0, out, row):
    """The bounds (N_BOUNDS) of the items of records rec[s0:e0] into out[row]."""
    for k in range(3):
        out[row, k], out[row, 3 + k] = np.inf, -np.inf
        out[row, 6 + k], out[row, 9 + k] = np.inf, -np.inf
    for j in range(s0, e0):
        for k in range(3):
            out[row, k] = min(out[row, k], rec[j, k])
            out[row, 3 + k] = max(out[row, 3 + k], rec[j, 3 + k])
            out[row, 6 + k] = min(out[row, 6 + k], rec[j, 6 + k])
            out[row, 9 + k] = max(out[row, 9 + k], rec[j, 6 + k])


@jit
def _binned_split(rec, buf, s0, e0, leaf_size, traversal_cost, bins, node_lo, node_hi, me,
                  bounds, scratch):
    """Node `me` over buf[s0:e0] (records rec[s0:e0]), whose bounds (N_BOUNDS) are
    `bounds`: its box into node_lo/node_hi[me], and the best binned split: (items going
    left, axis), buf[s0:e0] and rec[s0:e0] partitioned accordingly and the two sides'
    bounds in the scratch's last array; (-1, -1) for a leaf. One pass bins the items on all three axes, one partitions them and gathers
    the sides' bounds (the same numbers as a pass over each side: min and max are exact),
    where a pass for the bounds and one per axis read every item five times."""
    b_n, b_lo, b_hi, r_area, r_n, nb, kids = scratch
    for k in range(N_BOUNDS):
        nb[k] = bounds[k]
    for k in range(3):
        node_lo[me, k], node_hi[me, k] = nb[k], nb[3 + k]
    n = e0 - s0
    if n <= leaf_size:
        return -1, -1
    # No more bins than items: most nodes are small, and clearing and sweeping 32 bins an
    # axis was most of their cost (a million triangles built in 0.85 of the time, SAH cost
    # within 0.01 %).
    bins = min(bins, n)
    s_0 = bins / (nb[9] - nb[6]) if nb[9] - nb[6] > 0.0 else 0.0
    s_1 = bins / (nb[10] - nb[7]) if nb[10] - nb[7] > 0.0 else 0.0
    s_2 = bins / (nb[11] - nb[8]) if nb[11] - nb[8] > 0.0 else 0.0
    for axis in range(3):
        for b in range(bins):
            b_n[axis, b] = 0
            for k in range(3):
                b_lo[axis, b, k], b_hi[axis, b, k] = np.inf, -np.inf
    for j in range(s0, e0):
        l0, l1, l2, h0, h1, h2 = rec[j, 0], rec[j, 1], rec[j, 2], rec[j, 3], rec[j, 4], rec[j, 5]
        for axis in range(3):
            scale = s_0 if axis == 0 else (s_1 if axis == 1 else s_2)
            if scale == 0.0:
                continue
            b = min(int((rec[j, 6 + axis] - nb[6 + axis]) * scale), bins - 1)
            b_n[axis, b] += 1
            b_lo[axis, b, 0] = min(b_lo[axis, b, 0], l0)
            b_lo[axis, b, 1] = min(b_lo[axis, b, 1], l1)
            b_lo[axis, b, 2] = min(b_lo[axis, b, 2], l2)
            b_hi[axis, b, 0] = max(b_hi[axis, b, 0], h0)
            b_hi[axis, b, 1] = max(b_hi[axis, b, 1], h1)
            b_hi[axis, b, 2] = max(b_hi[axis, b, 2], h2)
    best, best_axis, best_bin = np.inf, -1, -1
    for axis in range(3):
        if not nb[9 + axis] - nb[6 + axis] > 0.0:
            continue
        # Right-hand sweep: the boxes of bins b.. together.
        x0, x1, x2, y0, y1, y2, m = np.inf, np.inf, np.inf, -np.inf, -np.inf, -np.inf, 0
        for b in range(bins - 1, 0, -1):
            if b_n[axis, b] > 0:
                x0, y0 = min(x0, b_lo[axis, b, 0]), max(y0, b_hi[axis, b, 0])
                x1, y1 = min(x1, b_lo[axis, b, 1]), max(y1, b_hi[axis, b, 1])
                x2, y2 = min(x2, b_lo[axis, b, 2]), max(y2, b_hi[axis, b, 2])
                m += b_n[axis, b]
            r_n[b] = m
            e0_, e1_, e2_ = max(y0 - x0, 0.0), max(y1 - x1, 0.0), max(y2 - x2, 0.0)
            r_area[b] = e0_ * e1_ + e1_ * e2_ + e2_ * e0_ if m > 0 else 0.0
        x0, x1, x2, y0, y1, y2, m = np.inf, np.inf, np.inf, -np.inf, -np.inf, -np.inf, 0
        for b in range(bins - 1):  # split between bin b and b + 1
            if b_n[axis, b] > 0:
                x0, y0 = min(x0, b_lo[axis, b, 0]), max(y0, b_hi[axis, b, 0])
                x1, y1 = min(x1, b_lo[axis, b, 1]), max(y1, b_hi[axis, b, 1])
                x2, y2 = min(x2, b_lo[axis, b, 2]), max(y2, b_hi[axis, b, 2])
                m += b_n[axis, b]
            if m == 0 or r_n[b + 1] == 0:
                continue
            e0_, e1_, e2_ = max(y0 - x0, 0.0), max(y1 - x1, 0.0), max(y2 - x2, 0.0)
            cost = (e0_ * e1_ + e1_ * e2_ + e2_ * e0_) * m + r_area[b + 1] * r_n[b + 1]
            if cost < best:
                best, best_axis, best_bin = cost, axis, b
    parent_area = _box_area(node_lo, node_hi, me)
    if best_axis < 0 or (parent_area > 0 and traversal_cost + best / parent_area >= n):
        return -1, -1
    # Partition the segment: bins up to best_bin to the left; each item's bounds go to its
    # side as it is classified (every item once: the one swapped in is looked at next).
    scale = bins / (nb[9 + best_axis] - nb[6 + best_axis])
    c0 = nb[6 + best_axis]
    # Each side's box and centroid box in scalars (registers), not in the scratch array.
    a0, a1, a2, a3, a4, a5 = np.inf, np.inf, np.inf, -np.inf, -np.inf, -np.inf
    a6, a7, a8, a9, a10, a11 = np.inf, np.inf, np.inf, -np.inf, -np.inf, -np.inf
    z0, z1, z2, z3, z4, z5 = np.inf, np.inf, np.inf, -np.inf, -np.inf, -np.inf
    z6, z7, z8, z9, z10, z11 = np.inf, np.inf, np.inf, -np.inf, -np.inf, -np.inf
    i, j = s0, e0 - 1
    while i <= j:
        l0, l1, l2, h0, h1, h2 = rec[i, 0], rec[i, 1], rec[i, 2], rec[i, 3], rec[i, 4], rec[i, 5]
        m0, m1, m2 = rec[i, 6], rec[i, 7], rec[i, 8]
        b = min(int((rec[i, 6 + best_axis] - c0) * scale), bins - 1)
        if b <= best_bin:
            a0, a1, a2, a3, a4, a5 = min(a0, l0), min(a1, l1), min(a2, l2), \
                max(a3, h0), max(a4, h1), max(a5, h2)
            a6, a7, a8, a9, a10, a11 = min(a6, m0), min(a7, m1), min(a8, m2), \
                max(a9, m0), max(a10, m1), max(a11, m2)
            i += 1
        else:
            z0, z1, z2, z3, z4, z5 = min(z0, l0), min(z1, l1), min(z2, l2), \
                max(z3, h0), max(z4, h1), max(z5, h2)
            z6, z7, z8, z9, z10, z11 = min(z6, m0), min(z7, m1), min(z8, m2), \
                max(z9, m0), max(z10, m1), max(z11, m2)
            buf[i], buf[j] = buf[j], buf[i]
            for k in range(N_REC):  # (row i's values are in the scalars above)
                rec[i, k] = rec[j, k]
            rec[j, 0], rec[j, 1], rec[j, 2] = l0, l1, l2
            rec[j, 3], rec[j, 4], rec[j, 5] = h0, h1, h2
            rec[j, 6], rec[j, 7], rec[j, 8] = m0, m1, m2
            j -= 1
    left = (a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11)
    right = (z0, z1, z2, z3, z4, z5, z6, z7, z8, z9, z10, z11)
    for k in range(N_BOUNDS):
        kids[0, k], kids[1, k] = left[k], right[k]
    cut = i - s0
    if cut <= 0 or cut >= n:
        return -1, -1
    return cut, best_axis


@jit_alloc
def _top_split(rec, buf, s0, e0, bounds, leaf_size, traversal_cost, bins):
    """A node of the top of a threaded binned build (`build_binned`), split as
    _build_segment splits it, with scratch of its own, so that the nodes of a level are
    split on several threads at once: (cut, axis, box lo, box hi, the children's bounds)."""
    scratch = _binned_scratch(bins)
    node_lo, node_hi = np.empty((1, 3)), np.empty((1, 3))
    cut, axis = _binned_split(rec, buf, s0, e0, leaf_size, traversal_cost, bins, node_lo,
                              node_hi, 0, bounds, scratch)
    return cut, axis, node_lo[0].copy(), node_hi[0].copy(), scratch[-1].copy()


@jit_alloc
def _all_bounds(rec):
    out = np.empty((1, N_BOUNDS))
    _segment_bounds(rec, 0, rec.shape[0], out, 0)
    return out[0]


def _binned_top(rec, buf, task_size, pool):
    """The top of the binned build, the same decisions as _build_segment, until a node
    has at most `task_size` items: those become tasks (subtrees built on their own, in
    parallel). Level by level, a level's nodes split at once on the pool's threads, where
    one thread split them all in turn while the other waited. Returns per top node, depth
    first: bounds, right child, axis, and its kind (0 split, 1 leaf, 2 task) with its
    segment of buf."""
    def split(node):
        return _top_split(rec, buf, node["s"], node["e"], node["b"], LEAF_SIZE, TRAVERSAL_COST,
                          BINS)

    root = {"s": 0, "e": rec.shape[0], "b": _all_bounds(rec)}
    level = [root]
    while level:
        todo = []
        for node in level:
            if node["e"] - node["s"] <= task_size:
                node["kind"] = 2
            else:
                todo.append(node)
        level = []
        for node, (cut, axis, box_lo, box_hi, kids) in zip(todo, pool.map(split, todo)):
            node["lo"], node["hi"], node["axis"] = box_lo, box_hi, axis
            if cut <= 0:
                node["kind"] = 1
                continue
            node["kind"] = 0
            middle = node["s"] + cut
            node["kids"] = ({"s": node["s"], "e": middle, "b": kids[0]},
                            {"s": middle, "e": node["e"], "b": kids[1]})
            level += node["kids"]
    order, stack = [], [root]  # depth first, left child first
    while stack:
        node = stack.pop()
        node["at"] = len(order)
        order.append(node)
        if node["kind"] == 0:
            stack += [node["kids"][1], node["kids"][0]]
    unset = np.zeros(3)
    return (np.array([n.get("lo", unset) for n in order]).reshape(-1, 3),
            np.array([n.get("hi", unset) for n in order]).reshape(-1, 3),
            np.array([n["kids"][1]["at"] if n["kind"] == 0 else 0 for n in order], np.int64),
            np.array([n["axis"] if n["kind"] == 0 else 0 for n in order], np.int64),
            np.array([n["kind"] for n in order], np.int64),
            np.array([n["s"] for n in order], np.int64),
            np.array([n["e"] for n in order], np.int64))


def build_binned(lo, hi, threads: int | None = None):
    """`_build_binned`'s tree, node for node, with the subtrees below the top few levels
    built on `threads` threads at once (the builders release the GIL; tested equal)."""
    import os
    from concurrent.futures import ThreadPoolExecutor
    threads = threads or min(os.cpu_count() or 1, BUILD_THREADS)
    count = len(lo)
    if threads <= 1 or count < 4 * TASK_SIZE:
        return _build_binned(lo, hi, LEAF_SIZE, TRAVERSAL_COST, BINS)
    cent = np.empty((0, 3))  # (the binned build reads the records only)
    buf = np.arange(count)
    rec = records(lo, hi)
    with ThreadPoolExecutor(threads) as pool:
        t_lo, t_hi, t_a, t_axis, kind, seg_s, seg_e = _binned_top(
            rec, buf, max(count // (4 * threads), 1), pool)
        tasks = np.flatnonzero(kind == 2)
        # Largest first, so that no thread is left with a big one at the end.
        order = tasks[np.argsort(seg_s[tasks] - seg_e[tasks], kind="stable")]
        built = dict(zip(order.tolist(), pool.map(
            lambda t: _build_segment(lo, hi, cent, buf, rec, seg_s[t], seg_e[t], LEAF_SIZE,
                                     TRAVERSAL_COST, BINS), order.tolist())))
    # Stitch, depth first: each top node, or a task's subtree with its numbers shifted.
    parts_lo, parts_hi, parts_a, parts_n, parts_axis, parts_items = [], [], [], [], [], []
    base = n_items = 0
    where = np.zeros(len(kind), np.int64)  # each top node's final number
    right_of = {}  # final number of a split node -> top index of its right child
    for t in range(len(kind)):  # top nodes are in depth-first order already
        where[t] = base
        if kind[t] == 2:
            s_lo, s_hi, s_a, s_n, s_axis, s_items = built[t]
            parts_lo.append(s_lo)
            parts_hi.append(s_hi)
            parts_a.append(np.where(s_n > 0, s_a + n_items, s_a + base).astype(np.int32))
            parts_n.append(s_n)
            parts_axis.append(s_axis)
            parts_items.append(s_items)
            base += len(s_lo)
            n_items += len(s_items)
            continue
        parts_lo.append(t_lo[t:t + 1])
        parts_hi.append(t_hi[t:t + 1])
        parts_axis.append(t_axis[t:t + 1].astype(np.int32))
        if kind[t] == 1:  # a leaf at the top (its segment as the build left it)
            items = buf[seg_s[t]:seg_e[t]].astype(np.int32)
            parts_a.append(np.array([n_items], np.int32))
            parts_n.append(np.array([len(items)], np.int32))
            parts_items.append(items)
            n_items += len(items)
        else:
            right_of[base] = t_a[t]
            parts_a.append(np.zeros(1, np.int32))  # set below, once its right child has one
            parts_n.append(np.zeros(1, np.int32))
        base += 1
    node_a = np.concatenate(parts_a)
    for node, right in right_of.items():
        node_a[node] = where[right]
    return (np.concatenate(parts_lo), np.concatenate(parts_hi), node_a,
            np.concatenate(parts_n), np.concatenate(parts_axis), np.concatenate(parts_items))


@jit
def _box_area(lo, hi, i):
    """`_area` of row i: the half surface area of the box, with negative extents as zero."""
    e0 = max(hi[i, 0] - lo[i, 0], 0.0)
    e1 = max(hi[i, 1] - lo[i, 1], 0.0)
    e2 = max(hi[i, 2] - lo[i, 2], 0.0)
    return e0 * e1 + e1 * e2 + e2 * e0


@jit
def node_slab(o, d, inv, box, node, tmax):
    """(hit, t_near) of the ray with node's box (box[node] = lo, hi) over [0, tmax]: `slab`."""
    return slab(o, d, inv, (box[node, 0], box[node, 1], box[node, 2]),
                (box[node, 3], box[node, 4], box[node, 5]), tmax)


@jit
def slab(o, d, inv, lo, hi, tmax):
    """(hit, t_near) of the ray with the box lo, hi over [0, tmax]. Zero direction
    components are decided by the origin alone (0 * inf would be NaN); t_far is padded; NaN
    never counts as a hit."""
    t0, t1 = 0.0, tmax
    for k in range(3):
        if d[k] == 0.0:
            if not lo[k] <= o[k] <= hi[k]:
                return False, t0
        else:
            tn = (lo[k] - o[k]) * inv[k]
            tf = (hi[k] - o[k]) * inv[k]
            if tn > tf:
                tn, tf = tf, tn
            tf *= SLAB_PAD
            if not tn <= t0:
                t0 = tn
            if not tf >= t1:
                t1 = tf
            if not t0 <= t1:
                return False, t0
    return True, t0


def load_builders() -> int:
    """The builders' machine code loaded from Numba's cache, for the types the builds call
    them with, compiling nothing (a builder never compiled here stays so): what a warm
    server (lang/warm.py) does before it forks, so that its children do not (0.2-0.25 s of
    a first build, measured in fresh processes). How many were loaded."""
    n = 64
    lo = np.arange(3 * n, dtype=np.float64).reshape(n, 3)
    hi, buf, i0 = lo + 0.5, np.arange(n), np.int64(0)
    calls = [(_build_compiled, lo, hi, LEAF_SIZE, TRAVERSAL_COST), (records, lo, hi),
             (_all_bounds, lo), (_top_split, lo, buf, i0, i0, lo[0], LEAF_SIZE,
                                 TRAVERSAL_COST, BINS),
             (_build_segment, lo, hi, lo, buf, lo, i0, i0, LEAF_SIZE, TRAVERSAL_COST, BINS)]
    return sum(load_cached(*call) for call in calls)
