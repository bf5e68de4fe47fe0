"""Lights: the direction, distance and attenuated colour of each kind, the shadow a point
receives from a point (ordered through interiors when a fade needs it) or an area light."""

from __future__ import annotations

import math

import numpy as np

from renderer.config import EPSILON, MAX_INTERIORS
from renderer.optics import cubic_spline, fade, interior_fade, power, transmitted
from renderer.pack import (I_INTERIOR, I_MAT, LF_AXIS1, LF_AXIS2, LF_COLOR, LF_COS_FALLOFF,
                           LF_COS_RADIUS, LF_DIR, LF_FADE_DIST, LF_FADE_POWER, LF_POS,
                           LF_TIGHTNESS, LI_JITTER, LI_KIND, LI_SEED, LI_SIZE1, LI_SIZE2,
                           LI_WEIGHTS, L_AREA, L_PARALLEL, L_SPOT, M_FADE_COLOR, M_FADE_DIST,
                           M_FADE_POWER, M_OPAQUE, S_ORDERED_SHADOWS, S_SHADOW_CACHE, S_SHADOW_TOL,
                           S_SKIP_SHADOW)
from renderer.stats import C_SHADOW
from renderer.vec import dot, hadamard, madd, max3, mul, neg, sub

from .flags import (F_AREA, F_CSG, F_INTERIOR_FADE, F_JITTER, F_LIGHT_FADE, F_PARALLEL,
                    F_SPOT, F_TRANSPARENCY, internal)
from .pigments import pigment_at
from .primitives import hit_frame, leaving, offset_origin
from .scratch import SHADOW_CACHE_AT, SLOT_SHADOW, W_INTERIORS
from .traverse import closest_hit, shadow_pass

SHADOW_CROSSINGS = 64   # transparent surfaces one shadow ray may cross


@internal
def interior_index(ilist, n, obj):
    for k in range(n):
        if ilist[k] == obj:
            return k
    return -1


@internal(inline='always')
def shadow_cache(S, l):
    """Light l's shadow cache entry in the scratch (traverse.shadow_pass), or -1: none in
    kernels with CSG, where it made lenses-prisms render 1.25 times as long (the compiled
    walk changes, whether the cache is used or not) and csg no faster."""
    if F_CSG or S.settings[S_SHADOW_CACHE] == 0.0:
        return -1
    return SHADOW_CACHE_AT + l


@internal(inline='always')
def shadow_filter(S, l, prim0, P, ng, L, dist, ilist0, nint0, W, cnt):
    """Light fraction reaching P from distance `dist` along L: 0 behind any opaque occluder,
    else the product of `pig * filter + transmit` at every surface crossed (no refraction).
    In one unordered pass, with light l's shadow cache, unless an interior fade needs the
    crossings in order."""
    o = offset_origin(S, prim0, P, ng, L)
    remaining = dist - S.settings[S_SHADOW_TOL]
    if not F_INTERIOR_FADE or S.settings[S_ORDERED_SHADOWS] == 0.0:
        cnt[C_SHADOW] += 1
        return shadow_pass(S, o, L, remaining, int(S.settings[S_SKIP_SHADOW]),
                           leaving(S, prim0, ng, L), shadow_cache(S, l), W, cnt)
    f = (1.0, 1.0, 1.0)
    ilist = W[W_INTERIORS]
    nint = nint0
    if F_INTERIOR_FADE:
        for k in range(nint0):
            ilist[k] = ilist0[k]
    for _ in range(SHADOW_CROSSINGS):
        cnt[C_SHADOW] += 1
        t, prim = closest_hit(S, o, L, 0.0, remaining, int(S.settings[S_SKIP_SHADOW]),
                              np.int64(-1), W, cnt, np.int64(SLOT_SHADOW))
        if prim < 0:
            return f
        if not F_TRANSPARENCY:
            return (0.0, 0.0, 0.0)
        mat = S.prim_i[prim, I_MAT]
        if S.mat_f[mat, M_OPAQUE] != 0.0:
            return (0.0, 0.0, 0.0)
        Q, gq, _ = hit_frame(S, prim, o, L, t)
        pig = pigment_at(S, prim, Q)
        fil = transmitted(pig)
        if F_INTERIOR_FADE:
            obj = S.prim_i[prim, I_INTERIOR]
            k = interior_index(ilist, nint, obj)
            mf = S.mat_f
            if k >= 0:
                if mf[mat, M_FADE_POWER] > 0.0 and abs(mf[mat, M_FADE_DIST]) > EPSILON:
                    fc = (mf[mat, M_FADE_COLOR], mf[mat, M_FADE_COLOR + 1],
                          mf[mat, M_FADE_COLOR + 2])
                    fil = hadamard(fil, interior_fade(t, mf[mat, M_FADE_DIST],
                                                      mf[mat, M_FADE_POWER], fc))
                for j in range(k, nint - 1):
                    ilist[j] = ilist[j + 1]
                nint -= 1
            elif nint < MAX_INTERIORS:
                ilist[nint] = obj
                nint += 1
        f = hadamard(f, fil)
        if max3(f) <= 0.0:
            return (0.0, 0.0, 0.0)
        o = offset_origin(S, prim, Q, gq, L)
        remaining -= t
    return f


@internal
def hash_uniform(seed, a, b, c):
    """A deterministic uniform [0, 1) from integers (splitmix64 finaliser)."""
    z = np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(a & 0xFFFFFFFFFFFF)
    z = (z ^ np.uint64(b & 0xFFFFFFFFFFFF)) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(31)) ^ np.uint64(c & 0xFFFFFFFFFFFF)) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(29))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@internal(inline='always')
def light_shadow(S, l, prim, P, ng, L, dist, ilist, nint, W, cnt):
    """The light fraction reaching P from light l (at `dist` along L): its shadow_filter, or
    for an area light POV-Ray's sum over its n1 x n2 samples with their recursive averaging
    weights (precomputed in pack); jitter from a hash of the seed, the sample and the
    shading point, so it is the same on every run and with any thread count. One call site
    of shadow_filter for both: each inlined copy of it (a BVH walk, a closest hit) cost
    compile time."""
    area = F_AREA and S.light_i[l, LI_KIND] == L_AREA
    n, n1, n2, base, hp = 1, 1, 1, 0, 0
    c = a1 = a2 = (0.0, 0.0, 0.0)
    jitter = False
    if area:
        lf = S.light_f
        n1, n2 = S.light_i[l, LI_SIZE1], S.light_i[l, LI_SIZE2]
        n = n1 * n2
        base = S.light_i[l, LI_WEIGHTS]
        c = (lf[l, LF_POS], lf[l, LF_POS + 1], lf[l, LF_POS + 2])
        a1 = (lf[l, LF_AXIS1], lf[l, LF_AXIS1 + 1], lf[l, LF_AXIS1 + 2])
        a2 = (lf[l, LF_AXIS2], lf[l, LF_AXIS2 + 1], lf[l, LF_AXIS2 + 2])
        jitter = F_JITTER and S.light_i[l, LI_JITTER] != 0
        if jitter:
            hp = (int(P[0] * 1e9) ^ (int(P[1] * 1e9) << 1)) ^ (int(P[2] * 1e9) << 2)
    total = (0.0, 0.0, 0.0)
    for k in range(n):
        w = 1.0
        if area:
            u, v = k // n2, k % n2
            w = S.area_w[base + u * n2 + v]
            if w == 0.0:
                continue
            fu, fv = float(u), float(v)
            if jitter:
                fu += hash_uniform(S.light_i[l, LI_SEED], hp, u * 65536 + v, l) - 0.5
                fv += hash_uniform(S.light_i[l, LI_SEED] + 1, hp, u * 65536 + v, l) - 0.5
            q = c
            if n1 > 1:
                q = madd(q, a1, fu / (n1 - 1) - 0.5)
            if n2 > 1:
                q = madd(q, a2, fv / (n2 - 1) - 0.5)
            to = sub(q, P)
            dist = math.sqrt(dot(to, to))
            L = mul(to, 1.0 / dist)
        f = shadow_filter(S, l, prim, P, ng, L, dist, ilist, nint, W, cnt)
        if not area:
            return f
        total = madd(total, f, w)
    return total


@internal(inline='always')
def light_ray(lf, li, l, P):
    """(L, dist, attenuated colour) of light l (rows of light_f, light_i) at P
    (docs/pov-semantics.md 2.2-2.4)."""
    kind = li[l, LI_KIND]
    pos = (lf[l, LF_POS], lf[l, LF_POS + 1], lf[l, LF_POS + 2])
    col = (lf[l, LF_COLOR], lf[l, LF_COLOR + 1], lf[l, LF_COLOR + 2])
    sdir = (lf[l, LF_DIR], lf[l, LF_DIR + 1], lf[l, LF_DIR + 2])
    if F_PARALLEL and kind == L_PARALLEL:
        L = neg(sdir)
        dist = dot(sub(pos, P), L)  # projected: objects behind the light's plane don't shadow
    else:
        to = sub(pos, P)
        dist = math.sqrt(dot(to, to))
        L = mul(to, 1.0 / dist) if dist > 0.0 else sdir
    att = 1.0
    if F_SPOT and kind == L_SPOT:
        cth = -dot(L, sdir)
        if cth <= 0.0:
            return L, dist, (0.0, 0.0, 0.0)
        tight = lf[l, LF_TIGHTNESS]
        att = power(cth, tight) if tight != 0.0 else 1.0
        cr = lf[l, LF_COS_RADIUS]
        if cr > 0.0 and cth < cr:
            att *= cubic_spline(lf[l, LF_COS_FALLOFF], cr, cth)
    if F_LIGHT_FADE:
        fp, fd = lf[l, LF_FADE_POWER], lf[l, LF_FADE_DIST]
        if fp > 0.0 and abs(fd) > EPSILON:
            att *= fade(dist, fd, fp)
    return L, dist, mul(col, att)
