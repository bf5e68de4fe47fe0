"""The pigment of a primitive at a point: solid colours, checkers (nested), gradients and
image maps (their lookups are in renderer/patterns.py)."""

from __future__ import annotations

import math

from renderer.config import CHECKER_BIAS
from renderer.pack import (I_MAT, I_PATTERN, M_PIGMENT, PG_X, P_CHECKER, P_GRADIENT, P_IMAGE,
                           P_SOLID)
from renderer.patterns import gradient_color, image_color
from renderer.vec import xform_point

from .flags import F_CHECKER, F_GRADIENT, F_IMAGE_MAP, internal

@internal(inline='always')
def pigment_at(S, prim, P):
    """(r, g, b, filter, transmit) of primitive prim's pigment at world point P."""
    node = int(S.mat_f[S.prim_i[prim, I_MAT], M_PIGMENT])
    c = S.pig_f
    if not (F_CHECKER or F_GRADIENT or F_IMAGE_MAP):
        return (c[node, 0], c[node, 1], c[node, 2], c[node, 3], c[node, 4])
    q = xform_point(S.pattern_x, S.prim_i[prim, I_PATTERN], 0, P)
    for _ in range(64):  # checkers nest: walk down to the chosen leaf
        kind = S.pig_i[node, 0]
        if kind == P_SOLID:
            break
        q = xform_point(S.pig_f, node, PG_X, q)
        if F_CHECKER and kind == P_CHECKER:
            v = (math.floor(q[0] + CHECKER_BIAS) + math.floor(q[1] + CHECKER_BIAS)
                 + math.floor(q[2] + CHECKER_BIAS))
            node = S.pig_i[node, 2] if (int(v) & 1) else S.pig_i[node, 1]
            continue
        if F_GRADIENT and kind == P_GRADIENT:
            return gradient_color(S, node, q)
        if F_IMAGE_MAP and kind == P_IMAGE:
            return image_color(S, S.pig_i[node, 1], S.pig_i[node, 2], q)
        break
    return (c[node, 0], c[node, 1], c[node, 2], c[node, 3], c[node, 4])
