"""Instanced meshes: N placements of one mesh (`object pot = mesh { file ... }`, then N
`use pot { rotate ... translate ... pigment ... }`), whitted against POV-Ray on the
translation, and against the same placements written as N separate meshes (which whitted
expands: each one's triangles packed into world space). With --union, the object placed is
a union of eight primitives of six kinds (a toy) instead of a mesh, and the expanded form
writes the union out in each placement.

The mesh is the Utah teapot from ../shared/meshes/ (6,320 triangles) where that folder is
present, else a generated sphere of about as many. For each N, whole process at --width x
--height (warm kernel cache: one untimed run of each form first), median of --runs, run in
turn, with each process's peak memory:

  instanced   whitted render of the `use` form
  expanded    whitted render of N separate meshes (only while N x triangles is within the
              scene limit of 1,000,000 primitives; beyond it whitted refuses the file)
  povray      povray on `whitted pov` of the `use` form (the mesh2 #declared once)

    python bench/bench_instances.py                    # N = 10, 100, 1000, 10000
    python bench/bench_instances.py --counts 100 --runs 1
    python bench/bench_instances.py --union            # the toy, N = 10 ... 10000

Both renderers run on 2 threads.
"""

from __future__ import annotations

import argparse
import os
import json
import random
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_mesh import sphere_obj  # noqa: E402
from bench_parse import peak_rss_mb, whitted_command  # noqa: E402

TEAPOT = ROOT.parent / "shared" / "meshes" / "teapot.obj"
LIMIT = 1_000_000  # lang.build.MAX_EXPANDED_PRIMITIVES


TOY = """union {
  sphere { center <0, 1.1, 0> radius 0.45 }
  box { corner1 <-0.5, 0.01, -0.5> corner2 <0.5, 0.6, 0.5> rotate <0, 30, 0>
        material { pigment rgb <0.9, 0.8, 0.2> finish { phong 0.6 } } }
  cylinder { base <0, 0.62, 0> cap <0, 0.72, 0> radius 0.3 scale <1.2, 1, 0.8> }
  torus { major 0.35 minor 0.08 translate <0, 1.6, 0> }
  cone { base <0.6, 0.01, 0> base_radius 0.2 cap <0.6, 0.5, 0> cap_radius 0.05 }
  cone { base <-0.6, 0.01, 0> base_radius 0.2 cap <-0.6, 0.5, 0> cap_radius 0.05 }
  disc { center <0, 0.75, 0> normal y radius 0.35 }
  sphere { center <0, 1.1, -0.4> radius 0.12 material { pigment rgb 0.1 } }
}"""


def scene_text(mesh: str | None, n: int, instanced: bool, seed: int = 1) -> str:
    """N placements on a square grid, each turned and coloured at random (mesh None: the
    toy union)."""
    rng = random.Random(seed)
    side = max(1, round(n ** 0.5 + 0.4999))
    span = 4.0 * side
    lines = [f"camera {{ location <0, {0.55 * span + 6:.1f}, {-(0.9 * span + 8):.1f}> "
             "look_at <0, 0, 0> angle 50 }",
             f"light point {{ location <{span:.1f}, {2 * span + 10:.1f}, {-span:.1f}> color rgb 1 }}",
             "plane { normal y offset 0 pigment { color rgb 0.8 } }"]
    if instanced:
        lines.append(f'object pot = mesh {{ file "{mesh}" }}' if mesh else f"object pot = {TOY}")
    for k in range(n):
        x, z = (k % side - side / 2) * 4.0, (k // side - side / 2) * 4.0
        place = (f"rotate <0, {rng.uniform(0, 360):.1f}, 0> translate <{x:.1f}, 0, {z:.1f}> "
                 f"pigment {{ color rgb <{rng.random():.2f}, {rng.random():.2f}, "
                 f"{rng.random():.2f}> }}")
        lines.append(f"use pot {{ {place} }}" if instanced else
                     f'mesh {{ file "{mesh}" {place} }}' if mesh else
                     f"{TOY[:-1]} {place} }}")
    return "\n".join(lines) + "\n"


def measure(cmd: list[str], cwd: Path, runs: int, stats: Path | None = None):
    """(median wall, peak MB, median phase times or None) over `runs` runs (one warm-up)."""
    wall, peak, code = peak_rss_mb(cmd, cwd)
    if code != 0:
        return None
    walls, peaks, phases = [], [], {}
    for _ in range(runs):
        wall, peak, code = peak_rss_mb(cmd, cwd)
        walls.append(wall)
        peaks.append(peak)
        if stats is not None:
            for k, v in json.loads(stats.read_text())["times"].items():
                phases.setdefault(k, []).append(v)
    return (statistics.median(walls), max(peaks),
            {k: statistics.median(v) for k, v in phases.items()} or None)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--counts", type=int, nargs="+", default=[10, 100, 1000, 10000])
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--union", action="store_true", help="place a union of primitives")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_instances_") as tmp:
        tmp = Path(tmp)
        if args.union:
            mesh, triangles, what = None, 8, "a union of 8 primitives"
        elif TEAPOT.is_file():
            mesh, triangles = str(TEAPOT), sum(1 for line in open(TEAPOT) if line.startswith("f "))
            what = "the Utah teapot"
        else:
            mesh, triangles = str(tmp / "sphere.obj"), sphere_obj(tmp / "sphere.obj", 6320)
            what = "a generated sphere"
        print(f"{what}, {triangles:,} {'primitives' if args.union else 'triangles'}; "
              f"{args.width}x{args.height}, whole process, "
              f"median of {args.runs} in turn; peak memory of each process")
        size = ["--width", str(args.width), "--height", str(args.height)]
        for n in args.counts:
            (tmp / "inst.scene").write_text(scene_text(mesh, n, True))
            (tmp / "flat.scene").write_text(scene_text(mesh, n, False))
            pov = subprocess.run(whitted_command() + ["pov", "inst.scene", "-o", "inst.pov"]
                                 + size, cwd=tmp, capture_output=True, text=True)
            if pov.returncode != 0:
                sys.stderr.write(pov.stderr[-2000:])
                return 1
            ours = whitted_command() + ["render", "inst.scene", "-o", "inst.png", *size,
                                        "--stats-json", "inst.json"]
            flat = whitted_command() + ["render", "flat.scene", "-o", "flat.png", *size]
            theirs = ["povray", "+Iinst.pov", "+Otheirs.png", f"+W{args.width}",
                      f"+H{args.height}", "-D", "-P", "-V", "+FN", "-A", "+WT2"]
            for cmd in (ours, flat):  # each scene's own kernel compiled first (see measure)
                subprocess.run(cmd + ["--kernel", "exact"], cwd=tmp, capture_output=True,
                               env=dict(os.environ, WHITTED_SERVER="0"))
            a = measure(ours, tmp, args.runs, tmp / "inst.json")
            c = measure(theirs, tmp, args.runs)
            b = measure(flat, tmp, args.runs) if n * triangles <= LIMIT else None
            if a is None or c is None:
                print(f"N = {n}: a render failed")
                return 1
            phases = ", ".join(f"{k} {v:.2f}" for k, v in a[2].items())
            flat_s = (f"expanded {b[0]:.2f} s, {b[1]:.0f} MB" if b else
                      f"expanded refused ({n * triangles:,} triangles > {LIMIT:,})")
            print(f"N = {n:>6,} ({n * triangles:>11,} primitives placed): instanced "
                  f"{a[0]:.2f} s, {a[1]:.0f} MB ({phases}); {flat_s}; povray {c[0]:.2f} s, "
                  f"{c[1]:.0f} MB; ratio instanced/povray {a[0] / c[0]:.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
