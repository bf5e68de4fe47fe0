"""The registry of primitive kinds: the one list of them.

Each kind is a module of this package holding all of it:

    NAME, IR            its name (statistics, feature flags) and the lang IR class it packs
    pack(shape)         (parameters[18], object_from_canonical 4x4, canonical bounds lo, hi
                        or None, None when unbounded)
    hits(pf, i, o, d)   every root of the object-space ray with primitive i: (n, t0..t3),
                        sorted, inf-padded (the kernel keeps the range it wants)
    inside(pf, i, x)    is the object-space point x inside (before any inverse)?
    normal(pf, i, x)    the outward object-space normal at x (not necessarily unit)
  and, where the kind needs them:
    shading_normal(pf, i, x)  a shading normal apart from the geometric one
    bake(p, m)          the transform baked into the parameters: (p, lo, hi), no frame kept
    scale(p)            the coordinate magnitude of the primitive (ray offsets; default 0)
    offset_size(pf, i)  how far off in object space its hits may be beyond the rounding of
                        world coordinates (ray offsets add it; default 0: the torus's roots)
    SOLID = False       it has no inside (triangles): `inside` is always False
    INSIDE_BOUNDED = False  its inside reaches beyond its bounds (a disc's is a half-space):
                        a CSG leaf of it gets no box (renderer/kernel/csg.py)
    pack_many(shapes)   `pack` of many at once, the same floats: (parameters (n, 18),
                        frames (n, 4, 4) or None where every one is the identity, bounds
                        lo (n, 3), hi (n, 3)) (the packer's blocks of top-level primitives)
  and a kind packed as several pieces instead (prism) has, in place of `pack`:
    parts(shape)        (parameters (n, 18), object-space bounds lo (n, 3), hi (n, 3)):
                        pieces whose parity (pack.OP_XOR) is the shape

A kind's code is its position in SHAPES (the packed `prim_i[:, I_KIND]` and the statistics
order), and its feature flag is F_<NAME>. The kernel's dispatch over kinds
(renderer/kernel/dispatch.py) is generated from this list by renderer/specialise.py.
"""

from __future__ import annotations

from renderer.shapes import (box, cone, cylinder, disc, plane, prism, smooth_triangle, sphere,
                             torus, triangle)

SHAPES = (sphere, plane, box, cylinder, cone, disc, torus, triangle, smooth_triangle, prism)

KIND_NAMES = tuple(s.NAME for s in SHAPES)
N_KINDS = len(SHAPES)
CODE = {s.NAME: k for k, s in enumerate(SHAPES)}
BY_IR = {s.IR: (k, s) for k, s in enumerate(SHAPES)}


def flag(shape) -> str:
    """The feature flag of a kind: F_SPHERE, F_SMOOTH_TRIANGLE, ..."""
    return "F_" + shape.NAME.upper()


# The kinds that the kernel singles out: untransformed spheres and planes are tested by loops
# of their own, spheres' hit points are re-projected, a plane or a sphere left outward
# cannot be met again by the ray leaving it.
K_SPHERE, K_PLANE = CODE["sphere"], CODE["plane"]
