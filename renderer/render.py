"""`render()`: validate and prepare in Python, then run the kernels band by band."""

from __future__ import annotations

import os
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

from lang import ir
from lang.imagesize import image_size
from renderer import pack as P
from renderer import memory, specialise, stats as st
from renderer.image import Image


def _rows(pool, nthreads: int, call, row0: int, row1: int) -> None:
    """call(r0, r1) over rows [row0, row1), one row at a time, on `nthreads` threads: the
    kernels are serial and release the GIL (`nogil`), and rows cost unequal amounts, so
    each thread takes the next row when it is done with one (Numba's `parallel=True` would
    do the same, but adds seconds to every kernel's compile time)."""
    if nthreads <= 1 or row1 - row0 <= 1:
        call(row0, row1)
        return
    nxt = [row0]
    lock = threading.Lock()

    def worker():
        while True:
            with lock:
                r = nxt[0]
                if r >= row1:
                    return
                nxt[0] = r + 1
            call(r, r + 1)

    futures = [pool.submit(worker) for _ in range(nthreads)]
    try:
        for f in futures:
            f.result()
    except BaseException:  # an error or Ctrl-C: the other threads take no more rows
        with lock:
            nxt[0] = row1
        raise


CACHE_LINE = 64  # bytes
FLOAT32_MAX = float(np.finfo(np.float32).max)  # the Image's channels are float32


def _default_threads() -> int:
    """Numba's thread count: the one numba.set_num_threads chose while Numba's threading
    layer runs, else NUMBA_NUM_THREADS. (Asking the layer starts it, 35 ms, and the renderer's
    threads are its own.)"""
    from numba.np.ufunc import parallel
    if getattr(parallel, "_is_initialized", True):
        return numba.get_num_threads()
    return numba.config.NUMBA_NUM_THREADS


def _counter_rows(n: int) -> np.ndarray:
    """Per-row statistics counters, each row on cache lines of its own: threads render
    neighbouring rows at the same time and bump their counters on every ray, so rows that
    shared a line would make the cores fight over it (false sharing)."""
    width = -(-st.N_COUNTERS * 8 // CACHE_LINE) * CACHE_LINE // 8
    raw = np.zeros(n * width + CACHE_LINE // 8, np.int64)
    skip = (-raw.ctypes.data % CACHE_LINE) // 8
    return raw[skip:skip + n * width].reshape(n, width)


class _CompileNote:
    """On a terminal, `compiling kernel: sphere, plane, ... (first use) 4.2s` while a kernel
    compiles: shown only once the warm-up has taken COMPILE_NOTE_AFTER_S (a kernel loaded
    from the cache takes less), updated from a thread while Numba compiles."""

    def __init__(self, features, enabled: bool):
        self.features, self.enabled = ", ".join(features) or "(none)", enabled
        self.done = threading.Event()
        self.shown = False
        self.t0 = time.perf_counter()
        if enabled:
            self.thread = threading.Thread(target=self._run, daemon=True)
            self.thread.start()

    def _run(self):
        if self.done.wait(COMPILE_NOTE_AFTER_S):
            return
        while not self.done.wait(0.25):
            self.shown = True
            sys.stderr.write(f"\rcompiling kernel: {self.features} (first use) "
                             f"{time.perf_counter() - self.t0:5.1f}s")
            sys.stderr.flush()

    def close(self):
        self.done.set()
        if self.enabled:
            self.thread.join()
            if self.shown:
                sys.stderr.write("\n")
                sys.stderr.flush()


COMPILE_NOTE_AFTER_S = 0.75  # a cached kernel loads in about 0.15 s


class _Progress:
    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.done = total, enabled, 0
        self.t0 = time.perf_counter()

    def step(self, n: int):
        self.done += n
        if self.enabled:
            frac = self.done / max(self.total, 1)
            bar = "#" * int(frac * 40)
            sys.stderr.write(f"\rrendering [{bar:<40}] {100 * frac:5.1f}% "
                             f"{time.perf_counter() - self.t0:6.1f}s")
            sys.stderr.flush()

    def close(self):
        if self.enabled:
            sys.stderr.write("\n")
            sys.stderr.flush()


SUPERSET_SLOWDOWN = 2.0  # the all-features kernel renders 1.1-2.9x slower than an exact one
PROBE_ROWS = 8  # rows a superset kernel renders to estimate the whole render's time


def buffers_for(width: int, height: int, method: str):
    """(rgb, alpha, ids, counters, corners) a render accumulates into; corners only for
    adaptive anti-aliasing."""
    return (np.zeros((height, width, 3), np.float64), np.zeros((height, width), np.float64),
            np.full((height, width), -1, np.int32), _counter_rows(height + 1),
            np.zeros((height + 1, width + 1, 4)) if method == "adaptive" else None)


def warm(K, S, csg_leaves, aa, buffers) -> None:
    """Call the entry points `aa` needs over zero rows: compiles or loads them."""
    rgb, alpha_, ids, counters, corners = buffers
    method, n = aa.method, max(1, int(aa.samples))
    if method == "adaptive":
        K.corner_rows(S, 0, 0, K.make_work(S, csg_leaves), corners, counters)
        K.adaptive_rows(S, 0, 0, max(1, aa.depth), aa.threshold, K.make_work(S, csg_leaves),
                        corners, rgb, alpha_, ids, counters)
    else:
        K.render_rows(S, 0, 0, n if method != "none" else 1, method == "pov", False, 0.0,
                      K.make_work(S, csg_leaves, n), rgb, rgb, alpha_, ids, counters)


def _cache_misses(K, group: str) -> int:
    entries = (K.corner_rows, K.adaptive_rows) if group == "adaptive" else (K.render_rows,)
    return sum(sum(f.stats.cache_misses.values()) for f in entries)


def _probe(K, S, csg_leaves, aa, buffers, nthreads) -> float:
    """Estimated seconds for K to render the whole image: PROBE_ROWS evenly spaced rows
    rendered on one thread, scaled. The buffers are cleared afterwards."""
    rgb, alpha_, ids, counters, corners = buffers
    height = rgb.shape[0]
    method, n = aa.method, max(1, int(aa.samples))
    rows = sorted(set(np.linspace(0, height - 1, min(PROBE_ROWS, height)).astype(int)))
    t = time.perf_counter()
    for j in rows:
        if method == "adaptive":
            r1 = min(j + 2, height + 1)
            K.corner_rows(S, j, r1, K.make_work(S, csg_leaves), corners, counters[j:r1])
            K.adaptive_rows(S, j, j + 1, max(1, aa.depth), aa.threshold,
                            K.make_work(S, csg_leaves), corners, rgb, alpha_, ids,
                            counters[j:j + 1])
        else:
            first_n = 1 if method == "none" or (method == "pov" and aa.threshold > 0) else n
            K.render_rows(S, j, j + 1, first_n, method == "pov", False, 0.0,
                          K.make_work(S, csg_leaves, n), rgb, rgb, alpha_, ids,
                          counters[j:j + 1])
    elapsed = time.perf_counter() - t
    for b in buffers:
        if b is not None:
            b.fill(0)
    ids.fill(-1)
    return elapsed * height / len(rows) / max(1, min(nthreads, height))


def _choose_kernel(S, csg_leaves, flags, group, kernel, aa, buffers, nthreads, times):
    """(flags of the kernel to render with, None for all; how it was chosen; why).

    'all' and 'exact' are what they say. 'auto': the scene's exact kernel when it is
    compiled; else a compiled kernel with more features, when the render is short enough
    that compiling the exact one would not repay itself: the superset renders a few rows
    (the probe) to estimate its render time E, and the exact kernel is compiled now only
    when E * (1 - 1/SUPERSET_SLOWDOWN) exceeds what a compile costs here (measured,
    specialise.compile_estimate). Either kernel gives the same image bit for bit."""
    if kernel == "all":
        return None, "all", "asked for the all-features kernel"
    if kernel == "exact" or specialise.is_ready(flags, group):
        return flags, "exact", "the scene's own kernel"
    superset = specialise.ready_superset(flags, group)
    if superset is None:
        return flags, "exact", "no compiled kernel has the scene's features: compiling its own"
    t = time.perf_counter()
    K = specialise.kernel_module(superset)
    warm(K, S, csg_leaves, aa, buffers)
    estimate = _probe(K, S, csg_leaves, aa, buffers, nthreads)
    times["probe"] = time.perf_counter() - t
    compile_s = specialise.compile_estimate(group)
    gain = estimate * (1.0 - 1.0 / SUPERSET_SLOWDOWN)
    why = (f"a compiled kernel with more features renders in about {estimate:.2f} s; its own "
           f"kernel would save about {gain:.2f} s for a compile of about {compile_s:.1f} s")
    if gain > compile_s:
        return flags, "exact", why + ": compiling it now"
    return superset, "superset", (why + ": served by the compiled one; its own compiles "
                                  "in the background for the next run")


def render(scene: ir.Scene | str | os.PathLike, width: int | None = None, height: int | None = None,
           antialias: ir.Antialias | None = None, threads: int | None = None,
           alpha: bool = False, kernel: str = "auto", progress: bool = False) -> Image:
    """Render a scene (a parsed `lang.ir.Scene`, or the path of a .scene file) to an `Image`
    (linear float32 RGB, alpha, object ids, and `.stats`).

    width/height/antialias override the scene's settings. `kernel='auto'` renders with the
    scene's own kernel, or a compiled one with more features when compiling would not repay
    itself (`_choose_kernel`); `'exact'` always the scene's own (compiling it if need be);
    `'all'` the all-features kernel. `alpha=True` makes
    pixels where the camera sees nothing transparent black (POV-Ray's +UA).
    """
    if isinstance(scene, (str, os.PathLike)):  # a path: parse it (SceneError on problems)
        import lang
        scene = lang.parse_file(scene)
    if not isinstance(scene, ir.Scene):
        raise TypeError(f"render() takes a lang.ir.Scene (from lang.parse_file or "
                        f"lang.parse_text) or a path to a .scene file, not "
                        f"{type(scene).__name__}")
    if kernel not in ("auto", "exact", "all"):
        raise ValueError(f"kernel must be 'auto', 'exact' or 'all', got {kernel!r}")
    width, height = image_size(scene.settings, width, height)
    if width < 1 or height < 1:
        raise ValueError(f"image size must be positive, got {width}x{height}")
    aa = antialias or scene.settings.antialias
    if aa.method not in ir.AA_METHODS:
        raise ValueError(f"unknown antialias method {aa.method!r}")
    # Before anything is packed or compiled: an image that cannot fit is refused at once.
    memory.check_render(width, height, adaptive=aa.method == "adaptive")
    times = {}

    t = time.perf_counter()
    S = P.pack(scene, width, height, alpha)
    csg_leaves = P.max_csg_leaves(S)
    times["pack"] = time.perf_counter() - t

    method, n = aa.method, max(1, int(aa.samples))
    buffers = buffers_for(width, height, method)
    rgb, alpha_, ids, counters, corners = buffers
    nthreads = _default_threads()
    if threads:
        nthreads = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))

    flags = specialise.flags_for(S)
    group = specialise.group_of(method)
    chosen, served, decision = _choose_kernel(S, csg_leaves, flags, group, kernel, aa,
                                              buffers, nthreads, times)
    K = specialise.kernel_module(chosen)
    names = specialise.feature_names(chosen or specialise.ALL_FLAGS)
    t = time.perf_counter()
    # Calls over zero rows compile the kernels without rendering (timed as "compile"); on a
    # terminal, a compile that takes a while says so while it runs.
    note = _CompileNote(names, progress)
    misses = _cache_misses(K, group)
    try:
        warm(K, S, csg_leaves, aa, buffers)
    finally:
        note.close()
    times["compile"] = time.perf_counter() - t
    # Numba's own record: a signature it did not find in its disk cache was compiled by this
    # warm-up (not earlier in this process, which would record a compile of 0 s).
    compiled_now = _cache_misses(K, group) > misses
    specialise.mark_ready(chosen, group, times["compile"] if compiled_now else None)
    if served == "superset":
        specialise.compile_in_background(flags, group)  # the exact kernel, for next time
    elif compiled_now and kernel == "auto" and not specialise.is_ready(
            specialise.ALL_FLAGS, group):
        # After a compile, the all-features kernel is compiled for later scenes, so that a
        # new feature set is served at once instead of waiting for its own compile.
        specialise.compile_in_background(None, group)

    # One pass over the whole image, or bands of rows to keep a progress bar live.
    band = max(8, height // 40) if progress else height + 1
    pool = ThreadPoolExecutor(nthreads) if nthreads > 1 else None
    local = threading.local()

    def work():  # this thread's scratch for render_rows
        if not hasattr(local, "W"):
            local.W = K.make_work(S, csg_leaves, n)
        return local.W

    t = time.perf_counter()
    try:
        if method == "adaptive":
            bar = _Progress(2 * height + 1, progress)
            for r0 in range(0, height + 1, band):
                r1 = min(height + 1, r0 + band)
                _rows(pool, nthreads, lambda a, b: K.corner_rows(
                    S, a, b, work(), corners, counters[a:b]), r0, r1)
                bar.step(r1 - r0)
            for r0 in range(0, height, band):
                r1 = min(height, r0 + band)
                _rows(pool, nthreads, lambda a, b: K.adaptive_rows(
                    S, a, b, max(1, aa.depth), aa.threshold, work(), corners, rgb, alpha_,
                    ids, counters[a:b]), r0, r1)
                bar.step(r1 - r0)
        else:
            refine = method == "pov" and aa.threshold > 0
            bar = _Progress(height * (2 if refine else 1), progress)
            first_n = 1 if method == "none" or refine else n
            for r0 in range(0, height, band):
                r1 = min(height, r0 + band)
                _rows(pool, nthreads, lambda a, b: K.render_rows(
                    S, a, b, first_n, method == "pov", False, 0.0, work(), rgb, rgb, alpha_,
                    ids, counters[a:b]), r0, r1)
                bar.step(r1 - r0)
            if refine:  # the same kernel (one compile) in its second-pass mode
                centre = rgb.copy()
                for r0 in range(0, height, band):
                    r1 = min(height, r0 + band)
                    _rows(pool, nthreads, lambda a, b: K.render_rows(
                        S, a, b, n, True, True, float(aa.threshold), work(), centre, rgb,
                        alpha_, ids, counters[a:b]), r0, r1)
                    bar.step(r1 - r0)
        bar.close()
    finally:
        if pool is not None:
            pool.shutdown()
    times["render"] = time.perf_counter() - t

    info = st.summarize(counters)
    # The final buffer: samples are checked as they are traced (nan_samples), but a sum of
    # finite samples can still overflow, and the Image's float32 holds less than float64.
    finite = np.isfinite(rgb)
    info["nonfinite_values"] = int(rgb.size - np.count_nonzero(finite))
    info["clamped_values"] = int(np.count_nonzero(finite & (np.abs(rgb) > FLOAT32_MAX)))
    if info["nonfinite_values"] or info["clamped_values"]:
        np.nan_to_num(rgb, copy=False, nan=0.0, posinf=FLOAT32_MAX, neginf=-FLOAT32_MAX)
        np.clip(rgb, -FLOAT32_MAX, FLOAT32_MAX, out=rgb)
    info.update(width=width, height=height, antialias=method, features=names,
                kernel=K.__name__, kernel_compiled=bool(compiled_now), kernel_served=served,
                kernel_decision=decision, threads=int(threads or nthreads), times=times)
    if not alpha:
        np.clip(alpha_, 0.0, 1.0, out=alpha_)
    return Image(rgb.astype(np.float32), alpha_.astype(np.float32), ids, stats=info)
