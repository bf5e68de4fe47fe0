"""Benchmark: the classic scene (a glass ball and a mirror ball over a checkered plane, one
light) at 1920x1080, rendered by whitted and by POV-Ray 3.7 in the same run.

Both use every core (POV-Ray +WT<n>, whitted --threads n) and the same anti-aliasing:
POV-Ray's method 1 on every pixel, centre plus a 3x3 grid, no jitter (+A0.0 +AM1 +R3 -J),
which is whitted's `antialias { method pov samples 3 }`. Prints whole-process and
render-only times, their ratios and rays per second.

    python bench/bench_classic.py [--width 1920 --height 1080] [--cold] [--runs 1]

`--cold` also times a run with an empty kernel cache (a fresh WHITTED_CACHE_DIR; Numba's
cache of the static modules under renderer/__pycache__ stays, as in an installed package).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENE = """\
settings {
  image 1920 1080
  antialias { method pov  samples 3 }
  max_trace_level 5
  background rgb <0.35, 0.55, 0.9>
}
camera { location <0, 1.6, -6>  look_at <0, 0.8, 0>  angle 50 }
light point { location <-6, 10, -8>  color rgb 1 }
material glass {
  pigment rgbf <1, 1, 1, 1>
  finish { ambient 0  diffuse 0  phong 1  phong_size 120  reflection { 0.04, 1  falloff 5 }
           conserve_energy }
  interior { ior 1.5 }
}
material mirror {
  pigment rgb 0.05
  finish { ambient 0  diffuse 0.1  phong 1  phong_size 80  reflection 0.9 }
}
plane {
  normal y  offset 0
  material { pigment checker { rgb <0.9, 0.1, 0.1>, rgb <0.95, 0.95, 0.2> }
             finish { ambient 0.1  diffuse 0.8 } }
}
sphere { center <-1.1, 1, 1.2>  radius 1  material mirror }
sphere { center <0.9, 1, -0.4>  radius 1  material glass }
"""

# The same scene in POV-Ray 3.7 SDL, by hand.
SDL = """\
#version 3.7;
global_settings { assumed_gamma 1.0  max_trace_level 5  adc_bailout 1/255  ambient_light rgb 1 }
background { rgb <0.35, 0.55, 0.9> }
camera { perspective  right x*{W}/{H}  up y  angle 50  location <0, 1.6, -6>  look_at <0, 0.8, 0> }
light_source { <-6, 10, -8>, rgb 1 }
plane { y, 0
  texture { pigment { checker rgb <0.9, 0.1, 0.1>, rgb <0.95, 0.95, 0.2> }
            finish { ambient 0.1 diffuse 0.8 phong 0 specular 0 } } }
sphere { <-1.1, 1, 1.2>, 1
  texture { pigment { rgb 0.05 }
            finish { ambient 0 diffuse 0.1 phong 1 phong_size 80 reflection { 0.9 } } } }
sphere { <0.9, 1, -0.4>, 1
  texture { pigment { rgbf <1, 1, 1, 1> }
            finish { ambient 0 diffuse 0 phong 1 phong_size 120
                     reflection { 0.04, 1 falloff 5 } conserve_energy } }
  interior { ior 1.5 } }
"""


def run_whitted(scene: Path, out: Path, w: int, h: int, threads: int, env=None):
    stats = out.with_suffix(".json")
    cmd = [sys.executable, "-m", "lang.cli", "render", str(scene), "-o", str(out),
           "--width", str(w), "--height", str(h), "--threads", str(threads), "--quiet",
           "--stats-json", str(stats)]
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t
    if r.returncode != 0:
        raise SystemExit(f"whitted failed:\n{r.stderr}")
    return wall, json.loads(stats.read_text())


def run_povray(pov: Path, out: Path, w: int, h: int, threads: int):
    cmd = ["povray", f"+I{pov.name}", f"+O{out.name}", f"+W{w}", f"+H{h}", "-D", "+FN8",
           "+A0.0", "+AM1", "+R3", "-J", f"+WT{threads}", "-GR", "-V", "+Q9"]
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=pov.parent)
    wall = time.perf_counter() - t
    if r.returncode != 0:
        raise SystemExit(f"povray failed:\n{r.stderr[-2000:]}")
    m = re.search(r"Render Time:.*?\(\s*([\d.]+) seconds\)", r.stderr, re.S)
    render = float(m.group(1)) if m else float("nan")
    rays = 0
    for key in ("Camera rays", "Shadow Ray Tests", "Reflected Rays", "Refracted Rays",
                "Transmitted Rays"):
        mm = re.search(re.escape(key) + r":\s*([\d,]+)", r.stderr)
        if mm:
            rays += int(mm.group(1).replace(",", ""))
    return wall, render, rays


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--width", type=int, default=1920)
    ap.add_argument("--height", type=int, default=1080)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 2)
    ap.add_argument("--runs", type=int, default=1, help="warm runs of each (best is kept)")
    ap.add_argument("--cold", action="store_true", help="also time an empty kernel cache")
    a = ap.parse_args(argv)
    if shutil.which("povray") is None:
        print("povray is not installed", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="whitted-bench-") as tmp:
        tmp = Path(tmp)
        scene = tmp / "classic.scene"
        scene.write_text(SCENE)
        pov = tmp / "classic.pov"
        pov.write_text(SDL.replace("{W}", str(a.width)).replace("{H}", str(a.height)))
        print(f"classic scene {a.width}x{a.height}, {a.threads} threads, "
              f"AA method 1 on every pixel (+A0.0 +AM1 +R3 -J)")
        cold_wall = None
        if a.cold:
            env = dict(os.environ, WHITTED_CACHE_DIR=str(tmp / "cold-cache"))
            cold_wall, st = run_whitted(scene, tmp / "cold.png", a.width, a.height, a.threads,
                                        env)
            print(f"whitted, empty kernel cache: whole process {cold_wall:7.2f} s "
                  f"(compile {st['times']['compile']:.2f} s, render {st['times']['render']:.2f} s)")
        run_whitted(scene, tmp / "warmup.png", 64, 36, a.threads)  # fill the kernel cache
        best_w = None
        for _ in range(a.runs):
            wall, st = run_whitted(scene, tmp / "ours.png", a.width, a.height, a.threads)
            if best_w is None or wall < best_w[0]:
                best_w = (wall, st)
        best_p = None
        for _ in range(a.runs):
            res = run_povray(pov, tmp / "pov.png", a.width, a.height, a.threads)
            if best_p is None or res[0] < best_p[0]:
                best_p = res
        wall, st = best_w
        p_wall, p_render, p_rays = best_p
        rays = sum(v for k, v in st["rays"].items() if k != "total_internal_reflections")
        render = st["times"]["render"]
        print(f"{'':24}{'whole process':>15}{'render only':>14}{'rays/s':>14}")
        print(f"{'whitted (warm cache)':24}{wall:>13.2f} s{render:>12.2f} s"
              f"{rays / render:>14,.0f}")
        print(f"{'POV-Ray 3.7':24}{p_wall:>13.2f} s{p_render:>12.2f} s"
              f"{(p_rays / p_render if p_rays and p_render else float('nan')):>14,.0f}")
        print(f"{'ratio whitted/POV-Ray':24}{wall / p_wall:>15.3f}{render / p_render:>14.3f}")
        print(f"whitted: {st['samples']:,} samples, {rays:,} rays; "
              f"features: {', '.join(st['features'])}")
        print("target: whole process <= 1/3 of POV-Ray's: "
              + ("met" if wall <= p_wall / 3 else "NOT met"))
        if cold_wall is not None:
            print("target: empty kernel cache under 15 s: "
                  + ("met" if cold_wall < 15.0 else "NOT met"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
