"""Numba compiler flags and the renderer's named tolerances, in one place.

Every kernel module uses `jit` (or `jit_alloc`). Kernels are serial and release the GIL
(`nogil`): `renderer.render` runs them on several threads at once, which compiles in much less
time than Numba's `parallel=True` and runs as fast. `error_model='numpy'` keeps IEEE
semantics (1/0 = inf, no ZeroDivisionError); there is no fastmath anywhere, because the
watertight triangle test and the NaN checks need exact IEEE behaviour.
"""

from __future__ import annotations

import functools
import sys


def _import_numba():
    """Import Numba and its array-math module without its BLAS probe.

    `numba.np.arraymath` checks for a BLAS when it loads (on the first kernel call) by
    importing scipy.linalg: 0.15-0.25 s of a 5 s render. The kernels use no BLAS, so the probe
    is answered "absent" (the one effect: Numba's np.correlate/np.convolve use their own
    loop). Only while scipy.linalg is not loaded yet: the sentinel makes importing it fail."""
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        import numba
        return numba
    sys.modules["scipy.linalg"] = None
    try:
        import numba
        import numba.np.arraymath  # noqa: F401
    finally:
        if sys.modules.get("scipy.linalg", 0) is None:
            del sys.modules["scipy.linalg"]
    return numba


numba = _import_numba()

JIT_FLAGS = dict(cache=True, error_model="numpy", nogil=True)
# Kernels that allocate nothing run without Numba's reference counting (`_nrt=False`): with
# it, every call passing the packed scene would incref and decref each of its arrays
# (atomically, on counters shared by all threads), which cost more than the ray tests.
jit = functools.partial(numba.njit, _nrt=False, **JIT_FLAGS)
jit_alloc = functools.partial(numba.njit, **JIT_FLAGS)  # for kernels that allocate arrays
# Functions only other kernels call: no CPython or C wrapper is generated for them (the
# wrapper unboxes every argument, the packed scene's 25 arrays among them: about 60 ms a
# function, 2 s of a kernel's compile). Calling one from Python fails; tests that do use
# the kernel copy that keeps them (specialise.kernel_module(python_calls=True)).
_NO_WRAPPERS = dict(no_cpython_wrapper=True, no_cfunc_wrapper=True)
jit_internal = functools.partial(numba.njit, _nrt=False, **_NO_WRAPPERS, **JIT_FLAGS)
jit_alloc_internal = functools.partial(numba.njit, **_NO_WRAPPERS, **JIT_FLAGS)


def load_cached(fn, *args) -> bool:
    """Load jitted `fn`'s machine code for these arguments' types from Numba's cache, as its
    first call would, but compile nothing: whether it is loaded. (Through the dispatcher's
    own steps of `Dispatcher.compile`, private to Numba: where they fail, nothing is.)"""
    from numba.core.compiler_lock import global_compiler_lock
    try:
        sig = tuple(fn.typeof_pyval(a) for a in args)
        with global_compiler_lock:  # (as Dispatcher.compile holds it)
            if sig in fn.overloads:
                return True
            cres = fn._cache.load_overload(sig, fn.targetctx)
            if cres is None:
                return False
            fn.targetctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
            fn.add_overload(cres)
    except Exception:  # (a Numba without these steps, an unreadable cache entry: a preload
        return False   # is an optimisation only; the first call loads or compiles as ever)
    return True

# ------------------------------------------------------------------------------ tolerances
# Secondary-ray origins move this far along the geometric normal, relative to the offsets'
# floor (pack.S_OFFSET_FLOOR: the scene's unit, min(1, its size), + the camera's distance
# from the origin) + the largest coordinate of the hit point or of the primitive: float64
# hit points are good to ~1e-15 of that, so this clears self-hits with a margin of 100
# (pbrt-v4's bounds have none) and stays far below any modelled feature. It was 1e-10,
# which at 1e9 from the origin moved rays 0.1.
OFFSET_REL = 1e-13
# The torus hit comes from a quartic whose roots are good to ~1e-10 of its size near
# tangency: its rays move this much of its size (in its own space) further.
TORUS_OFFSET_REL = 1e-7
# CSG tests whether a surface point lies on an operand (POV-Ray counts it as inside) by probing
# this far to each side of it, relative to the largest coordinate involved (the hit's, the
# ray origin's, the primitive's): float64 hits are good to ~1e-15 of those, so coincident
# faces of different operands are found at every pixel with a 1000 margin. The probe adds
# what the hit primitive's kind may be off by in its own space (shapes' offset_size: the
# torus's roots, the prism's slack). It was 1e-7 of the coordinates, which far from the
# origin grew past the scene's features (a 1-unit probe at 1e7 cut holes twice their size).
CSG_PROBE_REL = 1e-12
# ... never less than this one (scenes are checked to be larger: a scale of 1e-100 is the
# transforms' limit; this only keeps the probe non-zero).
CSG_PROBE_FLOOR = 1e-290
# A prism piece's faces are tested this far (relative to its size) past their edges, so that a
# ray through an edge that two faces share meets at least one (more than a hit point's
# rounding, far less than what a CSG probe sees past: PRISM_SLACK_MARGIN times it).
PRISM_EDGE_REL = 1e-9
PRISM_SLACK_MARGIN = 100.0
# POV-Ray's SHADOW_TOLERANCE: occluders within this distance of the light are ignored. An
# absolute length, right for scenes of unit size and larger (where whitted keeps it, so it
# renders as POV-Ray does); a smaller scene gets it scaled by its size (pack.scene_scale), or
# a scene 1e-4 across would lose every shadow.
SHADOW_TOLERANCE = 1e-3
# POV-Ray's MAX_DISTANCE: shapes ignore hits farther than this. Kept for scenes up to
# MAX_DISTANCE_SCENE across; a larger scene gets it scaled by size / MAX_DISTANCE_SCENE, or
# a scene 1e5 across would have its distant ground cut off.
MAX_DISTANCE = 1e7
MAX_DISTANCE_SCENE = 1e3
# POV-Ray's EPSILON: lights with N.L below this add nothing; also its "is zero" test.
EPSILON = 1e-10
# Relative IORs closer to 1 than this give a "continued" ray (POV-Ray's test).
IOR_EQUAL_TOL = 1e-10
# POV-Ray's checker bias: integer boundaries belong to the upper cell despite round-off.
CHECKER_BIAS = 1e-10
# Slab test: pad t_far by 1 + 2*gamma(3) (Ize 2013) so boxes are never wrongly culled.
_U = 2.0 ** -53
SLAB_PAD = 1.0 + 2.0 * (3 * _U) / (1 - 3 * _U)
# A CSG leaf's inside test is skipped for a point outside its box widened by this much of
# the coordinates: the box's corners and the point carry rounding of ~1e-16 of them, so a
# point inside the primitive is never outside the widened box.
CSG_BOX_PAD_REL = 1e-12
# Quartic/cubic root refinement stops at a step (or half-bracket) this small, relative.
ROOT_TOL = 1e-14
# Interior lists (objects a ray is inside) hold at most this many entries.
MAX_INTERIORS = 8

# Before any kernel compiles: Numba's inliner copies each inlined function's variables once
# per basic block (see renderer/inline_fix.py); the fix makes that once per function.
from renderer import inline_fix as _inline_fix  # noqa: E402

_inline_fix.install()
