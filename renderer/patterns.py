"""Pattern lookups that do not depend on the kernel's features: image-map texels (nearest
and bilinear, repeating or once) and gradient colour maps. Compiled once, shared by every
kernel."""

from __future__ import annotations

import math

import numpy as np

from renderer.config import jit, CHECKER_BIAS
from renderer.image import TEX_FLOAT, TEX_SRGB8
from renderer.pack import PG_DIR

GRADIENT_WRAP = 1.00001  # POV-Ray's Evaluate_TPat modulus for ramp patterns


@jit
def fmod(x, y):
    """C's fmod (the result has the sign of x); Numba has no math.fmod."""
    return x - y * math.trunc(x / y)


@jit
def texel(S, tex, x, y):
    """Texel (x, y) of texture `tex` as (r, g, b, filter 0, transmit 1 - alpha), linear:
    float32 as stored, or 8-bit values through image.texel_tables (at the start of tex_data;
    see pack.texture_arrays)."""
    off, w, encoding = S.tex_info[tex, 0], S.tex_info[tex, 1], S.tex_info[tex, 3]
    k = off + (y * w + x) * 4
    f = S.tex_data.view(np.float32)
    if encoding == TEX_FLOAT:
        return (float(f[k]), float(f[k + 1]), float(f[k + 2]), 0.0, 1.0 - float(f[k + 3]))
    b = S.tex_data
    c = 0 if encoding == TEX_SRGB8 else 256
    return (float(f[c + b[k]]), float(f[c + b[k + 1]]), float(f[c + b[k + 2]]), 0.0,
            1.0 - float(f[256 + b[k + 3]]))


@jit
def image_color(S, tex, flags, q):
    """Planar image map onto the unit square of x-y, top row at y = 1, repeating unless
    `once` (then clear outside)."""
    u, v = q[0], q[1]
    if (flags & 2) and not (0.0 <= u < 1.0 and 0.0 <= v < 1.0):
        return (1.0, 1.0, 1.0, 0.0, 1.0)
    w, h = S.tex_info[tex, 1], S.tex_info[tex, 2]
    u -= math.floor(u)
    v -= math.floor(v)
    if not (flags & 1):
        x = min(int(u * w + CHECKER_BIAS), w - 1)
        y = min(int((1.0 - v) * h + CHECKER_BIAS), h - 1)
        return texel(S, tex, x, y)
    fx, fy = u * w - 0.5, (1.0 - v) * h - 0.5
    x0, y0 = math.floor(fx), math.floor(fy)
    ax, ay = fx - x0, fy - y0
    if flags & 2:  # once: POV-Ray takes the edge texel instead of wrapping around
        xa, xb = min(max(int(x0), 0), w - 1), min(max(int(x0 + 1), 0), w - 1)
        ya, yb = min(max(int(y0), 0), h - 1), min(max(int(y0 + 1), 0), h - 1)
    else:
        xa, xb = int(x0) % w, int(x0 + 1) % w
        ya, yb = int(y0) % h, int(y0 + 1) % h
    c00, c10 = texel(S, tex, xa, ya), texel(S, tex, xb, ya)
    c01, c11 = texel(S, tex, xa, yb), texel(S, tex, xb, yb)
    return ((1 - ay) * ((1 - ax) * c00[0] + ax * c10[0]) + ay * ((1 - ax) * c01[0] + ax * c11[0]),
            (1 - ay) * ((1 - ax) * c00[1] + ax * c10[1]) + ay * ((1 - ax) * c01[1] + ax * c11[1]),
            (1 - ay) * ((1 - ax) * c00[2] + ax * c10[2]) + ay * ((1 - ax) * c01[2] + ax * c11[2]),
            0.0,
            (1 - ay) * ((1 - ax) * c00[4] + ax * c10[4]) + ay * ((1 - ax) * c01[4] + ax * c11[4]))


@jit
def gradient_color(S, node, q):
    g = S.pig_f
    r = q[0] * g[node, PG_DIR] + q[1] * g[node, PG_DIR + 1] + q[2] * g[node, PG_DIR + 2]
    if r > 1.0:
        r = fmod(r, 1.0)
    r = fmod(r, GRADIENT_WRAP)
    if r < 0.0:
        r -= math.floor(r)
    a, n = S.pig_i[node, 1], S.pig_i[node, 2]
    m = S.cmap
    if r <= m[a, 0]:
        k = a
    elif r >= m[a + n - 1, 0]:
        k = a + n - 1
    else:
        k = a + 1
        while m[k, 0] < r:
            k += 1
        span = m[k, 0] - m[k - 1, 0]
        f = (r - m[k - 1, 0]) / span if span > 0.0 else 0.0
        a0, a1 = k - 1, k  # all five channels interpolate linearly (Search_Blend_Map)
        return (m[a0, 1] + f * (m[a1, 1] - m[a0, 1]), m[a0, 2] + f * (m[a1, 2] - m[a0, 2]),
                m[a0, 3] + f * (m[a1, 3] - m[a0, 3]), m[a0, 4] + f * (m[a1, 4] - m[a0, 4]),
                m[a0, 5] + f * (m[a1, 5] - m[a0, 5]))
    return (m[k, 1], m[k, 2], m[k, 3], m[k, 4], m[k, 5])
