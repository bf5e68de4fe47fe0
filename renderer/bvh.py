"""A SAH bounding volume hierarchy over item bounds, flattened depth first.

Node i's left child is i + 1 and its right child `a[i]`; a leaf has `n[i] > 0` items at
`items[a[i]:a[i] + n[i]]`. The builder sweeps every split of the centroid order on each axis
(exact SAH, numpy-vectorised per node). The traversal lives in the kernel; `node_slab` is
its box test.
"""

from __future__ import annotations

import numpy as np

from renderer.config import SLAB_PAD, jit

LEAF_SIZE = 4          # a node with at most this many items is always a leaf
TRAVERSAL_COST = 1.0   # SAH cost of visiting a node, relative to one primitive test


def _area(lo, hi):
    e = np.maximum(hi - lo, 0.0)
    return e[..., 0] * e[..., 1] + e[..., 1] * e[..., 2] + e[..., 2] * e[..., 0]


def build(lo: np.ndarray, hi: np.ndarray):
    """Build over item boxes (n, 3) each; returns (node_lo, node_hi, a, n, axis, items)."""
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


@jit
def node_slab(o, d, inv, box, node, tmax):
    """(hit, t_near) of the ray with node's box (box[node] = lo, hi) over [0, tmax]. Zero
    direction components are decided by the origin alone (0 * inf would be NaN); t_far is
    padded; NaN never counts as a hit."""
    t0, t1 = 0.0, tmax
    for k in range(3):
        if d[k] == 0.0:
            if not box[node, k] <= o[k] <= box[node, 3 + k]:
                return False, t0
        else:
            tn = (box[node, k] - o[k]) * inv[k]
            tf = (box[node, 3 + k] - o[k]) * inv[k]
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
