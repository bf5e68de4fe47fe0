"""The pixel loops: camera samples, POV-Ray's anti-aliasing methods 1 (grid) and 2
(adaptive), rows rendered by the entry points `render_rows`, `corner_rows` and
`adaptive_rows`, and the per-thread scratch they use."""

from __future__ import annotations

import math

import numpy as np

from renderer.camera import camera_ray_at
from renderer.config import jit, jit_alloc
from renderer.pack import S_ROW0
from renderer.stats import C_NAN, C_SAMPLES, N_COUNTERS

from .flags import internal, internal_alloc
from .raystack import trace
from .scratch import SHADOW_CACHE_AT, W_BVH_STACK, W_GRID

AA_GAMMA = 2.5          # POV-Ray compares anti-aliasing samples in this gamma


@internal(inline='always')
def forget_shadows(S, W):
    """Empty every light's shadow cache (scratch.SHADOW_CACHE_AT), at the start of a row."""
    stack = W[W_BVH_STACK]
    for l in range(S.light_i.shape[0]):
        stack[SHADOW_CACHE_AT + l] = -1


@internal(inline='always')
def camera_ray(S, sx, sy):
    return camera_ray_at(S.cam, S.settings, np.float64(sx), np.float64(sy))



@internal(inline='always')
def sample(S, sx, sy, W, cnt, id_only):
    """One camera sample: (r, g, b, alpha, id); NaN or inf never leaves (counted). With
    `id_only`, just the id (and coverage) of the first hit, not counted as a sample."""
    o, d = camera_ray(S, sx, sy)
    if not id_only:
        cnt[C_SAMPLES] += 1
    r, g, b, a, oid = trace(S, o, d, W, cnt, id_only)
    if not (math.isfinite(r) and math.isfinite(g) and math.isfinite(b)):
        cnt[C_NAN] += 1
        r, g, b = 0.0, 0.0, 0.0
    return r, g, b, a, oid


@internal
def sample_call(S, sx, sy, W, cnt, id_only):
    """`sample` as a called function, for the adaptive passes (one copy of `trace` there:
    callers pass id_only as np.bool_, since Numba compiles a callee again for each literal
    argument, and literal False and True compiled the trace twice)."""
    return sample(S, sx, sy, W, cnt, id_only)


@internal
def aa_needed(centre, i, j, threshold):
    """Method 1's test: does pixel (i, j)'s centre sample differ from a 4-neighbour's by
    >= threshold?"""
    height, width = centre.shape[0], centre.shape[1]
    if threshold <= 0.0:
        return True
    c0, c1, c2 = centre[j, i, 0], centre[j, i, 1], centre[j, i, 2]
    for di, dj in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        x, y = i + di, j + dj
        if 0 <= x < width and 0 <= y < height:
            if aa_distance(c0, c1, c2, centre[y, x, 0], centre[y, x, 1],
                           centre[y, x, 2]) >= threshold:
                return True
    return False


@internal(inline='always')
def render_row(S, j, y, n, pov, refine, threshold, W, centre, rgb, alpha, ids, cnt):
    """Image row j, stored in row y of the buffers; every sample through one call site of
    `sample` (so `trace` is inlined once).

    Sample 0 is the pixel centre, samples 1 .. n*n the n x n grid at sub-pixel centres.
    n = 1: the centre only. Grid (not `pov`): the grid, box-averaged; the centre ray only
    finds the id. `pov`: POV-Ray's method 1, (centre + grid) / (n*n + 1). `refine`: method 1's
    second pass: pixels that `aa_needed` on the centre image `centre` get the grid added.
    For odd n the middle grid sample is the pixel centre itself, the same ray as sample 0:
    its result is reused (method 1) or gives the id (grid), not traced twice."""
    grid = n * n if n > 1 else 0
    sub = W[W_GRID]  # the grid's sub-pixel offsets (u + 0.5) / n, divided once in make_work
    k = 1.0 / (grid + 1) if (pov or refine or n == 1) else 1.0 / grid
    mid = 1 + (n // 2) * (n + 1) if (n > 1 and n % 2 == 1) else -1
    # The loop compares sample numbers, not flags: branches on loop-invariant flags let LLVM
    # unswitch the loop, duplicating the inlined trace (about a second more to compile).
    reuse = mid if (pov or refine) else -1  # the sample that repeats the centre's result
    id_ray = 0 if (n > 1 and not pov) else -1  # the sample traced for its id only
    start = 1 if (n > 1 and not pov and mid > 0) else 0  # box grid: mid gives the id
    for i in range(rgb.shape[1]):
        r, g, b, a, oid = 0.0, 0.0, 0.0, 0.0, -1
        c = (0.0, 0.0, 0.0, 0.0)  # the centre sample, once known
        first = start
        if refine:
            if not aa_needed(centre, i, y, threshold):
                continue
            c = (centre[y, i, 0], centre[y, i, 1], centre[y, i, 2], alpha[y, i])
            r, g, b, a = c
            first = 1
        u, v = 0, -1  # grid cell of sample s >= 1: (s - 1) // n, (s - 1) % n
        for s in range(first, grid + 1):
            if s > 0:
                v += 1
                if v == n:
                    u, v = u + 1, 0
            if s == reuse:
                r2, g2, b2, a2 = c
            else:
                if s == 0:
                    sx, sy = i + 0.5, j + 0.5
                else:
                    sx, sy = i + sub[u], j + sub[v]
                id_only = s == id_ray
                r2, g2, b2, a2, id2 = sample(S, sx, sy, W, cnt, id_only)
                if s == 0 or s == mid:
                    oid = id2
                if s == 0:
                    c = (r2, g2, b2, a2)
                    if id_only:
                        continue
            r += r2
            g += g2
            b += b2
            a += a2
        rgb[y, i, 0], rgb[y, i, 1], rgb[y, i, 2] = r * k, g * k, b * k
        alpha[y, i] = a * k
        if not refine:
            ids[y, i] = oid


@jit
def render_rows(S, row0, row1, n, pov, refine, threshold, W, centre, rgb, alpha, ids,
                counters):
    """Image rows [row0, row1) (see render_row), stored from buffer row row0 - S_ROW0 on,
    with the scratch W of make_work; counters has one row per row rendered. Serial and
    nogil: `render` runs several calls at once, one per thread (see render._rows), each
    thread with its own W."""
    base = int(S.settings[S_ROW0])
    for jj in range(row1 - row0):
        forget_shadows(S, W)
        render_row(S, row0 + jj, row0 + jj - base, n, pov, refine, threshold, W, centre, rgb,
                   alpha, ids, counters[jj])


@internal
def aa_distance(a0, a1, a2, b0, b1, b2):
    """POV-Ray's colour distance for anti-aliasing: sum of channel differences in gamma 2.5."""
    g = 1.0 / AA_GAMMA
    return (abs(max(a0, 0.0) ** g - max(b0, 0.0) ** g) + abs(max(a1, 0.0) ** g - max(b1, 0.0) ** g)
            + abs(max(a2, 0.0) ** g - max(b2, 0.0) ** g))


@internal
def corner_row(S, j, y, W, corners, cnt):
    """Adaptive pass 1: samples at the pixel corners (i, j) of corner-grid row j, stored in
    row y."""
    for i in range(corners.shape[1]):
        r, g, b, a, _ = sample_call(S, float(i), float(j), W, cnt, np.bool_(False))
        corners[y, i, 0], corners[y, i, 1], corners[y, i, 2], corners[y, i, 3] = r, g, b, a


@jit
def corner_rows(S, row0, row1, W, corners, counters):
    """Rows [row0, row1) of the (H + 1) x (W + 1) corner grid, stored from row
    row0 - S_ROW0 on, with the scratch W."""
    base = int(S.settings[S_ROW0])
    for jj in range(row1 - row0):
        forget_shadows(S, W)
        corner_row(S, row0 + jj, row0 + jj - base, W, corners, counters[jj])


@internal
def differ(cache, x0, y0, x1, y1, threshold):
    """Do any two of the square's four corners differ by at least threshold?"""
    xs = (x0, x1, x0, x1)
    ys = (y0, y0, y1, y1)
    for p in range(4):
        for q in range(p + 1, 4):
            a = cache[ys[p], xs[p]]
            b = cache[ys[q], xs[q]]
            if aa_distance(a[0], a[1], a[2], b[0], b[1], b[2]) >= threshold:
                return True
    return False


@internal_alloc
def adaptive_row(S, j, y, depth, threshold, W, corners, rgb, alpha, ids, cnt):
    """Adaptive pass 2 (POV-Ray's method 2) over image row j (buffer row y, its corners in
    corner rows y and y + 1): each pixel square is split
    recursively, down to 2^(depth-1) cells a side, wherever two of its corners differ by
    >= threshold; a leaf is the mean of its corners, a square the mean of its sub-squares."""
    m = 1 << (depth - 1)
    cache = np.full((m + 1, m + 1, 4), np.nan)
    sq = np.empty((4 * depth + 4, 4), np.int64)     # squares to do: x0, y0, size, level
    acc = np.zeros(4)
    for i in range(rgb.shape[1]):
        cache[:, :, :] = np.nan
        for a in (0, m):
            for b in (0, m):
                for k in range(4):
                    cache[b, a, k] = corners[y + b // m, i + a // m, k]
        acc[:] = 0.0
        sq[0, 0], sq[0, 1], sq[0, 2], sq[0, 3] = 0, 0, m, 0
        top = 1
        while top > 0:
            top -= 1
            x0, y0, size, lev = sq[top, 0], sq[top, 1], sq[top, 2], sq[top, 3]
            x1, y1 = x0 + size, y0 + size
            for (cx, cy) in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
                if math.isnan(cache[cy, cx, 0]):
                    r, g, b, a, _ = sample_call(S, i + cx / m, j + cy / m, W, cnt,
                                                  np.bool_(False))
                    cache[cy, cx, 0], cache[cy, cx, 1], cache[cy, cx, 2] = r, g, b
                    cache[cy, cx, 3] = a
            if size > 1 and differ(cache, x0, y0, x1, y1, threshold):
                h = size // 2
                for (ax, ay) in ((x0, y0), (x0 + h, y0), (x0, y0 + h), (x0 + h, y0 + h)):
                    sq[top, 0], sq[top, 1], sq[top, 2], sq[top, 3] = ax, ay, h, lev + 1
                    top += 1
                continue
            wgt = 0.25 ** (lev + 1)
            for (cx, cy) in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
                for k in range(4):
                    acc[k] += wgt * cache[cy, cx, k]
        rgb[y, i, 0], rgb[y, i, 1], rgb[y, i, 2] = acc[0], acc[1], acc[2]
        alpha[y, i] = acc[3]
        ids[y, i] = sample_call(S, i + 0.5, j + 0.5, W, cnt, np.bool_(True))[4]


@jit_alloc
def adaptive_rows(S, row0, row1, depth, threshold, W, corners, rgb, alpha, ids, counters):
    base = int(S.settings[S_ROW0])
    for jj in range(row1 - row0):
        forget_shadows(S, W)
        adaptive_row(S, row0 + jj, row0 + jj - base, depth, threshold, W, corners, rgb, alpha,
                     ids, counters[jj])


def n_counters() -> int:
    return N_COUNTERS
