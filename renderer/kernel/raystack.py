"""The Whitted tree of one camera ray: an explicit stack of pending rays (reflected,
refracted, totally reflected, transmitted), each weighed and cut by the depth limit and the
weight bailout."""

from __future__ import annotations

import numpy as np

from renderer.config import EPSILON, IOR_EQUAL_TOL, MAX_INTERIORS
from renderer.optics import grey, interior_fade, reflect, refract, transmitted
from renderer.pack import (I_INTERIOR, I_MAT, I_OBJECT, M_CONSERVE, M_FADE_COLOR, M_FADE_DIST,
                           M_FADE_POWER, S_ADC, S_ALPHA, S_BACKGROUND, S_MAX_DIST, S_MAX_LEVEL,
                           S_SKIP_CAMERA)
from renderer.stats import (C_ADC_CUT, C_DEPTH_CUT, C_MAX_LEVEL, C_REFLECTED, C_REFRACTED,
                            C_STACK_FULL, C_TIR, C_TRANSMITTED)
from renderer.vec import add, dot, hadamard, max3, neg

from .flags import (F_CONSERVE, F_INTERIOR_FADE, F_REFLECTION, F_REFRACTION, F_TRANSPARENCY,
                    internal)
from .lights import interior_index
from .pigments import pigment_at
from .primitives import hit_frame, leaving, offset_origin
from .scratch import SLOT_CLOSEST, W_CUR, W_NEXT, W_RAY_F, W_RAY_I
from .shading import reflectivity, shade_local
from .traverse import closest_hit

# Ray kinds on the stack (for the statistics).
R_CAMERA, R_REFLECTED, R_REFRACTED, R_TIR, R_TRANSMITTED = range(5)


@internal
def push_ray(fs, is_, sp, o, d, w, wscalar, level, continued, kind, origin, ilist, nint, cnt):
    if sp >= fs.shape[0]:
        cnt[C_STACK_FULL] += 1
        return sp
    fs[sp, 0], fs[sp, 1], fs[sp, 2] = o
    fs[sp, 3], fs[sp, 4], fs[sp, 5] = d
    fs[sp, 6], fs[sp, 7], fs[sp, 8] = w
    fs[sp, 9] = wscalar
    is_[sp, 0], is_[sp, 1], is_[sp, 2], is_[sp, 3] = level, continued, kind, nint
    is_[sp, 4] = origin
    for k in range(nint):
        is_[sp, 5 + k] = ilist[k]
    return sp + 1


@internal(inline='always')
def push(W, sp, o, d, w, wscalar, level, continued, kind, origin, ilist, nint, cnt):
    return push_ray(W[W_RAY_F], W[W_RAY_I], np.int64(sp), o, d, w, np.float64(wscalar),
                    np.int64(level),
                    np.int64(continued), np.int64(kind), np.int64(origin), ilist, np.int64(nint),
                    cnt)


@internal(inline='always')
def trace(S, o, d, W, cnt, id_only):
    """The Whitted tree of one camera ray, depth first through an explicit stack (no Python
    recursion). Returns (r, g, b, covered, first object id); with `id_only` only the first
    hit is found (colour 0).

    Inlined, as closest_hit is: a call would copy the packed scene's array descriptors (some
    250 words) onto the stack each time, which cost more than the ray tests themselves."""
    st = S.settings
    max_level = int(st[S_MAX_LEVEL])
    adc = st[S_ADC]
    fs, is_ = W[W_RAY_F], W[W_RAY_I]
    cur = W[W_CUR]
    nxt = W[W_NEXT]
    init = S.init_interiors
    sp = push(W, 0, o, d, (1.0, 1.0, 1.0), 1.0, 0, 0, R_CAMERA, -1, init[1:], init[0], cnt)
    C = (0.0, 0.0, 0.0)
    covered = 0.0
    obj_id = -1
    while sp > 0:
        sp -= 1
        o = (fs[sp, 0], fs[sp, 1], fs[sp, 2])
        d = (fs[sp, 3], fs[sp, 4], fs[sp, 5])
        w = (fs[sp, 6], fs[sp, 7], fs[sp, 8])
        wscalar = fs[sp, 9]
        level, continued, kind, nint = is_[sp, 0], is_[sp, 1], is_[sp, 2], is_[sp, 3]
        origin = is_[sp, 4]
        for k in range(nint):
            cur[k] = is_[sp, 5 + k]
        # Refused at the depth limit (black) or cut by the weight bailout.
        if level >= max_level:
            cnt[C_DEPTH_CUT] += 1
            continue
        if wscalar < adc:
            cnt[C_ADC_CUT] += 1
            continue
        if not continued:
            level += 1
        if level > cnt[C_MAX_LEVEL]:
            cnt[C_MAX_LEVEL] = level
        if kind == R_REFLECTED:
            cnt[C_REFLECTED] += 1
        elif kind == R_REFRACTED:
            cnt[C_REFRACTED] += 1
        elif kind == R_TIR:
            cnt[C_TIR] += 1
        elif kind == R_TRANSMITTED:
            cnt[C_TRANSMITTED] += 1
        t, prim = closest_hit(S, o, d, 0.0, S.settings[S_MAX_DIST],
                              int(S.settings[S_SKIP_CAMERA]), np.int64(origin), W, cnt,
                              np.int64(SLOT_CLOSEST))
        if prim < 0:
            if kind == R_CAMERA and st[S_ALPHA] != 0.0:
                continue  # transparent black where the camera sees nothing (+UA)
            C = add(C, hadamard(w, (st[S_BACKGROUND], st[S_BACKGROUND + 1], st[S_BACKGROUND + 2])))
            continue
        if kind == R_CAMERA:
            covered = 1.0
            obj_id = S.prim_i[prim, I_OBJECT]
            if id_only:
                break
        # Surface: point, normals facing the ray, pigment.
        P, ng, ns = hit_frame(S, prim, o, d, t)
        N = neg(ns) if dot(ns, d) > 0.0 else ns
        pig = pigment_at(S, prim, P)
        mat = S.prim_i[prim, I_MAT]
        C = add(C, hadamard(w, shade_local(S, prim, P, ng, N, d, pig, cur, nint, W, cnt)))
        if not (F_REFLECTION or F_TRANSPARENCY):
            continue
        cos_i = min(1.0, -dot(d, N))
        obj = S.prim_i[prim, I_INTERIOR]
        refl, refl_w = (0.0, 0.0, 0.0), 0.0
        if F_REFLECTION:
            refl, refl_w = reflectivity(S.mat_f, S.interior_ior, np.int64(mat), cos_i,
                                         np.int64(obj), cur, np.int64(nint))
        tir = False
        if F_TRANSPARENCY:
            fil = transmitted(pig)
            if F_CONSERVE and S.mat_f[mat, M_CONSERVE] != 0.0:
                fil = (fil[0] * min(1.0, 1.0 - refl[0]), fil[1] * min(1.0, 1.0 - refl[1]),
                       fil[2] * min(1.0, 1.0 - refl[2]))
            if grey(fil) > adc:
                tw = wscalar * max(abs(fil[0]), max(abs(fil[1]), abs(fil[2])))
                # Interior fade on the light leaving the medium the incoming ray was in.
                att = (1.0, 1.0, 1.0)
                k = interior_index(cur, nint, obj)
                if F_INTERIOR_FADE and k >= 0:
                    fd = S.mat_f[mat, M_FADE_DIST]
                    if abs(fd) > EPSILON:
                        fc = (S.mat_f[mat, M_FADE_COLOR], S.mat_f[mat, M_FADE_COLOR + 1],
                              S.mat_f[mat, M_FADE_COLOR + 2])
                        att = interior_fade(t, fd, S.mat_f[mat, M_FADE_POWER], fc)
                # The new interior list and the relative ior (ComputeRefraction).
                nn = 0
                for j in range(nint):
                    nxt[j] = cur[j]
                nn = nint
                ior = S.interior_ior[obj]
                if nint == 0:
                    eta = 1.0 / ior
                    nxt[0] = obj
                    nn = 1
                elif k == nint - 1:
                    nn = nint - 1
                    eta = ior / (S.interior_ior[cur[nint - 2]] if nint >= 2 else 1.0)
                elif k >= 0:
                    eta = 1.0
                    for j in range(k, nint - 1):
                        nxt[j] = cur[j + 1]
                    nn = nint - 1
                else:
                    eta = S.interior_ior[cur[nint - 1]] / ior
                    if nint < MAX_INTERIORS:
                        nxt[nint] = obj
                        nn = nint + 1
                # The ray that goes on (one push site: each inlined site costs compile time).
                D, wt, cont, rk, lst, nl = d, hadamard(hadamard(w, att), fil), 1, R_TRANSMITTED, \
                    nxt, nn  # a continued ray: straight on, no trace level used
                if F_REFRACTION and abs(eta - 1.0) >= IOR_EQUAL_TOL:
                    tir, T = refract(d, N, eta)
                    if tir:
                        D, wt, cont, rk, lst, nl = reflect(d, N), hadamard(w, att), 0, R_TIR, \
                            cur, nint
                    else:
                        D, cont, rk = T, 0, R_REFRACTED
                o2 = offset_origin(S, prim, P, ng, D)
                sp = push(W, sp, o2, D, wt, tw, level, cont, rk, leaving(S, prim, ng, D), lst,
                          nl, cnt)
        if F_REFLECTION and not tir and max3(refl) > 0.0:
            R = reflect(d, N)  # unit to a few ulps (d and N are): no normalising needed
            o2 = offset_origin(S, prim, P, ng, R)
            sp = push(W, sp, o2, R, hadamard(w, refl), wscalar * refl_w, level, 0,
                      R_REFLECTED, leaving(S, prim, ng, R), cur, nint, cnt)
    return C[0], C[1], C[2], covered, obj_id
