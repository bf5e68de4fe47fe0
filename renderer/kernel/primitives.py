"""Primitives of the packed scene, whatever their kind: roots, inside tests, normals and hit
frames of primitive `i` in world space (transforms applied here; each kind's own routines
are its module in renderer/shapes, reached through the generated `dispatch`), and the
offset of secondary-ray origins off a surface."""

from __future__ import annotations

import math

import numpy as np

from renderer.config import OFFSET_REL
from renderer.pack import I_HASX, I_KIND, S_OFFSET_FLOOR, X_OFW, X_SCALE, X_WFO
from renderer.shapes import K_PLANE, K_SPHERE
from renderer.shapes.sphere import sphere_project
from renderer.vec import dot, madd, max_abs, normalize, xform_normal, xform_point, xform_vector

from .dispatch import object_hits, object_inside, object_normals, offset_object
from .flags import F_CSG, F_PLANE, F_SPHERE, F_TRANSFORM, internal


@internal(inline='always')
def prim_hits(S, i, o, d):
    """All roots of primitive i with the world ray (o, d): (n, t0, t1, t2, t3). S: the
    packed scene or a CsgScene. Inlined, reading the primitive arrays only, but in kernels
    with CSG, which call `operand_hits` with S (see there). It was a call given the whole
    packed scene, whose 26 arrays a call passes field by field (about 230 values): scenes of
    many primitives in a BVH spent 28-51 % of their render in it (a `perf` profile of
    stress-many-1k); with the shadow cache they render in 0.26-0.38 of the time (README,
    Speed). As a call given the two primitive arrays, cornell-box rendered 1.2 times as
    long."""
    if F_CSG:
        return operand_hits(S, i, o, d)
    pf, pi = S.prim_f, S.prim_i
    if F_TRANSFORM and pi[i, I_HASX]:
        o = xform_point(pf, i, X_OFW, o)
        d = xform_vector(pf, i, X_OFW, d)
    return object_hits(pf, pi[i, I_KIND], np.int64(i), o, d)


@internal
def operand_hits(S, i, o, d):
    """prim_hits as a call given S itself: CSG operands (S a CsgScene, four arrays), and
    every primitive in kernels with CSG, where the inlined test, or a call given the two
    primitive arrays, made csg and lenses-prisms render 1.2-1.5 times as long (the same work
    done: the compiler's inlining of the CSG routines changed)."""
    if F_TRANSFORM and S.prim_i[i, I_HASX]:
        o = xform_point(S.prim_f, i, X_OFW, o)
        d = xform_vector(S.prim_f, i, X_OFW, d)
    return object_hits(S.prim_f, S.prim_i[i, I_KIND], np.int64(i), o, d)


@internal
def prim_hits_object(S, i, o, d):
    """prim_hits for a ray already in primitive i's object space."""
    return object_hits(S.prim_f, S.prim_i[i, I_KIND], np.int64(i), o, d)


@internal
def ray_to_object(S, i, o, d):
    """The world ray (o, d) in primitive i's object space."""
    if F_TRANSFORM and S.prim_i[i, I_HASX]:
        return xform_point(S.prim_f, i, X_OFW, o), xform_vector(S.prim_f, i, X_OFW, d)
    return o, d


@internal
def prim_inside(S, i, P):
    """Is the world point P inside primitive i (before its inverse flag)?"""
    x = xform_point(S.prim_f, i, X_OFW, P) if (F_TRANSFORM and S.prim_i[i, I_HASX]) else P
    return object_inside(S.prim_f, S.prim_i[i, I_KIND], np.int64(i), x)


@internal
def to_object(S, i, P):
    """The world point P in primitive i's object space."""
    return xform_point(S.prim_f, i, X_OFW, P) if (F_TRANSFORM and S.prim_i[i, I_HASX]) else P


@internal
def prim_inside_object(S, i, x):
    """prim_inside for a point already in primitive i's object space."""
    return object_inside(S.prim_f, S.prim_i[i, I_KIND], np.int64(i), x)


# hit_point, prim_normals, hit_frame, offset_origin and push are inlined wrappers around plain
# functions of the one or two arrays they read: the bodies compile once and a call passes a
# few words, where inlining each body at every site cost compile time (and ran no faster).
# (np.int64(...) turns literal constants into plain integers: Numba compiles a callee once per
# literal value it is called with.)
@internal
def surface_normals(pf, pi, i, P):
    """(geometric, shading) unit outward normals of primitive i at world point P."""
    x = xform_point(pf, i, X_OFW, P) if (F_TRANSFORM and pi[i, I_HASX]) else P
    n, ns = object_normals(pf, pi[i, I_KIND], i, x)
    if F_TRANSFORM and pi[i, I_HASX]:
        n = xform_normal(pf, i, X_OFW, n)
        ns = xform_normal(pf, i, X_OFW, ns)
    return normalize(n), normalize(ns)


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


@internal(inline='always')
def kind_error(pf, pi, i, v):
    """What primitive i's kind may be off by in its own space (offset_object: the torus's
    roots, the prism's slack), in multiples of the world vector v: a length L there is
    L / |v'| along v, v' being v in object space. 0 for most kinds."""
    extra = offset_object(pf, pi[i, I_KIND], i)
    if extra > 0.0 and F_TRANSFORM and pi[i, I_HASX]:
        u = xform_vector(pf, i, X_OFW, v)
        extra = extra / math.sqrt(dot(u, u))
    return extra


@internal
def offset_point(pf, pi, i, P, ng, toward, floor):
    """P moved off the surface along the geometric normal, to the side `toward` points to,
    by OFFSET_REL of the offsets' floor (pack.S_OFFSET_FLOOR: the scene's unit + how far the
    camera's rays start from the origin) + the coordinates of P and of the primitive
    (docs/robustness.md 1), plus what its kind's hits may be off by in its own
    space (offset_object, the torus's), moved into world space: no fixed epsilon."""
    eps = OFFSET_REL * (floor + max(max_abs(P), pf[i, X_SCALE])) + kind_error(pf, pi, i, ng)
    if dot(ng, toward) < 0.0:
        eps = -eps
    return madd(P, ng, eps)


@internal(inline='always')
def leaving(S, prim, ng, v):
    return leaving_prim(S.prim_i, np.int64(prim), ng, v)


@internal(inline='always')  # as a call, mirror-room rendered 3-6 % slower
def leaving_prim(pi, prim, ng, v):
    """prim, where a ray leaving it along v cannot meet it again (any plane; a sphere left
    outward, being convex), else -1: the direct-item loops skip it for that ray."""
    kind = pi[prim, I_KIND]
    if (F_PLANE and kind == K_PLANE) or (F_SPHERE and kind == K_SPHERE and dot(ng, v) > 0.0):
        return prim
    return -1


@internal(inline='always')
def offset_origin(S, i, P, ng, toward):
    return offset_point(S.prim_f, S.prim_i, np.int64(i), P, ng, toward,
                        S.settings[S_OFFSET_FLOOR])
