"""Prisms by their number of edges: whole `whitted render` against POV-Ray on the `prism`
translation, and whitted's render phase against POV-Ray's own trace time.

Each scene is one gear-shaped prism (an outline of N points alternating between radius 1
and 0.8, `scale 1.5`) standing on a checkered plane, a point light, 640x480, no
anti-aliasing. For each N:

  whitted    whole `whitted render --kernel exact` (the scene's own kernel, compiled by one
             untimed run first), median of --runs, and its render phase (`--stats-json`)
  povray     whole `povray` on the translation (`whitted pov`, done once, untimed), median
             of --runs, run in turn with whitted's, and its "Trace Time"; the ratios

    python bench/bench_prism.py                      # 12, 40, 120 edges
    python bench/bench_prism.py --edges 120 --runs 5

Figures in the README come from a run of this on the 2-core machine; both renderers run on
2 threads.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENE = """settings {{ image {w} {h} background rgb <0.2, 0.3, 0.45> }}
camera {{ location <0, 3.5, -5> look_at <0, 0.3, 0> angle 45 }}
light point {{ location <-3, 6, -5> color rgb 1 }}
plane {{ normal y offset 0 material {{ pigment checker {{ rgb 0.75, rgb 0.45 }} }} }}
prism {{ height1 0 height2 0.4 points {{ {points} }}
        pigment rgb <0.8, 0.7, 0.3> finish {{ phong 0.6 }} scale 1.5 }}
"""


def gear(edges: int) -> str:
    pts = []
    for k in range(edges):
        a = 2 * math.pi * k / edges
        r = 1.0 if k % 2 == 0 else 0.8
        pts.append(f"<{r * math.cos(a):.6f}, {r * math.sin(a):.6f}>")
    return ", ".join(pts + pts[:1])


def whitted() -> list[str]:
    return [sys.executable, "-m", "lang.cli"]


def trace_time(stderr: str) -> float:
    m = re.search(r"Trace Time:.*\(([\d.]+) seconds\)", stderr)
    return float(m.group(1)) if m else math.nan


def one(tmp: Path, edges: int, width: int, height: int, runs: int) -> dict:
    folder = tmp / f"p{edges}"
    folder.mkdir()
    (folder / "s.scene").write_text(SCENE.format(w=width, h=height, points=gear(edges)))
    ours = whitted() + ["render", "s.scene", "-o", "ours.png", "--stats-json", "stats.json",
                        "--kernel", "exact"]
    pov = subprocess.run(whitted() + ["pov", "s.scene", "-o", "s.pov"], cwd=folder,
                         capture_output=True, text=True)
    if pov.returncode != 0:
        raise SystemExit(pov.stderr)
    theirs = ["povray", "+Is.pov", "+Otheirs.png", f"+W{width}", f"+H{height}", "-D", "-P",
              "+FN", "-A", "+WT2"]
    subprocess.run(ours, cwd=folder, capture_output=True, check=True)  # its kernel compiled
    w, r, p, t = [], [], [], []
    for _ in range(runs):
        t0 = time.perf_counter()
        subprocess.run(ours, cwd=folder, capture_output=True, check=True)
        w.append(time.perf_counter() - t0)
        r.append(json.loads((folder / "stats.json").read_text())["times"]["render"])
        t0 = time.perf_counter()
        run = subprocess.run(theirs, cwd=folder, capture_output=True, text=True, check=True)
        p.append(time.perf_counter() - t0)
        t.append(trace_time(run.stderr))
    return dict(edges=edges, whitted=statistics.median(w), render=statistics.median(r),
                povray=statistics.median(p), trace=statistics.median(t))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--edges", type=int, nargs="+", default=[12, 40, 120])
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench_prism_") as tmp:
        for n in args.edges:
            r = one(Path(tmp), n, args.width, args.height, args.runs)
            print(f"{r['edges']:>4} edges: whole process whitted {r['whitted']:.2f} s, povray "
                  f"{r['povray']:.2f} s, ratio {r['whitted'] / r['povray']:.2f}; render "
                  f"{r['render']:.2f} s against POV-Ray's trace {r['trace']:.2f} s, ratio "
                  f"{r['render'] / r['trace']:.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
