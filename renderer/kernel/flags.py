"""The kernel's feature flags: the features compiled in.

`renderer.specialise` writes a copy of this package per feature set with this block
rewritten (Numba folds the constant branches away, so code for a feature the scene lacks is
never typed or compiled) and imports it from the kernel cache. Imported as is, with every
flag on, the package is the all-features kernel.
"""

from __future__ import annotations

from renderer.config import jit, jit_alloc, jit_alloc_internal, jit_internal
from renderer.shapes import SHAPES, flag as _flag

# --- FEATURE FLAGS BEGIN (generated kernels replace this block) ---
KINDS = None  # names of the primitive kinds compiled in; None: every kind of renderer.shapes
F_CSG = True
F_TRANSFORM = True
F_BVH = True
F_INSTANCE = True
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

# F_SPHERE, F_PLANE, ...: a flag per kind of the registry, from KINDS (the kernel's dispatch
# over kinds, dispatch.py, is generated for those kinds).
globals().update({_flag(s): KINDS is None or s.NAME in KINDS for s in SHAPES})

# The all-features kernel (every flag on) makes its largest routine, the closest hit, a
# real call. Inlined, it made one function so large that LLVM's passes over
# it (InstCombine, LCSSA, GVN, loop rotation) took 122 of its 179 s of compiling; as a call
# (with one shadow test site, lights.light_shadow) it compiles in a third of that (README,
# "Which kernel renders a scene"). It serves only renders too short to repay a compile of
# their own kernel; every other kernel keeps it inlined.
INLINE_LARGE = "never" if all(v for k, v in dict(globals()).items()
                              if k.startswith("F_")) else "always"

# Functions only the kernel calls are compiled without Python wrappers (config.jit_internal),
# except in the copy that tests call into (PYTHON_CALLS; this template has it on).
internal = jit if PYTHON_CALLS else jit_internal
internal_alloc = jit_alloc if PYTHON_CALLS else jit_alloc_internal
