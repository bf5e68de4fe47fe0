"""Top-level planes and discs face the camera (docs/pov-semantics.md 4.6).

POV-Ray counts the camera inside the half-space behind a plane's normal, and then computes
`fresnel` reflection on every surface a ray leaves with a relative IOR of 1. Turning such a
plane around changes nothing else when it is at the top level with an inert interior, so
the builder does it, and both renderers compute Fresnel as physics says.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lang.defaults import MATERIAL
from lang.ir import Disc, Material, Object, Plane
from lang.transform import compose


def _inverse_point(transforms, p) -> np.ndarray:
    """World point p in the object space of `transforms` (applied in the order written)."""
    m = np.array(compose(transforms), dtype=np.float64)
    return (np.linalg.inv(m) @ np.array([*p, 1.0]))[:3]


def _has_inert_interior(material: Material | None) -> bool:
    """True when being inside the object changes nothing but POV-Ray's Fresnel quirk:
    IOR 1 (so refraction and relative IORs are unchanged) and no interior fade."""
    interior = (material or MATERIAL).interior
    return interior.ior == 1.0 and interior.fade_distance == 0.0


def face_camera(obj: Object, eye) -> Object:
    """A top-level plane or disc with its normal toward the eye (docs/pov-semantics.md 4.6).

    `plane {n, d}` and `plane {-n, -d}` are the same surface, but POV-Ray counts the camera
    inside the half-space behind the normal, and then computes `fresnel` on surfaces a ray
    leaves with a relative IOR of 1. Outside CSG, with an inert interior, that quirk is all
    the half-space changes (shading normals face the ray either way), so the flip, and
    dropping `inverse`, which only swaps the half-space, leave everything else as it was.
    The builder applies it to every top-level object, so the renderer and the translator
    see the same plane and POV-Ray computes Fresnel on inner surfaces as we do.
    """
    shape = obj.shape
    if not isinstance(shape, (Plane, Disc)) or not _has_inert_interior(obj.material):
        return obj
    p = _inverse_point(obj.transforms, eye)
    if isinstance(shape, Plane):
        side = float(np.dot(shape.normal, p)) - shape.offset
    else:
        side = float(np.dot(shape.normal, p - np.array(shape.center)))
    if side == 0.0:
        return obj  # the eye lies on the surface: neither side is better
    flip = side < 0.0
    normal = tuple(-c for c in shape.normal) if flip else shape.normal
    if isinstance(shape, Plane):
        shape = replace(shape, normal=normal, offset=-shape.offset if flip else shape.offset)
    else:
        shape = replace(shape, normal=normal)
    return replace(obj, shape=shape, inverse=False)
