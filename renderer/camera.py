"""POV-Ray's camera ray through a continuous pixel position. Compiled once, shared by every
kernel."""

from __future__ import annotations

from renderer.config import jit
from renderer.pack import (CAM_DIRECTION, CAM_LOCATION, CAM_ORTHO, CAM_RIGHT, CAM_UP, S_HEIGHT,
                           S_WIDTH)
from renderer.vec import madd, normalize

@jit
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
