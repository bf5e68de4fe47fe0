"""whitted's renderer: a Whitted ray tracer in Numba that matches POV-Ray 3.7's shading.

`render(scene, ...)` packs a parsed scene (lang.ir.Scene) into flat arrays, compiles a kernel
specialised to the features it uses (cached on disk), and returns an `Image`.
"""

from renderer import config  # noqa: F401  (first: it imports Numba, see _import_numba)
from renderer.image import Image
from renderer.render import render, render_bands

__all__ = ["Image", "render", "render_bands"]
