"""The Whitted kernel over a `Packed` scene, one concern a module:

    flags       the features compiled in (rewritten per feature set by renderer.specialise)
    scratch     the per-thread scratch arrays, named
    primitives  dispatch over primitive kinds (their routines: renderer/intersect.py)
    csg         CSG trees: inside tests, operand hits, POV-Ray's keep rule
    traverse    the items a ray can meet, walked for the closest hit and for shadow rays
    pigments    pigments at a point (pattern lookups: renderer/patterns.py)
    lights      light kinds, point and area shadows
    shading     ambient, diffuse, highlights, reflectivity
    raystack    the Whitted tree of a camera ray on an explicit stack
    pixels      camera samples, anti-aliasing, the row loops (the entry points)

The package is also the template: `renderer.specialise` copies it whole per feature set with
`flags.py` rewritten, and imports the copy from the kernel cache; imported as is, every flag
on, it is the all-features kernel. Below: what callers (render, tests) use.
"""

from .csg import csg_hits, csg_keep, csg_keep_near, csg_scene
from .pigments import pigment_at
from .pixels import (adaptive_rows, camera_ray, corner_rows, n_counters, render_rows,
                     sample_call)
from .primitives import hit_point, offset_origin, prim_hits, prim_inside, prim_normals
from .scratch import make_work
from .traverse import closest_hit

__all__ = ["adaptive_rows", "camera_ray", "closest_hit", "corner_rows", "csg_hits", "csg_keep",
           "csg_keep_near", "csg_scene",
           "hit_point", "make_work", "n_counters", "offset_origin", "pigment_at", "prim_hits",
           "prim_inside", "prim_normals", "render_rows", "sample_call"]
