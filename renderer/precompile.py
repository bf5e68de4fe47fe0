"""`python -m renderer.precompile GROUP FLAGS_JSON LOCK`: compile one kernel into the cache
and record it ready, then remove LOCK. Started detached by `specialise.compile_in_background`
so that a later run finds the kernel compiled; a failure only leaves the kernel uncompiled.

Every packed scene has the same Numba types (arrays of fixed dtype and rank), so a tiny
scene compiles the very machine code a real one would load.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

TINY = """camera { location <0, 0, -3> look_at 0 }
light point { location <0, 5, -5> }
sphere { center 0 radius 1 }
"""


def compile_kernel(flags: dict[str, bool] | None, group: str) -> float:
    """Compile (or load) the entry points of `group` of the kernel for `flags` (None: every
    feature) in this process, record it ready, and return the seconds it took."""
    import lang
    from lang.ir import Antialias
    from renderer import pack as P
    from renderer import specialise
    from renderer.render import buffers_for, warm
    flags = specialise.ALL_FLAGS if flags is None else flags
    S = P.pack(lang.parse_text(TINY), 2, 2, False)
    aa = Antialias("adaptive", 1, 0.1, 1) if group == "adaptive" else Antialias("none")
    t = time.perf_counter()
    K = specialise.kernel_module(flags)
    warm(K, S, P.max_csg_leaves(S), aa, buffers_for(1, 1, aa.method))
    seconds = time.perf_counter() - t
    specialise.mark_ready(flags, group, seconds)
    return seconds


def main(argv) -> int:
    group, names, lock = argv[0], set(json.loads(argv[1])), Path(argv[2])
    try:
        from renderer import specialise
        compile_kernel({k: k in names for k in specialise.FLAGS}, group)
        return 0
    finally:
        lock.unlink(missing_ok=True)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
