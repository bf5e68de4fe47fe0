"""The Whitted kernel over a `Packed` scene: closest hits, CSG, shadows, shading, the ray
stack and the per-pixel loops.

This file is also a template. The block of `F_*` flags below is the set of features compiled
in; `renderer.specialise` writes a copy of this module per feature set with the flags fixed
(Numba folds the constant branches away, so unused code is never typed or compiled) and
imports it from the kernel cache. Imported as is, with every flag on, it is the all-features
kernel.
"""

from __future__ import annotations

import math

import numpy as np

from renderer.bvh import node_slab
from renderer.config import (CHECKER_BIAS, CSG_PROBE_REL, EPSILON, IOR_EQUAL_TOL,
                             MAX_INTERIORS, OFFSET_REL, TORUS_OFFSET_REL, jit, jit_alloc,
                             jit_alloc_internal, jit_internal)
from renderer.intersect import (K_BOX, K_CONE, K_CYLINDER, K_DISC, K_PLANE, K_SMOOTH, K_SPHERE,
                                K_TORUS, K_TRIANGLE, barycentric, box_hits, box_inside,
                                box_normal, cone_hits, cone_inside, cone_normal, disc_hits,
                                plane_hits, plane_inside, sphere_hits, sphere_inside,
                                sphere_normal, torus_hits, torus_inside, torus_normal,
                                triangle_hits, triangle_normal)
from renderer.optics import (cubic_spline, fade, fr_dielectric, grey, interior_fade,
                             metallic_fresnel, power, reflect, refract, transmitted)
from renderer.pack import (I_HASX, I_INTERIOR, I_KIND, I_MAT, I_NODE, I_OBJECT,
                           I_PATTERN, LI_KIND, M_PIGMENT, PG_DIR, PG_X, X_OFW, X_SCALE, X_WFO,
                           CAM_DIRECTION, CAM_LOCATION, CAM_ORTHO, CAM_RIGHT, CAM_UP,
                           FLAG_INVERSE, L_AREA, L_PARALLEL, L_SPOT, LF_AXIS1,
                           LF_AXIS2, LF_COLOR, LF_COS_FALLOFF, LF_COS_RADIUS, LF_DIR,
                           LF_FADE_DIST, LF_FADE_POWER, LF_POS, LF_SHADOWLESS, LF_TIGHTNESS,
                           LI_JITTER, LI_SEED, LI_SIZE1, LI_SIZE2, LI_WEIGHTS, M_AMBIENT,
                           M_BRILLIANCE, M_CONSERVE, M_DIFFUSE, M_EMISSION, M_FADE_COLOR,
                           M_FADE_DIST, M_FADE_POWER, M_FALLOFF, M_FRESNEL, M_METALLIC, M_OPAQUE,
                           M_PHONG, M_PHONG_SIZE, M_REFL_MAX, M_REFL_MIN, M_SPEC_EXP,
                           M_SPECULAR, OP_DIFFERENCE, OP_INTERSECTION, OP_LEAF, OP_MERGE,
                           P_CHECKER, P_GRADIENT, P_IMAGE, P_SOLID, S_ADC, S_ALPHA,
                           S_AMBIENT_LIGHT, S_BACKGROUND, S_HEIGHT, S_MAX_DIST, S_MAX_LEVEL,
                           S_ORDERED_SHADOWS, S_SHADOW_TOL, S_SKIP_CAMERA, S_SKIP_SHADOW,
                           S_WIDTH)
from renderer.stats import (C_ADC_CUT, C_BVH_NODES, C_DEPTH_CUT, C_HITS, C_MAX_LEVEL, C_NAN,
                            C_REFLECTED, C_REFRACTED, C_SAMPLES, C_SHADOW, C_STACK_FULL,
                            C_TESTS, C_TIR, C_TRANSMITTED, N_COUNTERS)
from renderer.vec import (add, dot, hadamard, madd, max3, max_abs, mul, neg, normalize,
                          sub, xform_normal, xform_point, xform_vector)

INF = math.inf

# --- FEATURE FLAGS BEGIN (generated kernels replace this block) ---
F_SPHERE = True
F_PLANE = True
F_BOX = True
F_CYLINDER = True
F_CONE = True
F_DISC = True
F_TORUS = True
F_TRIANGLE = True
F_SMOOTH = True
F_CSG = True
F_TRANSFORM = True
F_BVH = True
F_GENERIC = True
F_SPOT = True
F_PARALLEL = True
F_AREA = True
F_JITTER = True
F_LIGHT_FADE = True
F_SHADOWLESS = True
F_NO_SHADOW = True
F_EMISSION = True
F_BRILLIANCE = True
F_PHONG = True
F_SPECULAR = True
F_METALLIC = True
F_REFLECTION = True
F_FRESNEL = True
F_TRANSPARENCY = True
F_REFRACTION = True
F_INTERIOR_FADE = True
F_CONSERVE = True
F_CHECKER = True
F_GRADIENT = True
F_IMAGE_MAP = True
PYTHON_CALLS = True
# --- FEATURE FLAGS END ---

# Functions only the kernel calls are compiled without Python wrappers (config.jit_internal),
# except in the copy that tests call into (PYTHON_CALLS; this template has it on).
internal = jit if PYTHON_CALLS else jit_internal
internal_alloc = jit_alloc if PYTHON_CALLS else jit_alloc_internal

STACK_CAP = 64          # secondary rays pending per sample (depth-first, so ~ the trace depth)
BVH_STACK = 128         # BVH nodes pending per traversal
SHADOW_CROSSINGS = 64   # transparent surfaces one shadow ray may cross
GRADIENT_WRAP = 1.00001  # POV-Ray's Evaluate_TPat modulus for ramp patterns
AA_GAMMA = 2.5          # POV-Ray compares anti-aliasing samples in this gamma

# Ray kinds on the stack (for the statistics).
R_CAMERA, R_REFLECTED, R_REFRACTED, R_TIR, R_TRANSMITTED = range(5)


# ====================================================================== primitive dispatch
@internal
def prim_hits(S, i, o, d):
    """All roots of primitive i with the world ray (o, d): (n, t0, t1, t2, t3)."""
    kind = S.prim_i[i, I_KIND]
    p = S.prim_f
    if F_TRANSFORM and S.prim_i[i, I_HASX]:
        o = xform_point(S.prim_f, i, X_OFW, o)
        d = xform_vector(S.prim_f, i, X_OFW, d)
    if F_SPHERE and kind == K_SPHERE:
        return sphere_hits(o, d, (p[i, 0], p[i, 1], p[i, 2]), p[i, 3])
    if F_PLANE and kind == K_PLANE:
        return plane_hits(o, d, (p[i, 0], p[i, 1], p[i, 2]), p[i, 3])
    if F_BOX and kind == K_BOX:
        return box_hits(o, d, (p[i, 0], p[i, 1], p[i, 2]), (p[i, 3], p[i, 4], p[i, 5]))
    if F_CYLINDER and kind == K_CYLINDER:
        return cone_hits(o, d, 1.0, 1.0, p[i, 0] != 0.0)
    if F_CONE and kind == K_CONE:
        return cone_hits(o, d, p[i, 0], p[i, 1], p[i, 2] != 0.0)
    if F_DISC and kind == K_DISC:
        return disc_hits(o, d, p[i, 0], p[i, 1])
    if F_TORUS and kind == K_TORUS:
        return torus_hits(o, d, p[i, 0], p[i, 1])
    if (F_TRIANGLE and kind == K_TRIANGLE) or (F_SMOOTH and kind == K_SMOOTH):
        return triangle_hits(o, d, (p[i, 0], p[i, 1], p[i, 2]), (p[i, 3], p[i, 4], p[i, 5]),
                             (p[i, 6], p[i, 7], p[i, 8]))
    return 0, INF, INF, INF, INF


@internal
def prim_inside(S, i, P):
    """Is the world point P inside primitive i (before its inverse flag)?"""
    kind = S.prim_i[i, I_KIND]
    p = S.prim_f
    x = xform_point(S.prim_f, i, X_OFW, P) if (F_TRANSFORM and S.prim_i[i, I_HASX]) else P
    if F_SPHERE and kind == K_SPHERE:
        return sphere_inside(x, (p[i, 0], p[i, 1], p[i, 2]), p[i, 3])
    if F_PLANE and kind == K_PLANE:
        return plane_inside(x, (p[i, 0], p[i, 1], p[i, 2]), p[i, 3])
    if F_BOX and kind == K_BOX:
        return box_inside(x, (p[i, 0], p[i, 1], p[i, 2]), (p[i, 3], p[i, 4], p[i, 5]))
    if F_CYLINDER and kind == K_CYLINDER:
        return cone_inside(x, 1.0, 1.0)
    if F_CONE and kind == K_CONE:
        return cone_inside(x, p[i, 0], p[i, 1])
    if F_DISC and kind == K_DISC:
        return x[2] < 0.0
    if F_TORUS and kind == K_TORUS:
        return torus_inside(x, p[i, 0], p[i, 1])
    return False


@internal(inline='always')
def sphere_project(c, r, x):
    """x moved radially onto the sphere (c, r) and the unit outward normal there (docs/robustness.md
    1: hit points re-projected onto the surface); (x, zero) at the centre itself."""
    q = sub(x, c)
    lq = math.sqrt(dot(q, q))
    if lq > 0.0:
        k = 1.0 / lq
        n = (q[0] * k, q[1] * k, q[2] * k)
        return madd(c, n, r), n
    return x, (0.0, 0.0, 0.0)


# hit_point, prim_normals, hit_frame, offset_origin and push are inlined wrappers around plain
# functions of the one or two arrays they read: the bodies compile once and a call passes a
# few words, where inlining each body at every site cost compile time (and ran no faster).
# (np.int64(...) turns literal constants into plain integers: Numba compiles a callee once per
# literal value it is called with.)
@internal
def surface_normals(pf, pi, i, P):
    """(geometric, shading) unit outward normals of primitive i at world point P."""
    kind = pi[i, I_KIND]
    p = pf
    x = xform_point(pf, i, X_OFW, P) if (F_TRANSFORM and pi[i, I_HASX]) else P
    n = (0.0, 0.0, 1.0)
    if F_SPHERE and kind == K_SPHERE:
        n = sphere_normal(x, (p[i, 0], p[i, 1], p[i, 2]))
    elif F_PLANE and kind == K_PLANE:
        n = (p[i, 0], p[i, 1], p[i, 2])
    elif F_BOX and kind == K_BOX:
        n = box_normal(x, (p[i, 0], p[i, 1], p[i, 2]), (p[i, 3], p[i, 4], p[i, 5]))
    elif F_CYLINDER and kind == K_CYLINDER:
        n = cone_normal(x, 1.0, 1.0, p[i, 0] != 0.0)
    elif F_CONE and kind == K_CONE:
        n = cone_normal(x, p[i, 0], p[i, 1], p[i, 2] != 0.0)
    elif F_TORUS and kind == K_TORUS:
        n = torus_normal(x, p[i, 0])
    elif (F_TRIANGLE and kind == K_TRIANGLE) or (F_SMOOTH and kind == K_SMOOTH):
        a, b, c = (p[i, 0], p[i, 1], p[i, 2]), (p[i, 3], p[i, 4], p[i, 5]), (p[i, 6], p[i, 7],
                                                                             p[i, 8])
        n = triangle_normal(a, b, c)
        if F_SMOOTH and kind == K_SMOOTH:
            u, v, w = barycentric(x, a, b, c)
            ns = (u * p[i, 9] + v * p[i, 12] + w * p[i, 15],
                  u * p[i, 10] + v * p[i, 13] + w * p[i, 16],
                  u * p[i, 11] + v * p[i, 14] + w * p[i, 17])
            return normalize(n), normalize(ns)
    if F_TRANSFORM and pi[i, I_HASX]:
        n = xform_normal(pf, i, X_OFW, n)
    n = normalize(n)
    return n, n


@internal(inline='always')
def prim_normals(S, i, P):
    return surface_normals(S.prim_f, S.prim_i, np.int64(i), P)


@internal
def surface_frame(pf, pi, i, o, d, t):
    """(P, geometric normal, shading normal) where the world ray (o, d) hits primitive i at t,
    normals unit and outward. On spheres P is re-projected onto the surface (docs/robustness.md 1)
    by the same square root that normalises the normal."""
    P = madd(o, d, t)
    kind = pi[i, I_KIND]
    if F_SPHERE and kind == K_SPHERE:
        x = xform_point(pf, i, X_OFW, P) if (F_TRANSFORM and pi[i, I_HASX]) else P
        x, n = sphere_project((pf[i, 0], pf[i, 1], pf[i, 2]), pf[i, 3], x)
        if not (F_TRANSFORM and pi[i, I_HASX]):
            return x, n, n
        n = normalize(xform_normal(pf, i, X_OFW, n))
        return xform_point(pf, i, X_WFO, x), n, n
    if F_PLANE and kind == K_PLANE and not (F_TRANSFORM and pi[i, I_HASX]):
        n = (pf[i, 0], pf[i, 1], pf[i, 2])  # unit already (pack)
        return P, n, n
    ng, ns = surface_normals(pf, pi, i, P)
    return P, ng, ns


@internal(inline='always')
def hit_frame(S, i, o, d, t):
    return surface_frame(S.prim_f, S.prim_i, np.int64(i), o, d, t)


@internal(inline='always')
def hit_point(S, i, o, d, t):
    """The hit point alone (surface_frame's: on spheres the same square root serves both)."""
    return hit_frame(S, i, o, d, t)[0]


@internal
def offset_point(pf, pi, i, P, ng, toward):
    """P moved off the surface along the geometric normal, to the side `toward` points to,
    by an amount relative to the coordinates of P and of the primitive (docs/robustness.md 1):
    no fixed epsilon."""
    rel = TORUS_OFFSET_REL if (F_TORUS and pi[i, I_KIND] == K_TORUS) else OFFSET_REL
    eps = rel * (1.0 + max(max_abs(P), pf[i, X_SCALE]))
    if dot(ng, toward) < 0.0:
        eps = -eps
    return madd(P, ng, eps)


@internal(inline='always')
def leaving(S, prim, ng, v):
    return leaving_prim(S.prim_i, np.int64(prim), ng, v)


@internal
def leaving_prim(pi, prim, ng, v):
    """prim, where a ray leaving it along v cannot meet it again (any plane; a sphere left
    outward, being convex), else -1: the direct-item loops skip it for that ray."""
    kind = pi[prim, I_KIND]
    if (F_PLANE and kind == K_PLANE) or (F_SPHERE and kind == K_SPHERE and dot(ng, v) > 0.0):
        return prim
    return -1


@internal(inline='always')
def offset_origin(S, i, P, ng, toward):
    return offset_point(S.prim_f, S.prim_i, np.int64(i), P, ng, toward)


# ====================================================================================== CSG
@internal
def node_inside(S, k, P, val):
    """Inside test of the CSG subtree at node k (with inverse flags), bottom-up over its
    pre-order range; `val` is scratch indexed by node."""
    for j in range(S.node_i[k, 3] - 1, k - 1, -1):
        op = S.node_i[j, 0]
        if op == OP_LEAF:
            v = prim_inside(S, S.node_i[j, 4], P)
        else:
            c = j + 1
            first = True
            v = op == OP_INTERSECTION
            while c < S.node_i[j, 3]:
                cv = val[c]
                if op == OP_INTERSECTION:
                    v = v and cv
                elif op == OP_DIFFERENCE:
                    v = cv if first else (v and not cv)
                else:
                    v = v or cv
                first = False
                c = S.node_i[c, 3]
        if S.node_i[j, 1] & FLAG_INVERSE:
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
    if S.node_i[child, 1] & FLAG_INVERSE:
        s = -s
    while child != root:
        node = S.node_i[child, 2]
        op = S.node_i[node, 0]
        if op == OP_MERGE:
            q = madd(P, d, -s * probe)  # just outside this operand: nobody else may be there
            k = node + 1
            while k < S.node_i[node, 3]:
                if k != child and node_inside(S, k, q, val):
                    return False
                k = S.node_i[k, 3]
        elif op == OP_INTERSECTION or op == OP_DIFFERENCE:
            if op == OP_DIFFERENCE and child != node + 1:
                s = -s  # a subtracted operand bounds the result with its outside
            q = madd(P, d, s * probe)
            k = node + 1
            while k < S.node_i[node, 3]:
                if k != child:
                    inside = node_inside(S, k, q, val)
                    if op == OP_DIFFERENCE and k != node + 1:
                        inside = not inside
                    if not inside:
                        return False
                k = S.node_i[k, 3]
        if S.node_i[node, 1] & FLAG_INVERSE:
            s = -s
        child = node
    return True


@internal
def csg_hits(S, root, o, d, tmin, tmax, W, cnt):
    """Every operand hit of the CSG tree at `root` in (tmin, tmax), sorted: counts into
    W's scratch (hit_t, hit_p)."""
    hit_t, hit_p = W[2], W[3]
    nh = 0
    for j in range(root, S.node_i[root, 3]):
        prim = S.node_i[j, 4]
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
        if csg_keep(S, root, W[3][k], o, d, W[2][k], W[4]):
            return W[2][k], W[3][k]
    return INF, -1


# ============================================================================= closest hit
@internal
def item_hit(S, it, o, d, tmin, tmax, W, cnt):
    """Nearest hit of top-level item `it` in (tmin, tmax): (t, prim) or (inf, -1)."""
    idx = S.item_i[it, 1]
    if F_CSG and S.item_i[it, 0] == 1:
        return csg_closest(S, idx, o, d, tmin, tmax, W, cnt)
    n, t0, t1, t2, t3 = prim_hits(S, idx, o, d)
    kind = S.prim_i[idx, I_KIND]
    cnt[C_TESTS + kind] += 1
    for t in (t0, t1, t2, t3):
        if tmin < t < tmax:
            cnt[C_HITS + kind] += 1
            return t, idx
    return INF, -1


@internal(inline='always')
def direct_sphere(df, u, o, d, cnt):
    """The two roots of direct sphere u (`direct_f` row: centre, radius), counted."""
    n, t0, t1, t2, t3 = sphere_hits(o, d, (df[u, 0], df[u, 1], df[u, 2]), df[u, 3])
    cnt[C_TESTS + K_SPHERE] += 1
    return t0, t1


@internal(inline='always')
def direct_plane(df, u, o, d, cnt):
    """The root of direct plane u (`direct_f` row: unit normal, offset), counted."""
    n, t0, t1, t2, t3 = plane_hits(o, d, (df[u, 0], df[u, 1], df[u, 2]), df[u, 3])
    cnt[C_TESTS + K_PLANE] += 1
    return t0


@internal(inline='always')
def direct_closest(df, di, dn, o, d, tmin, tmax, skip, origin, cnt):
    """`closest_hit` over the direct spheres and planes (pack's direct_f, direct_i,
    direct_n): one loop per kind, so the test is known in each (a dispatch per item cost
    15 % of the classic scene's time)."""
    best_t, best_p = tmax, np.int64(-1)
    ns, npl = dn[0], dn[1]
    if F_SPHERE:
        for u in range(ns):
            if (F_NO_SHADOW and (di[u, 1] & skip)) or di[u, 0] == origin:
                continue
            t0, t1 = direct_sphere(df, u, o, d, cnt)
            if tmin < t0 < best_t:
                cnt[C_HITS + K_SPHERE] += 1
                best_t, best_p = t0, di[u, 0]
            elif tmin < t1 < best_t:
                cnt[C_HITS + K_SPHERE] += 1
                best_t, best_p = t1, di[u, 0]
    if F_PLANE:
        for u in range(ns, ns + npl):
            if (F_NO_SHADOW and (di[u, 1] & skip)) or di[u, 0] == origin:
                continue
            t0 = direct_plane(df, u, o, d, cnt)
            if tmin < t0 < best_t:
                cnt[C_HITS + K_PLANE] += 1
                best_t, best_p = t0, di[u, 0]
    return best_t, best_p


@internal(inline='always')
def closest_hit(S, o, d, tmin, tmax, skip, origin, W, cnt):
    """Nearest hit along the ray in (tmin, tmax): (t, prim), prim -1 on a miss. Items with
    any of the flags `skip` are ignored (shadow rays skip `no_shadow` objects), and so is the
    direct primitive `origin` the ray leaves and cannot meet again (`leaving`; -1 for none).
    Inlined (see `trace`)."""
    best_t, best_p = direct_closest(S.direct_f, S.direct_i, S.direct_n, o, d, np.float64(tmin),
                                    np.float64(tmax), np.int64(skip), np.int64(origin), cnt)
    for u in range(S.unbounded.shape[0] if F_GENERIC else 0):
        it = S.unbounded[u]
        if F_NO_SHADOW and (S.item_i[it, 2] & skip):
            continue
        t, p = item_hit(S, it, o, d, tmin, best_t, W, cnt)
        if p >= 0:
            best_t, best_p = t, p
    if not F_BVH or S.bvh_i.shape[0] == 0:
        return best_t, best_p
    inv = (1.0 / d[0], 1.0 / d[1], 1.0 / d[2])
    stack = W[5]
    sp = 0
    node = 0
    while True:
        cnt[C_BVH_NODES] += 1
        hit, tn = node_slab(o, d, inv, S.bvh_f, node, best_t)
        if hit:
            n = S.bvh_i[node, 1]
            if n == 0:
                # Visit the near child first: the sign of 1/d (not d) handles -0.0.
                if inv[S.bvh_i[node, 2]] < 0.0:
                    near, far = S.bvh_i[node, 0], node + 1
                else:
                    near, far = node + 1, S.bvh_i[node, 0]
                if sp < stack.shape[0]:
                    stack[sp] = far
                    sp += 1
                node = near
                continue
            a = S.bvh_i[node, 0]
            for k in range(a, a + n):
                it = S.bvh_items[k]
                if F_NO_SHADOW and (S.item_i[it, 2] & skip):
                    continue
                t, p = item_hit(S, it, o, d, tmin, best_t, W, cnt)
                if p >= 0:
                    best_t, best_p = t, p
        if sp == 0:
            break
        sp -= 1
        node = stack[sp]
    return best_t, best_p


# ================================================================================ pigments
@internal
def fmod(x, y):
    """C's fmod (the result has the sign of x); Numba has no math.fmod."""
    return x - y * math.trunc(x / y)


@internal
def texel(S, tex, x, y):
    off, w = S.tex_info[tex, 0], S.tex_info[tex, 1]
    k = off + (y * w + x) * 4
    a = S.tex_data[k + 3]
    return (float(S.tex_data[k]), float(S.tex_data[k + 1]), float(S.tex_data[k + 2]), 0.0,
            1.0 - float(a))


@internal
def image_color(S, tex, flags, q):
    """Planar image map onto the unit square of x-y, top row at y = 1, repeating unless
    `once` (then clear outside)."""
    u, v = q[0], q[1]
    if (flags & 2) and not (0.0 <= u < 1.0 and 0.0 <= v < 1.0):
        return (1.0, 1.0, 1.0, 0.0, 1.0)
    w, h = S.tex_info[tex, 1], S.tex_info[tex, 2]
    u -= math.floor(u)
    v -= math.floor(v)
    if not (flags & 1):
        x = min(int(u * w + CHECKER_BIAS), w - 1)
        y = min(int((1.0 - v) * h + CHECKER_BIAS), h - 1)
        return texel(S, tex, x, y)
    fx, fy = u * w - 0.5, (1.0 - v) * h - 0.5
    x0, y0 = math.floor(fx), math.floor(fy)
    ax, ay = fx - x0, fy - y0
    if flags & 2:  # once: POV-Ray takes the edge texel instead of wrapping around
        xa, xb = min(max(int(x0), 0), w - 1), min(max(int(x0 + 1), 0), w - 1)
        ya, yb = min(max(int(y0), 0), h - 1), min(max(int(y0 + 1), 0), h - 1)
    else:
        xa, xb = int(x0) % w, int(x0 + 1) % w
        ya, yb = int(y0) % h, int(y0 + 1) % h
    c00, c10 = texel(S, tex, xa, ya), texel(S, tex, xb, ya)
    c01, c11 = texel(S, tex, xa, yb), texel(S, tex, xb, yb)
    return ((1 - ay) * ((1 - ax) * c00[0] + ax * c10[0]) + ay * ((1 - ax) * c01[0] + ax * c11[0]),
            (1 - ay) * ((1 - ax) * c00[1] + ax * c10[1]) + ay * ((1 - ax) * c01[1] + ax * c11[1]),
            (1 - ay) * ((1 - ax) * c00[2] + ax * c10[2]) + ay * ((1 - ax) * c01[2] + ax * c11[2]),
            0.0,
            (1 - ay) * ((1 - ax) * c00[4] + ax * c10[4]) + ay * ((1 - ax) * c01[4] + ax * c11[4]))


@internal
def gradient_color(S, node, q):
    g = S.pig_f
    r = q[0] * g[node, PG_DIR] + q[1] * g[node, PG_DIR + 1] + q[2] * g[node, PG_DIR + 2]
    if r > 1.0:
        r = fmod(r, 1.0)
    r = fmod(r, GRADIENT_WRAP)
    if r < 0.0:
        r -= math.floor(r)
    a, n = S.pig_i[node, 1], S.pig_i[node, 2]
    m = S.cmap
    if r <= m[a, 0]:
        k = a
    elif r >= m[a + n - 1, 0]:
        k = a + n - 1
    else:
        k = a + 1
        while m[k, 0] < r:
            k += 1
        span = m[k, 0] - m[k - 1, 0]
        f = (r - m[k - 1, 0]) / span if span > 0.0 else 0.0
        a0, a1 = k - 1, k  # all five channels interpolate linearly (Search_Blend_Map)
        return (m[a0, 1] + f * (m[a1, 1] - m[a0, 1]), m[a0, 2] + f * (m[a1, 2] - m[a0, 2]),
                m[a0, 3] + f * (m[a1, 3] - m[a0, 3]), m[a0, 4] + f * (m[a1, 4] - m[a0, 4]),
                m[a0, 5] + f * (m[a1, 5] - m[a0, 5]))
    return (m[k, 1], m[k, 2], m[k, 3], m[k, 4], m[k, 5])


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


# ================================================================================= shadows
@internal
def interior_index(ilist, n, obj):
    for k in range(n):
        if ilist[k] == obj:
            return k
    return -1


@internal
def pattern_crossing(S, prim, o, d, t):
    """`crossing_filter` of a patterned pigment: a real call (it is rare, and inlining the
    pigment code at every crossing site doubled compile time)."""
    return transmitted(pigment_at(S, prim, hit_point(S, prim, o, d, t)))


@internal(inline='always')
def crossing_filter(S, prim, o, d, t):
    """`pig * filter + transmit` where a shadow ray crosses primitive prim at t; 0 where prim
    is opaque."""
    mat = S.prim_i[prim, I_MAT]
    if not F_TRANSPARENCY or S.mat_f[mat, M_OPAQUE] != 0.0:
        return (0.0, 0.0, 0.0)
    node = int(S.mat_f[mat, M_PIGMENT])
    if S.pig_i[node, 0] == P_SOLID:  # the same everywhere: no need for the point
        c = S.pig_f
        return transmitted((c[node, 0], c[node, 1], c[node, 2], c[node, 3], c[node, 4]))
    return pattern_crossing(S, np.int64(prim), o, d, np.float64(t))


@internal(inline='always')
def item_filter(S, it, o, d, tmax, W, cnt):
    """The product of `crossing_filter` over every surface of top-level item `it` on the
    segment (0, tmax) (the kept hits of a CSG item); 0 as soon as one is opaque."""
    f = (1.0, 1.0, 1.0)
    idx = S.item_i[it, 1]
    if F_CSG and S.item_i[it, 0] == 1:
        nh = csg_hits(S, idx, o, d, 0.0, tmax, W, cnt)
        for k in range(nh):
            prim, t = W[3][k], W[2][k]
            if csg_keep(S, idx, prim, o, d, t, W[4]):
                f = hadamard(f, crossing_filter(S, prim, o, d, t))
                if max3(f) <= 0.0:
                    return (0.0, 0.0, 0.0)
        return f
    n, t0, t1, t2, t3 = prim_hits(S, idx, o, d)
    kind = S.prim_i[idx, I_KIND]
    cnt[C_TESTS + kind] += 1
    hit = False
    for t in (t0, t1, t2, t3):
        if 0.0 < t < tmax:
            hit = True
            f = hadamard(f, crossing_filter(S, idx, o, d, t))
            if max3(f) <= 0.0:
                break
    if hit:
        cnt[C_HITS + kind] += 1
    return f


@internal(inline='always')
def direct_filter(S, o, d, tmax, skip, origin, cnt):
    """`shadow_pass` over the direct spheres and planes (see `direct_closest`)."""
    f = (1.0, 1.0, 1.0)
    df, di = S.direct_f, S.direct_i
    ns, npl = S.direct_n[0], S.direct_n[1]
    for u in range(ns + npl):
        if (F_NO_SHADOW and (di[u, 1] & skip)) or di[u, 0] == origin:
            continue
        if F_SPHERE and u < ns:
            t0, t1 = direct_sphere(df, u, o, d, cnt)
            kind = K_SPHERE
        else:
            t0, t1 = direct_plane(df, u, o, d, cnt), INF
            kind = K_PLANE
        hit = False
        for t in (t0, t1):
            if 0.0 < t < tmax:
                hit = True
                f = hadamard(f, crossing_filter(S, di[u, 0], o, d, t))
        if hit:
            cnt[C_HITS + kind] += 1
            if max3(f) <= 0.0:
                return (0.0, 0.0, 0.0)
    return f


@internal(inline='always')
def shadow_pass(S, o, d, tmax, skip, origin, W, cnt):
    """Light fraction along the segment (0, tmax) in one traversal, without order: the
    product of every crossing's filter, 0 at the first opaque one. Right when no interior
    fade is involved (the product does not depend on order then). The direct items come
    first (`origin` as in `closest_hit`), then the unbounded ones as a pseudo-leaf, so
    `item_filter` is reached from one site."""
    f = direct_filter(S, o, d, tmax, skip, origin, cnt)
    if max3(f) <= 0.0 or not (F_GENERIC or F_BVH):
        return f
    inv = (0.0, 0.0, 0.0)  # 1/d, once the BVH is reached (three divisions)
    stack = W[5]
    sp = 0
    node = 0
    bvh = False  # False while visiting the unbounded items
    a, n = 0, S.unbounded.shape[0]
    while True:
        if bvh:
            cnt[C_BVH_NODES] += 1
            hit, tn = node_slab(o, d, inv, S.bvh_f, node, tmax)
            n = 0
            if hit:
                if S.bvh_i[node, 1] == 0:
                    if sp < stack.shape[0]:
                        stack[sp] = S.bvh_i[node, 0]
                        sp += 1
                    node = node + 1
                    continue
                a, n = S.bvh_i[node, 0], S.bvh_i[node, 1]
        for k in range(a, a + n):
            it = S.bvh_items[k] if bvh else S.unbounded[k]
            if F_NO_SHADOW and (S.item_i[it, 2] & skip):
                continue
            f = hadamard(f, item_filter(S, it, o, d, tmax, W, cnt))
            if max3(f) <= 0.0:
                return (0.0, 0.0, 0.0)
        if not bvh:
            if not F_BVH or S.bvh_i.shape[0] == 0:
                return f
            bvh = True
            inv = (1.0 / d[0], 1.0 / d[1], 1.0 / d[2])
            continue
        if sp == 0:
            return f
        sp -= 1
        node = stack[sp]


@internal(inline='always')
def shadow_filter(S, prim0, P, ng, L, dist, ilist0, nint0, W, cnt):
    """Light fraction reaching P from distance `dist` along L: 0 behind any opaque occluder,
    else the product of `pig * filter + transmit` at every surface crossed (no refraction).
    In one unordered pass unless an interior fade needs the crossings in order."""
    o = offset_origin(S, prim0, P, ng, L)
    remaining = dist - S.settings[S_SHADOW_TOL]
    if not F_INTERIOR_FADE or S.settings[S_ORDERED_SHADOWS] == 0.0:
        cnt[C_SHADOW] += 1
        return shadow_pass(S, o, L, remaining, int(S.settings[S_SKIP_SHADOW]),
                           leaving(S, prim0, ng, L), W, cnt)
    f = (1.0, 1.0, 1.0)
    ilist = W[6]
    nint = nint0
    if F_INTERIOR_FADE:
        for k in range(nint0):
            ilist[k] = ilist0[k]
    for _ in range(SHADOW_CROSSINGS):
        cnt[C_SHADOW] += 1
        t, prim = closest_hit(S, o, L, 0.0, remaining, int(S.settings[S_SKIP_SHADOW]), -1, W,
                              cnt)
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
def area_shadow(S, l, prim, P, ng, ilist, nint, W, cnt):
    """POV-Ray's area light: the shadow fraction over its n1 x n2 samples with its recursive
    averaging weights (precomputed in pack); jitter from a hash of the seed, the sample and
    the shading point, so it is the same on every run and with any thread count."""
    lf = S.light_f
    n1, n2 = S.light_i[l, LI_SIZE1], S.light_i[l, LI_SIZE2]
    base = S.light_i[l, LI_WEIGHTS]
    c = (lf[l, LF_POS], lf[l, LF_POS + 1], lf[l, LF_POS + 2])
    a1 = (lf[l, LF_AXIS1], lf[l, LF_AXIS1 + 1], lf[l, LF_AXIS1 + 2])
    a2 = (lf[l, LF_AXIS2], lf[l, LF_AXIS2 + 1], lf[l, LF_AXIS2 + 2])
    total = (0.0, 0.0, 0.0)
    hp = (int(P[0] * 1e9) ^ (int(P[1] * 1e9) << 1)) ^ (int(P[2] * 1e9) << 2) \
        if F_JITTER and S.light_i[l, LI_JITTER] else 0
    for u in range(n1):
        for v in range(n2):
            w = S.area_w[base + u * n2 + v]
            if w == 0.0:
                continue
            fu, fv = float(u), float(v)
            if F_JITTER and S.light_i[l, LI_JITTER]:
                fu += hash_uniform(S.light_i[l, LI_SEED], hp, u * 65536 + v, l) - 0.5
                fv += hash_uniform(S.light_i[l, LI_SEED] + 1, hp, u * 65536 + v, l) - 0.5
            q = c
            if n1 > 1:
                q = madd(q, a1, fu / (n1 - 1) - 0.5)
            if n2 > 1:
                q = madd(q, a2, fv / (n2 - 1) - 0.5)
            to = sub(q, P)
            dist = math.sqrt(dot(to, to))
            f = shadow_filter(S, prim, P, ng, mul(to, 1.0 / dist), dist, ilist, nint, W, cnt)
            total = madd(total, f, w)
    return total


# ================================================================================= shading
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


@internal(inline='always')
def shade_local(S, prim, P, ng, N, V, pig, ilist, nint, W, cnt):
    """Ambient, emission and every light's diffuse and highlights at P (docs/pov-semantics.md 3.3):
    highlights are not multiplied by the pigment (unless metallic) nor by opacity, and a
    light with N.L < 1e-10 adds nothing at all."""
    m = S.mat_f
    mat = S.prim_i[prim, I_MAT]
    rgb = (pig[0], pig[1], pig[2])
    opacity = 1.0 - pig[3] - pig[4]
    st = S.settings
    amb = (m[mat, M_AMBIENT] * st[S_AMBIENT_LIGHT], m[mat, M_AMBIENT + 1] * st[S_AMBIENT_LIGHT + 1],
           m[mat, M_AMBIENT + 2] * st[S_AMBIENT_LIGHT + 2])
    if F_EMISSION:
        amb = add(amb, (m[mat, M_EMISSION], m[mat, M_EMISSION + 1], m[mat, M_EMISSION + 2]))
    C = mul(hadamard(rgb, amb), opacity)
    diffuse = m[mat, M_DIFFUSE]
    for l in range(S.light_i.shape[0]):
        L, dist, Lc = light_ray(S.light_f, S.light_i, np.int64(l), P)
        if max3(Lc) <= 0.0:
            continue
        cos_l = dot(N, L)
        if cos_l < EPSILON:
            continue
        shadowless = F_SHADOWLESS and S.light_f[l, LF_SHADOWLESS] != 0.0
        if not shadowless and dist > 0.0:
            if F_AREA and S.light_i[l, LI_KIND] == L_AREA:
                Lc = hadamard(Lc, area_shadow(S, l, prim, P, ng, ilist, nint, W, cnt))
            else:
                Lc = hadamard(Lc, shadow_filter(S, prim, P, ng, L, dist, ilist, nint, W, cnt))
            if max3(Lc) <= 0.0:
                continue
        # Diffuse, with brilliance.
        intensity = power(cos_l, m[mat, M_BRILLIANCE]) if F_BRILLIANCE else cos_l
        C = add(C, mul(hadamard(rgb, Lc), intensity * diffuse * opacity))
        if shadowless:
            continue  # fill lights give no highlights
        tint = (1.0, 1.0, 1.0)
        if F_METALLIC and m[mat, M_METALLIC] > 0.0:
            k = m[mat, M_METALLIC] * (1.0 - metallic_fresnel(cos_l))
            tint = (1.0 + k * (rgb[0] - 1.0), 1.0 + k * (rgb[1] - 1.0), 1.0 + k * (rgb[2] - 1.0))
        # Phong: the mirrored view ray against L.
        if F_PHONG and m[mat, M_PHONG] > 0.0:
            c = dot(reflect(V, N), L)
            size = m[mat, M_PHONG_SIZE]
            if c > 0.0 and not (size >= 60.0 and c <= 0.0008):
                C = add(C, mul(hadamard(Lc, tint), m[mat, M_PHONG] * power(c, size)))
        # Blinn specular: the half vector, exponent 1/roughness.
        if F_SPECULAR and m[mat, M_SPECULAR] > 0.0:
            h = mul(sub(L, V), 0.5)
            lh = math.sqrt(dot(h, h))
            if lh > 0.0:
                c = dot(h, N) / lh
                if c > 0.0:
                    s = m[mat, M_SPECULAR] * power(c, m[mat, M_SPEC_EXP])
                    C = add(C, mul(hadamard(Lc, tint), s))
    return C


@internal
def relative_ior_fresnel(iors, obj, ilist, nint):
    """n_t / n_i for `fresnel`, with POV-Ray's ComputeRelativeIOR quirk
    (docs/pov-semantics.md 4.6)."""
    ior = iors[obj]
    if interior_index(ilist, nint, obj) < 0:
        return ior / (iors[ilist[nint - 1]] if nint > 0 else 1.0)
    return (iors[ilist[nint - 1]] if nint > 1 else 1.0) / ior


@internal(inline='always')
def reflectivity(m, iors, mat, cos_i, obj, ilist, nint):
    """(reflectivity colour, reflected-ray weight factor) of docs/pov-semantics.md 3.4, from
    the materials `m` and the interiors' iors."""
    rmin = (m[mat, M_REFL_MIN], m[mat, M_REFL_MIN + 1], m[mat, M_REFL_MIN + 2])
    rmax = (m[mat, M_REFL_MAX], m[mat, M_REFL_MAX + 1], m[mat, M_REFL_MAX + 2])
    if F_FRESNEL and m[mat, M_FRESNEL] != 0.0:
        F = fr_dielectric(cos_i, relative_ior_fresnel(iors, obj, ilist, nint))
        r = madd(mul(rmin, 1.0 - F), rmax, F)
        return r, max3(r)
    falloff = m[mat, M_FALLOFF]
    frac = power(1.0 - cos_i, falloff)
    r = madd(mul(rmin, 1.0 - frac), rmax, frac)
    return r, max(max3(rmax), max3(rmin))


# ============================================================================ the ray stack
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
    return push_ray(W[0], W[1], np.int64(sp), o, d, w, np.float64(wscalar), np.int64(level),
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
    fs, is_ = W[0], W[1]
    cur = W[7]
    nxt = W[8]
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
                              int(S.settings[S_SKIP_CAMERA]), origin, W, cnt)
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


# ========================================================================== camera, pixels
@internal(inline='always')
def camera_ray(S, sx, sy):
    return camera_ray_at(S.cam, S.settings, np.float64(sx), np.float64(sy))


@internal
def camera_ray_at(c, st, sx, sy):
    """POV-Ray's camera ray (camera `c`, settings `st`) through continuous pixel position
    (sx, sy); the centre of pixel (i, j) is (i + 0.5, j + 0.5), row 0 at the top
    (docs/pov-semantics.md 1.4)."""
    x0 = sx / st[S_WIDTH] - 0.5
    y0 = 0.5 - sy / st[S_HEIGHT]
    loc = (c[CAM_LOCATION], c[CAM_LOCATION + 1], c[CAM_LOCATION + 2])
    dr = (c[CAM_DIRECTION], c[CAM_DIRECTION + 1], c[CAM_DIRECTION + 2])
    rt = (c[CAM_RIGHT], c[CAM_RIGHT + 1], c[CAM_RIGHT + 2])
    up = (c[CAM_UP], c[CAM_UP + 1], c[CAM_UP + 2])
    if c[CAM_ORTHO] != 0.0:
        return madd(madd(loc, rt, x0), up, y0), normalize(dr)
    return loc, normalize(madd(madd(dr, rt, x0), up, y0))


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


@internal(inline='always')
def sample(S, sx, sy, W, cnt, id_only):
    """One camera sample: (r, g, b, alpha, id); NaN or inf never leaves (counted). With
    `id_only`, just the id (and coverage) of the first hit, not counted as a sample."""
    o, d = camera_ray(S, sx, sy)
    if not id_only:
        cnt[C_SAMPLES] += 1
    r, g, b, a, oid = trace(S, o, d, W, cnt, id_only)
    if not (math.isfinite(r) and math.isfinite(g) and math.isfinite(b)):
        cnt[C_NAN] += 1
        r, g, b = 0.0, 0.0, 0.0
    return r, g, b, a, oid


@internal
def sample_call(S, sx, sy, W, cnt, id_only):
    """`sample` as a called function, for the adaptive passes (one copy of `trace` there)."""
    return sample(S, sx, sy, W, cnt, id_only)


@internal
def aa_needed(centre, i, j, threshold):
    """Method 1's test: does pixel (i, j)'s centre sample differ from a 4-neighbour's by
    >= threshold?"""
    height, width = centre.shape[0], centre.shape[1]
    if threshold <= 0.0:
        return True
    c0, c1, c2 = centre[j, i, 0], centre[j, i, 1], centre[j, i, 2]
    for di, dj in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        x, y = i + di, j + dj
        if 0 <= x < width and 0 <= y < height:
            if aa_distance(c0, c1, c2, centre[y, x, 0], centre[y, x, 1],
                           centre[y, x, 2]) >= threshold:
                return True
    return False


@internal(inline='always')
def render_row(S, j, n, pov, refine, threshold, W, centre, rgb, alpha, ids, cnt):
    """Row j, every sample through one call site of `sample` (so `trace` is inlined once).

    Sample 0 is the pixel centre, samples 1 .. n*n the n x n grid at sub-pixel centres.
    n = 1: the centre only. Grid (not `pov`): the grid, box-averaged; the centre ray only
    finds the id. `pov`: POV-Ray's method 1, (centre + grid) / (n*n + 1). `refine`: method 1's
    second pass: pixels that `aa_needed` on the centre image `centre` get the grid added.
    For odd n the middle grid sample is the pixel centre itself, the same ray as sample 0:
    its result is reused (method 1) or gives the id (grid), not traced twice."""
    grid = n * n if n > 1 else 0
    sub = W[9]  # the grid's sub-pixel offsets (u + 0.5) / n, divided once in make_work
    k = 1.0 / (grid + 1) if (pov or refine or n == 1) else 1.0 / grid
    mid = 1 + (n // 2) * (n + 1) if (n > 1 and n % 2 == 1) else -1
    # The loop compares sample numbers, not flags: branches on loop-invariant flags let LLVM
    # unswitch the loop, duplicating the inlined trace (about a second more to compile).
    reuse = mid if (pov or refine) else -1  # the sample that repeats the centre's result
    id_ray = 0 if (n > 1 and not pov) else -1  # the sample traced for its id only
    start = 1 if (n > 1 and not pov and mid > 0) else 0  # box grid: mid gives the id
    for i in range(rgb.shape[1]):
        r, g, b, a, oid = 0.0, 0.0, 0.0, 0.0, -1
        c = (0.0, 0.0, 0.0, 0.0)  # the centre sample, once known
        first = start
        if refine:
            if not aa_needed(centre, i, j, threshold):
                continue
            c = (centre[j, i, 0], centre[j, i, 1], centre[j, i, 2], alpha[j, i])
            r, g, b, a = c
            first = 1
        u, v = 0, -1  # grid cell of sample s >= 1: (s - 1) // n, (s - 1) % n
        for s in range(first, grid + 1):
            if s > 0:
                v += 1
                if v == n:
                    u, v = u + 1, 0
            if s == reuse:
                r2, g2, b2, a2 = c
            else:
                if s == 0:
                    sx, sy = i + 0.5, j + 0.5
                else:
                    sx, sy = i + sub[u], j + sub[v]
                id_only = s == id_ray
                r2, g2, b2, a2, id2 = sample(S, sx, sy, W, cnt, id_only)
                if s == 0 or s == mid:
                    oid = id2
                if s == 0:
                    c = (r2, g2, b2, a2)
                    if id_only:
                        continue
            r += r2
            g += g2
            b += b2
            a += a2
        rgb[j, i, 0], rgb[j, i, 1], rgb[j, i, 2] = r * k, g * k, b * k
        alpha[j, i] = a * k
        if not refine:
            ids[j, i] = oid


@jit
def render_rows(S, row0, row1, n, pov, refine, threshold, W, centre, rgb, alpha, ids,
                counters):
    """Rows [row0, row1) (see render_row) with the scratch W of make_work; counters has one
    row per image row. Serial and nogil: `render` runs several calls at once, one per thread
    (see render._rows), each thread with its own W."""
    for jj in range(row1 - row0):
        render_row(S, row0 + jj, n, pov, refine, threshold, W, centre, rgb, alpha, ids,
                   counters[jj])


@internal
def aa_distance(a0, a1, a2, b0, b1, b2):
    """POV-Ray's colour distance for anti-aliasing: sum of channel differences in gamma 2.5."""
    g = 1.0 / AA_GAMMA
    return (abs(max(a0, 0.0) ** g - max(b0, 0.0) ** g) + abs(max(a1, 0.0) ** g - max(b1, 0.0) ** g)
            + abs(max(a2, 0.0) ** g - max(b2, 0.0) ** g))


@internal
def corner_row(S, j, W, corners, cnt):
    """Adaptive pass 1: samples at the pixel corners (i, j) of corner-grid row j."""
    for i in range(corners.shape[1]):
        r, g, b, a, _ = sample_call(S, float(i), float(j), W, cnt, False)
        corners[j, i, 0], corners[j, i, 1], corners[j, i, 2], corners[j, i, 3] = r, g, b, a


@jit
def corner_rows(S, row0, row1, W, corners, counters):
    """Rows [row0, row1) of the (H + 1) x (W + 1) corner grid, with the scratch W."""
    for jj in range(row1 - row0):
        corner_row(S, row0 + jj, W, corners, counters[jj])


@internal
def differ(cache, x0, y0, x1, y1, threshold):
    """Do any two of the square's four corners differ by at least threshold?"""
    xs = (x0, x1, x0, x1)
    ys = (y0, y0, y1, y1)
    for p in range(4):
        for q in range(p + 1, 4):
            a = cache[ys[p], xs[p]]
            b = cache[ys[q], xs[q]]
            if aa_distance(a[0], a[1], a[2], b[0], b[1], b[2]) >= threshold:
                return True
    return False


@internal_alloc
def adaptive_row(S, j, depth, threshold, W, corners, rgb, alpha, ids, cnt):
    """Adaptive pass 2 (POV-Ray's method 2) over row j: each pixel square is split
    recursively, down to 2^(depth-1) cells a side, wherever two of its corners differ by
    >= threshold; a leaf is the mean of its corners, a square the mean of its sub-squares."""
    m = 1 << (depth - 1)
    cache = np.full((m + 1, m + 1, 4), np.nan)
    sq = np.empty((4 * depth + 4, 4), np.int64)     # squares to do: x0, y0, size, level
    acc = np.zeros(4)
    for i in range(rgb.shape[1]):
        cache[:, :, :] = np.nan
        for a in (0, m):
            for b in (0, m):
                for k in range(4):
                    cache[b, a, k] = corners[j + b // m, i + a // m, k]
        acc[:] = 0.0
        sq[0, 0], sq[0, 1], sq[0, 2], sq[0, 3] = 0, 0, m, 0
        top = 1
        while top > 0:
            top -= 1
            x0, y0, size, lev = sq[top, 0], sq[top, 1], sq[top, 2], sq[top, 3]
            x1, y1 = x0 + size, y0 + size
            for (cx, cy) in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
                if math.isnan(cache[cy, cx, 0]):
                    r, g, b, a, _ = sample_call(S, i + cx / m, j + cy / m, W, cnt, False)
                    cache[cy, cx, 0], cache[cy, cx, 1], cache[cy, cx, 2] = r, g, b
                    cache[cy, cx, 3] = a
            if size > 1 and differ(cache, x0, y0, x1, y1, threshold):
                h = size // 2
                for (ax, ay) in ((x0, y0), (x0 + h, y0), (x0, y0 + h), (x0 + h, y0 + h)):
                    sq[top, 0], sq[top, 1], sq[top, 2], sq[top, 3] = ax, ay, h, lev + 1
                    top += 1
                continue
            wgt = 0.25 ** (lev + 1)
            for (cx, cy) in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
                for k in range(4):
                    acc[k] += wgt * cache[cy, cx, k]
        rgb[j, i, 0], rgb[j, i, 1], rgb[j, i, 2] = acc[0], acc[1], acc[2]
        alpha[j, i] = acc[3]
        ids[j, i] = sample_call(S, i + 0.5, j + 0.5, W, cnt, True)[4]


@jit_alloc
def adaptive_rows(S, row0, row1, depth, threshold, W, corners, rgb, alpha, ids, counters):
    for jj in range(row1 - row0):
        adaptive_row(S, row0 + jj, depth, threshold, W, corners, rgb, alpha, ids, counters[jj])


def n_counters() -> int:
    return N_COUNTERS
