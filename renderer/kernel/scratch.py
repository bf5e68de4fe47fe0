"""Per-thread scratch for the kernels: one tuple of arrays, made in Python once per thread
and passed down (the kernels allocate nothing). Its members have names, not bare indices."""

from __future__ import annotations

import numpy as np

from renderer.config import MAX_INTERIORS

STACK_CAP = 64          # secondary rays pending per sample (depth-first, so ~ the trace depth)
BVH_STACK = 128         # BVH nodes pending per traversal

# The members of the scratch tuple W.
(W_RAY_F,       # pending rays, floats: origin, direction, weight, scalar weight
 W_RAY_I,       # pending rays, ints: level, continued, kind, interiors, origin prim, list
 W_HIT_T,       # CSG operand hits in order: distances
 W_HIT_PRIM,    # ... and their primitives
 W_NODE_VAL,    # CSG inside tests: a value per node
 W_BVH_STACK,   # BVH nodes pending
 W_INTERIORS,   # the interiors an ordered shadow ray is in
 W_CUR,         # the interiors of the ray being traced
 W_NEXT,        # the interiors of the ray it spawns
 W_GRID) = range(10)  # sub-pixel offsets (u + 0.5) / n of the n x n anti-aliasing grid


def make_work(S, csg_leaves, n=1):
    """Per-thread scratch: ray stack (floats, ints), CSG hit list, CSG node values, BVH stack,
    interior lists, and the sub-pixel offsets (u + 0.5) / n of an n x n grid (two divisions
    a camera ray fewer; render_rows needs W made for at least its n). Plain Python (numpy):
    compiling it took a second."""
    return (np.empty((STACK_CAP, 10)), np.empty((STACK_CAP, 5 + MAX_INTERIORS), np.int32),
            np.empty(max(1, 4 * csg_leaves)), np.empty(max(1, 4 * csg_leaves), np.int32),
            np.empty(max(1, S.node_i.shape[0]), np.bool_), np.empty(BVH_STACK, np.int32),
            np.empty(MAX_INTERIORS, np.int32), np.empty(MAX_INTERIORS, np.int32),
            np.empty(MAX_INTERIORS, np.int32), (np.arange(max(1, n)) + 0.5) / max(1, n))
