"""Per-thread scratch for the kernels: one tuple of arrays, made in Python once per thread
and passed down (the kernels allocate nothing). Its members have names, not bare indices."""

from __future__ import annotations

import itertools

import numpy as np

from renderer.config import MAX_INTERIORS
from renderer.pack import S_SLOTS, SLOT_THREADS

STACK_CAP = 64          # secondary rays pending per sample (depth-first, so ~ the trace depth)
BVH_STACK = 128         # BVH nodes pending per traversal
# The BVH stack array also holds, after the top-level walk's BVH_STACK entries, those of an
# instanced mesh's walk (nested in it), then the thread's two instance slot rows (pack's
# SLOT_THREADS; closest hits, shadow crossings): members of their own would make the
# scratch tuple, which every call passes, two arrays longer (CSG scenes rendered 4 % slower).
MESH_STACK_AT = BVH_STACK
SLOTS_AT = 2 * BVH_STACK
SLOT_CLOSEST, SLOT_SHADOW = SLOTS_AT, SLOTS_AT + 1
# Then one entry per light: the top-level item that last blocked a shadow ray towards it
# wholly (-1: none), tested first by the next (POV-Ray's shadow cache, see
# traverse.shadow_pass); forgotten at the start of every row, so that a row's counters do
# not depend on which rows a thread rendered before it.
SHADOW_CACHE_AT = SLOTS_AT + 2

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

_turn = itertools.count()  # which slot pair the next scratch takes


def make_work(S, csg_leaves, n=1):
    """Per-thread scratch: ray stack (floats, ints), CSG hit list, CSG node values, BVH stacks
    and instance slots (each scratch made takes the next pair of SLOT_THREADS, so threads
    rendering one scene at once never share one), interior lists, the sub-pixel offsets
    (u + 0.5) / n of an n x n grid (two divisions a camera ray fewer; render_rows needs W
    made for at least its n). Plain Python (numpy): compiling it took a second."""
    stacks = np.full(SHADOW_CACHE_AT + max(1, S.light_i.shape[0]), -1, np.int32)
    first = int(S.settings[S_SLOTS])
    if first >= 0:
        stacks[SLOTS_AT:SHADOW_CACHE_AT] = first + 2 * (next(_turn) % SLOT_THREADS) + np.arange(2)
    return (np.empty((STACK_CAP, 10)), np.empty((STACK_CAP, 5 + MAX_INTERIORS), np.int32),
            np.empty(max(1, 4 * csg_leaves)), np.empty(max(1, 4 * csg_leaves), np.int32),
            np.empty(max(1, S.node_i.shape[0]), np.bool_), stacks,
            np.empty(MAX_INTERIORS, np.int32), np.empty(MAX_INTERIORS, np.int32),
            np.empty(MAX_INTERIORS, np.int32), (np.arange(max(1, n)) + 0.5) / max(1, n))
