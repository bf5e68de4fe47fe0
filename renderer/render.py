"""`render()`: validate and prepare in Python, then run the kernels band by band."""

from __future__ import annotations

import os
import sys
import threading
import time
from collections.abc import Iterator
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


# The all-features kernel renders the examples in 0.9-5.7 times their own kernel's time,
# median 2.5 (render only, 320x240, README "Which kernel renders a scene").
SUPERSET_SLOWDOWN = 2.5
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


def _probe(K, S, csg_leaves, aa, width, height, nthreads) -> float:
    """Estimated seconds for K to render the whole image: PROBE_ROWS evenly spaced rows
    rendered on one thread into buffers of their own, scaled."""
    method, n = aa.method, max(1, int(aa.samples))
    rgb, alpha_, ids, counters, corners = buffers_for(width, 1, method)
    rows = sorted(set(np.linspace(0, height - 1, min(PROBE_ROWS, height)).astype(int)))
    t = time.perf_counter()
    try:
        for j in rows:
            S.settings[P.S_ROW0] = j
            if method == "adaptive":
                K.corner_rows(S, j, j + 2, K.make_work(S, csg_leaves), corners, counters)
                K.adaptive_rows(S, j, j + 1, max(1, aa.depth), aa.threshold,
                                K.make_work(S, csg_leaves), corners, rgb, alpha_, ids, counters)
            else:
                first_n = 1 if method == "none" or (method == "pov" and aa.threshold > 0) else n
                K.render_rows(S, j, j + 1, first_n, method == "pov", False, 0.0,
                              K.make_work(S, csg_leaves, n), rgb, rgb, alpha_, ids, counters)
    finally:
        S.settings[P.S_ROW0] = 0
    elapsed = time.perf_counter() - t
    return elapsed * height / len(rows) / max(1, min(nthreads, height))


def _choose_kernel(S, csg_leaves, flags, group, kernel, aa, buffers, width, height,
                   nthreads, times):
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
    estimate = _probe(K, S, csg_leaves, aa, width, height, nthreads)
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
    job = _Job(scene, width, height, antialias, threads, alpha, kernel, progress, None)
    try:
        return job.band(0, job.height)
    finally:
        job.close()


def render_bands(scene: ir.Scene | str | os.PathLike, band_rows: int,
                 width: int | None = None, height: int | None = None,
                 antialias: ir.Antialias | None = None, threads: int | None = None,
                 alpha: bool = False, kernel: str = "auto", progress: bool = False
                 ) -> Iterator[Image]:
    """`render`, band_rows image rows at a time, top to bottom: each band an `Image` of its
    rows, whose `.stats` are those of the render so far (the last band's: the whole
    render's). Only one band's buffers are alive at a time, so an image far larger than
    memory can be streamed to a file (`image.image_stream`). The pixels, ids and statistics
    are those of `render` exactly: rows are traced at their place in the whole image, and
    the rows around a band that anti-aliasing compares with are traced again, not counted
    twice."""
    if band_rows < 1:
        raise ValueError(f"band_rows must be at least 1, got {band_rows}")
    # Made ready now (errors in the scene, and sizes that cannot fit, are raised here), traced
    # as the bands are asked for.
    job = _Job(scene, width, height, antialias, threads, alpha, kernel, progress, band_rows)
    return _bands(job, band_rows)


def _bands(job, band_rows: int) -> Iterator[Image]:
    try:
        for r0 in range(0, job.height, band_rows):
            yield job.band(r0, min(job.height, r0 + band_rows))
    finally:
        job.close()


class _Job:
    """A render made ready (validated, packed, its kernel chosen and loaded or compiled),
    then traced band by band (`band`)."""

    def __init__(self, scene, width, height, antialias, threads, alpha, kernel, progress,
                 band_rows):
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
        # Before anything is packed or compiled: an image (or a band of it, with the rows
        # around it) that cannot fit is refused at once.
        adaptive = aa.method == "adaptive"
        if band_rows is None:
            memory.check_render(width, height, adaptive)
        else:
            memory.check_band(width, height, band_rows, adaptive)
        self.width, self.height, self.aa, self.alpha = width, height, aa, alpha
        self.band_rows = band_rows
        self.method, self.n = aa.method, max(1, int(aa.samples))
        self.times = times = {}

        t = time.perf_counter()
        S = self.S = P.pack(scene, width, height, alpha)
        csg_leaves = self.csg_leaves = P.max_csg_leaves(S)
        times["pack"] = time.perf_counter() - t

        nthreads = _default_threads()
        if threads:
            nthreads = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))
        self.nthreads, self.threads_asked = nthreads, threads
        flags = specialise.flags_for(S)
        group = specialise.group_of(self.method)
        few = buffers_for(width, 1, self.method)  # (for the entry points' types only)
        chosen, served, decision = _choose_kernel(S, csg_leaves, flags, group, kernel, aa,
                                                  few, width, height, nthreads, times)
        K = self.K = specialise.kernel_module(chosen)
        self.names = specialise.feature_names(chosen or specialise.ALL_FLAGS)
        t = time.perf_counter()
        # Calls over zero rows compile the kernels without rendering (timed as "compile"); on
        # a terminal, a compile that takes a while says so while it runs.
        note = _CompileNote(self.names, progress)
        misses = _cache_misses(K, group)
        try:
            warm(K, S, csg_leaves, aa, few)
        finally:
            note.close()
        times["compile"] = time.perf_counter() - t
        # Numba's own record: a signature it did not find in its disk cache was compiled by
        # this warm-up (not earlier in this process, which would record a compile of 0 s).
        compiled_now = self.compiled_now = _cache_misses(K, group) > misses
        self.served, self.decision = served, decision
        specialise.mark_ready(chosen, group, times["compile"] if compiled_now else None)
        if served == "superset":
            specialise.compile_in_background(flags, group)  # the exact kernel, for next time
        elif compiled_now and kernel == "auto" and not specialise.is_ready(
                specialise.ALL_FLAGS, group):
            # After a compile, the all-features kernel is compiled for later scenes, so that a
            # new feature set is served at once instead of waiting for its own compile.
            specialise.compile_in_background(None, group)

        self.refine = self.method == "pov" and aa.threshold > 0
        passes = 2 if (self.refine or self.method == "adaptive") else 1
        self.bar = _Progress(passes * height + (1 if self.method == "adaptive" else 0), progress)
        # Rows per kernel dispatch: the whole band at once, or bands of rows to keep a
        # progress bar live.
        self.chunk = max(8, height // 40) if progress else height + 1
        self.pool = ThreadPoolExecutor(nthreads) if nthreads > 1 else None
        self.local = threading.local()
        self.total = np.zeros_like(_counter_rows(1))  # the counters so far, summed
        self.nonfinite = self.clamped = 0
        times["render"] = 0.0

    def work(self):  # this thread's scratch for render_rows
        if not hasattr(self.local, "W"):
            self.local.W = self.K.make_work(self.S, self.csg_leaves, self.n)
        return self.local.W

    def _run(self, kernel_call, r0, r1, e0, counters):
        """kernel_call(a, b, counters rows) over image rows [r0, r1) in chunks, on every
        thread; counters has one row per buffer row (buffer row 0 is image row e0)."""
        for a in range(r0, r1, self.chunk):
            b = min(r1, a + self.chunk)
            _rows(self.pool, self.nthreads,
                  lambda x, y: kernel_call(x, y, counters[x - e0:y - e0]), a, b)
            self.bar.step(b - a)

    def band(self, r0: int, r1: int) -> Image:
        """Image rows [r0, r1) as an Image, with the statistics of the render so far."""
        K, S, aa, n = self.K, self.S, self.aa, self.n
        W = self.work
        width, height = self.width, self.height
        # Method 1's second pass compares each pixel with the rows above and below it.
        e0, e1 = (max(0, r0 - 1), min(height, r1 + 1)) if self.refine else (r0, r1)
        rgb, alpha_, ids, counters, corners = buffers_for(width, e1 - e0, self.method)
        S.settings[P.S_ROW0] = e0
        t = time.perf_counter()
        try:
            if self.method == "adaptive":
                self._run(lambda a, b, c: K.corner_rows(S, a, b, W(), corners, c),
                          r0, r1 + 1, e0, counters)
                if r0 > 0:
                    counters[0] = 0  # corner row r0 was counted with the band above
                self._run(lambda a, b, c: K.adaptive_rows(
                    S, a, b, max(1, aa.depth), aa.threshold, W(), corners, rgb, alpha_, ids, c),
                    r0, r1, e0, counters)
            else:
                first_n = 1 if self.method == "none" or self.refine else n
                pov = self.method == "pov"
                first = lambda a, b, c: K.render_rows(  # noqa: E731
                    S, a, b, first_n, pov, False, 0.0, W(), rgb, rgb, alpha_, ids, c)
                if e0 < r0:  # the row above, traced again (its counts are the band above's)
                    first(e0, r0, counters[len(counters) - 1:])
                    counters[len(counters) - 1] = 0
                self._run(first, r0, r1, e0, counters)
                if e1 > r1:  # and the row below (counted with the band below)
                    first(r1, e1, counters[len(counters) - 1:])
                    counters[len(counters) - 1] = 0
                if self.refine:  # the same kernel (one compile) in its second-pass mode
                    centre = rgb.copy()
                    self._run(lambda a, b, c: K.render_rows(
                        S, a, b, n, True, True, float(aa.threshold), W(), centre, rgb, alpha_,
                        ids, c), r0, r1, e0, counters)
        finally:
            S.settings[P.S_ROW0] = 0
        self.times["render"] += time.perf_counter() - t
        if r1 == height:
            self.bar.close()

        level = max(self.total[0, st.C_MAX_LEVEL], counters[:, st.C_MAX_LEVEL].max())
        self.total[0] += counters.sum(axis=0)
        self.total[0, st.C_MAX_LEVEL] = level  # (a max, not a sum)
        rows = slice(r0 - e0, r1 - e0)
        rgb, alpha_, ids = rgb[rows], alpha_[rows], ids[rows]
        # The final buffer: samples are checked as they are traced (nan_samples), but a sum
        # of finite samples can still overflow, and the Image's float32 holds less than
        # float64.
        finite = np.isfinite(rgb)
        nonfinite = int(rgb.size - np.count_nonzero(finite))
        clamped = int(np.count_nonzero(finite & (np.abs(rgb) > FLOAT32_MAX)))
        if nonfinite or clamped:
            np.nan_to_num(rgb, copy=False, nan=0.0, posinf=FLOAT32_MAX, neginf=-FLOAT32_MAX)
            np.clip(rgb, -FLOAT32_MAX, FLOAT32_MAX, out=rgb)
        self.nonfinite += nonfinite
        self.clamped += clamped
        info = st.summarize(self.total)
        info["nonfinite_values"] = self.nonfinite
        info["clamped_values"] = self.clamped
        info["unresolved_objects"] = int(S.settings[P.S_TINY])
        info["unresolved_ratio"] = float(S.settings[P.S_TINY_RATIO])
        info.update(width=width, height=height, antialias=self.method, features=self.names,
                    kernel=K.__name__, kernel_compiled=bool(self.compiled_now),
                    kernel_served=self.served, kernel_decision=self.decision,
                    threads=int(self.threads_asked or self.nthreads), times=dict(self.times),
                    band_rows=self.band_rows)
        if not self.alpha:
            np.clip(alpha_, 0.0, 1.0, out=alpha_)
        return Image(rgb.astype(np.float32), alpha_.astype(np.float32), ids, stats=info)

    def close(self):
        if self.pool is not None:
            self.pool.shutdown()
            self.pool = None
