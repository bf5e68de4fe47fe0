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


def warm_up(K, S, group: str) -> None:
    """Call the group's entry points over zero rows: compiles (or loads) without rendering."""
    import numpy as np
    from renderer import pack as P
    from renderer import stats as st
    leaves = P.max_csg_leaves(S)
    h, w = 1, 1
    rgb, alpha, ids = np.zeros((h, w, 3)), np.zeros((h, w)), np.full((h, w), -1, np.int32)
    counters = np.zeros((h + 1, st.N_COUNTERS), np.int64)
    if group == "adaptive":
        corners = np.zeros((h + 1, w + 1, 4))
        K.corner_rows(S, 0, 0, K.make_work(S, leaves), corners, counters)
        K.adaptive_rows(S, 0, 0, 1, 0.1, K.make_work(S, leaves), corners, rgb, alpha, ids,
                        counters)
    else:
        K.render_rows(S, 0, 0, 1, False, False, 0.0, K.make_work(S, leaves, 1), rgb, rgb,
                      alpha, ids, counters)


def main(argv) -> int:
    group, names, lock = argv[0], set(json.loads(argv[1])), Path(argv[2])
    try:
        import lang
        from renderer import pack as P
        from renderer import specialise
        flags = {k: k in names for k in specialise.FLAGS}
        S = P.pack(lang.parse_text(TINY), 2, 2, False)
        t = time.perf_counter()
        K = specialise.kernel_module(flags)
        warm_up(K, S, group)
        specialise.mark_ready(flags, group, time.perf_counter() - t)
        return 0
    finally:
        lock.unlink(missing_ok=True)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
