"""Benchmark: what generality costs. whitted's kernel against a Whitted kernel written by hand
for the classic scene alone (bench_classic.SCENE: constants in the code, no scene arrays, no
material or light loops, no interior lists, no statistics), in the same run, one thread.

Both trace the same rays (the ray counts are printed, and must match) with the same
arithmetic for the sphere test, the offsets and the shading, and give the same image (the
largest difference is printed). The hand-written time is a floor for the general kernel on
this scene: the ratio says how far the general kernel is from it.

    python bench/bench_floor.py [--width 640] [--runs 5]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numba  # noqa: F401  (before colour-science anywhere: see DEVELOPERS.md)
import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_classic import SCENE  # noqa: E402

from renderer.optics import power  # noqa: E402  (whitted's finish exponents, the same way)

INF = math.inf
OFFSET_REL = 1e-13       # as renderer.config.OFFSET_REL
SHADOW_TOLERANCE = 1e-3  # as renderer.config.SHADOW_TOLERANCE
MAX_DISTANCE = 1e7       # as renderer.config.MAX_DISTANCE
EPSILON = 1e-10          # POV-Ray's N.L cut, as renderer.config.EPSILON
CHECKER_BIAS = 1e-10     # as renderer.config.CHECKER_BIAS
MAX_LEVEL = 5
LIGHT = (-6.0, 10.0, -8.0)
MIRROR_C, GLASS_C = (-1.1, 1.0, 1.2), (0.9, 1.0, -0.4)
FLOOR, MIRROR, GLASS = 0, 1, 2
JIT = dict(error_model="numpy", cache=True, nogil=True)


@njit(**JIT)
def sphere(o, d, c, r):
    """Haines' test with stable roots, as renderer.intersect.sphere_hits."""
    f0, f1, f2 = o[0] - c[0], o[1] - c[1], o[2] - c[2]
    a = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    ia = 1.0 / a
    b = f0 * d[0] + f1 * d[1] + f2 * d[2]
    k = b * ia
    v0, v1, v2 = f0 - k * d[0], f1 - k * d[1], f2 - k * d[2]
    disc = a * (r * r - (v0 * v0 + v1 * v1 + v2 * v2))
    if not disc >= 0.0:
        return INF, INF
    cc = f0 * f0 + f1 * f1 + f2 * f2 - r * r
    q = -(b + math.copysign(math.sqrt(disc), b))
    t0, t1 = q * ia, cc / q
    return (t0, t1) if t0 <= t1 else (t1, t0)


@njit(**JIT)
def closest(o, d, tmax):
    best, obj = tmax, -1
    if d[1] != 0.0:
        t = -o[1] / d[1]
        if 0.0 < t < best:
            best, obj = t, FLOOR
    for which, c in ((MIRROR, MIRROR_C), (GLASS, GLASS_C)):
        t0, t1 = sphere(o, d, c, 1.0)
        if 0.0 < t0 < best:
            best, obj = t0, which
        elif 0.0 < t1 < best:
            best, obj = t1, which
    return best, obj


@njit(**JIT)
def offset(P, ng, toward):
    """P moved off its surface, as renderer's offset_point: the floor is the scene's unit
    (1) + the camera's largest coordinate (6)."""
    eps = OFFSET_REL * (7.0 + max(abs(P[0]), max(abs(P[1]), abs(P[2]))))
    if ng[0] * toward[0] + ng[1] * toward[1] + ng[2] * toward[2] < 0.0:
        eps = -eps
    return (P[0] + ng[0] * eps, P[1] + ng[1] * eps, P[2] + ng[2] * eps)


@njit(**JIT)
def render(w, h, out, stack):
    loc = (0.0, 1.6, -6.0)
    dz = (0.0 - loc[0], 0.8 - loc[1], 0.0 - loc[2])
    n = math.sqrt(dz[0] ** 2 + dz[1] ** 2 + dz[2] ** 2)
    dz = (dz[0] / n, dz[1] / n, dz[2] / n)
    # POV-Ray's look_at: right = sky x direction, up = direction x right; angle 50 horizontal.
    rt = (dz[2], 0.0, -dz[0])
    n = math.sqrt(rt[0] ** 2 + rt[2] ** 2)
    rt = (rt[0] / n, 0.0, rt[2] / n)
    up = (dz[1] * rt[2] - dz[2] * rt[1], dz[2] * rt[0] - dz[0] * rt[2],
          dz[0] * rt[1] - dz[1] * rt[0])
    rl = w / h
    dl = 0.5 * rl / math.tan(math.radians(25.0))
    rays = 0
    for j in range(h):
        for i in range(w):
            acc = (0.0, 0.0, 0.0)
            for s in range(9):  # method 1 with n = 3: the grid, its middle (the centre) twice
                x0 = (i + (s // 3 + 0.5) / 3) / w - 0.5
                y0 = 0.5 - (j + (s % 3 + 0.5) / 3) / h
                d = (dz[0] * dl + rt[0] * rl * x0 + up[0] * y0,
                     dz[1] * dl + rt[1] * rl * x0 + up[1] * y0,
                     dz[2] * dl + rt[2] * rl * x0 + up[2] * y0)
                n = 1.0 / math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
                stack[0, 0], stack[0, 1], stack[0, 2] = loc
                stack[0, 3], stack[0, 4], stack[0, 5] = d[0] * n, d[1] * n, d[2] * n
                stack[0, 6], stack[0, 7], stack[0, 8] = 1.0, 1.0, 1.0
                stack[0, 9], stack[0, 10] = 0.0, 0.0  # level, inside the glass
                sp = 1
                c0 = c1 = c2 = 0.0
                while sp > 0:
                    sp -= 1
                    o = (stack[sp, 0], stack[sp, 1], stack[sp, 2])
                    d = (stack[sp, 3], stack[sp, 4], stack[sp, 5])
                    wr, wg, wb = stack[sp, 6], stack[sp, 7], stack[sp, 8]
                    level, inside = int(stack[sp, 9]) + 1, stack[sp, 10]
                    rays += 1
                    t, p = closest(o, d, MAX_DISTANCE)
                    if p < 0:
                        c0 += wr * 0.35
                        c1 += wg * 0.55
                        c2 += wb * 0.9
                        continue
                    P = (o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2])
                    if p == FLOOR:
                        ng = (0.0, 1.0, 0.0)
                        v = (math.floor(P[0] + CHECKER_BIAS) + math.floor(P[1] + CHECKER_BIAS)
                             + math.floor(P[2] + CHECKER_BIAS))
                        pig = (0.95, 0.95, 0.2) if int(v) & 1 else (0.9, 0.1, 0.1)
                        amb, dif, phong, size, refl = 0.1, 0.8, 0.0, 1.0, 0.0
                    else:
                        c = MIRROR_C if p == MIRROR else GLASS_C
                        q = (P[0] - c[0], P[1] - c[1], P[2] - c[2])
                        lq = 1.0 / math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2)
                        ng = (q[0] * lq, q[1] * lq, q[2] * lq)
                        P = (c[0] + ng[0], c[1] + ng[1], c[2] + ng[2])  # re-projected
                        if p == MIRROR:
                            pig, amb, dif = (0.05, 0.05, 0.05), 0.0, 0.1
                            phong, size, refl = 1.0, 80.0, 0.9
                        else:
                            pig, amb, dif = (1.0, 1.0, 1.0), 0.0, 0.0
                            phong, size, refl = 1.0, 120.0, -1.0
                    dn = ng[0] * d[0] + ng[1] * d[1] + ng[2] * d[2]
                    N = (-ng[0], -ng[1], -ng[2]) if dn > 0.0 else ng
                    c0 += wr * pig[0] * amb
                    c1 += wg * pig[1] * amb
                    c2 += wb * pig[2] * amb
                    to = (LIGHT[0] - P[0], LIGHT[1] - P[1], LIGHT[2] - P[2])
                    dist = math.sqrt(to[0] ** 2 + to[1] ** 2 + to[2] ** 2)
                    L = (to[0] * (1.0 / dist), to[1] * (1.0 / dist), to[2] * (1.0 / dist))
                    cl = N[0] * L[0] + N[1] * L[1] + N[2] * L[2]
                    if cl >= EPSILON:
                        rays += 1
                        _, blocker = closest(offset(P, ng, L), L, dist - SHADOW_TOLERANCE)
                        if blocker != MIRROR:  # the glass (filter 1) lets all light through
                            k = cl * dif * (0.0 if p == GLASS else 1.0)
                            c0 += wr * pig[0] * k
                            c1 += wg * pig[1] * k
                            c2 += wb * pig[2] * k
                            if phong > 0.0:
                                dn = d[0] * N[0] + d[1] * N[1] + d[2] * N[2]
                                R = (d[0] - 2 * dn * N[0], d[1] - 2 * dn * N[1],
                                     d[2] - 2 * dn * N[2])
                                cr = R[0] * L[0] + R[1] * L[1] + R[2] * L[2]
                                if cr > 0.0:
                                    hl = phong * power(cr, size)
                                    c0 += wr * hl
                                    c1 += wg * hl
                                    c2 += wb * hl
                    if level >= MAX_LEVEL or p == FLOOR:
                        continue
                    cosi = min(1.0, -(d[0] * N[0] + d[1] * N[1] + d[2] * N[2]))
                    R = (d[0] + 2 * cosi * N[0], d[1] + 2 * cosi * N[1], d[2] + 2 * cosi * N[2])
                    n = 1.0 / math.sqrt(R[0] ** 2 + R[1] ** 2 + R[2] ** 2)
                    R = (R[0] * n, R[1] * n, R[2] * n)
                    if p == GLASS:
                        refl = 0.04 + 0.96 * (1.0 - cosi) ** 5  # reflection {0.04, 1 falloff 5}
                        eta = 1.0 / 1.5 if inside == 0.0 else 1.5
                        k2 = 1.0 - eta * eta * (1.0 - cosi * cosi)
                        if k2 >= 0.0:  # (no total internal reflection in a sphere)
                            tt = eta * cosi - math.sqrt(k2)
                            T = (eta * d[0] + tt * N[0], eta * d[1] + tt * N[1],
                                 eta * d[2] + tt * N[2])
                            ft = 1.0 - refl  # conserve_energy
                            stack[sp, 0], stack[sp, 1], stack[sp, 2] = offset(P, ng, T)
                            stack[sp, 3], stack[sp, 4], stack[sp, 5] = T
                            stack[sp, 6], stack[sp, 7], stack[sp, 8] = wr * ft, wg * ft, wb * ft
                            stack[sp, 9], stack[sp, 10] = level, 1.0 - inside
                            sp += 1
                    stack[sp, 0], stack[sp, 1], stack[sp, 2] = offset(P, ng, R)
                    stack[sp, 3], stack[sp, 4], stack[sp, 5] = R
                    stack[sp, 6], stack[sp, 7], stack[sp, 8] = wr * refl, wg * refl, wb * refl
                    stack[sp, 9], stack[sp, 10] = level, inside
                    sp += 1
                k = 2.0 if s == 4 else 1.0
                acc = (acc[0] + k * c0, acc[1] + k * c1, acc[2] + k * c2)
            out[j, i, 0], out[j, i, 1], out[j, i, 2] = acc[0] / 10, acc[1] / 10, acc[2] / 10
    return rays


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--runs", type=int, default=5, help="runs of each (best is kept)")
    a = ap.parse_args(argv)
    w, h = a.width, a.width * 9 // 16
    from lang.build import build_scene
    import renderer

    scene = build_scene(SCENE)
    renderer.render(scene, width=8, height=4, threads=1)  # load (or compile) the kernel
    out = np.zeros((h, w, 3))
    stack = np.zeros((64, 11))
    render(8, 4, out[:4, :8], stack)
    ours, floor = INF, INF
    for _ in range(a.runs):  # alternating, so both see the same machine load
        t = time.perf_counter()
        img = renderer.render(scene, width=w, height=h, threads=1)
        ours = min(ours, time.perf_counter() - t)
        t = time.perf_counter()
        rays = render(w, h, out, stack)
        floor = min(floor, time.perf_counter() - t)
    our_rays = sum(img.stats["rays"].values())
    diff = np.abs(img.rgb - out).max()
    print(f"classic scene {w}x{h}, method 1 with n = 3, one thread, best of {a.runs}")
    print(f"whitted render()        {ours:7.3f} s   {our_rays:>12,} rays")
    print(f"hand-written kernel     {floor:7.3f} s   {rays:>12,} rays")
    print(f"ratio whitted / hand-written: {ours / floor:.2f}; largest pixel difference "
          f"{diff:.4f}, pixels differing by > 0.004: "
          f"{100 * np.mean(np.abs(img.rgb - out).max(axis=2) > 0.004):.4f} %")
    return 0 if rays == our_rays else 1


if __name__ == "__main__":
    sys.exit(main())
