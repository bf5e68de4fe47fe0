"""Getting a large scene in: how fast does a .scene file go through lang.parse_file, and the
whole `whitted render` of it against POV-Ray?

Generates a scene of N objects, writes it to a temporary file, times `lang.parse_file` on it
(best of --repeat runs), then runs `whitted check` on it once as a separate process for a
wall-clock figure that includes interpreter start-up and imports, and its peak memory (its
bytes per object: over the peak of the same command on the scene's first object alone).
Two forms of scene (--form):

  mixed    spheres, boxes and cylinders in a grid, each with a named material, most with a
           transform, sizes from `let` values and expressions (the default)
  spheres  one sphere a line, literal numbers, a material of its own each: what an exporter
           writes, and the form of the scale targets ("100k spheres written out one per line")

With --render it also times the whole `whitted render` at 320x240 (warm kernel cache: one
untimed run first; its parse, pack and render phases from --stats-json; peak memory; each
run a process of its own, WHITTED_SERVER=0, so that its memory is counted) and
`povray` on the scene's translation (`whitted pov`, done once, untimed), in turn, --runs
times each, and prints the medians and their ratio.

    python bench/bench_parse.py                           # 100,000 mixed objects
    python bench/bench_parse.py --form spheres --render   # the scale target, against POV-Ray
    python bench/bench_parse.py --objects 20000 --profile # also cProfile one parse
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import random
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

MATERIALS = """\
material paint { pigment rgb <0.8, 0.3, 0.2>  finish { ambient 0.1  diffuse 0.7  phong 0.4  phong_size 40 } }
material blue  = paint { pigment rgb <0.2, 0.3, 0.8> }
material green = paint { pigment rgb <0.2, 0.7, 0.3> }
material matte = paint { finish { phong 0 } }
material chrome { pigment rgb 0.6  finish { ambient 0  diffuse 0.1  phong 1  phong_size 200  reflection 0.8 } }
material glass {
  pigment  rgbf <1, 1, 1, 0.95>
  finish   { ambient 0  diffuse 0  phong 1  phong_size 120  reflection { 0, 1  fresnel }  conserve_energy }
  interior { ior 1.5 }
}
material tiles { pigment checker { rgb 0.9, rgb 0.2  scale 0.5 }  finish { ambient 0.1  diffuse 0.7 } }
"""
MATERIAL_NAMES = ("paint", "blue", "green", "matte", "chrome", "glass", "tiles")


def generate(n: int, seed: int = 1) -> str:
    """A scene with n objects: a header (settings, camera, lights, lets, materials) and
    n lines, one object each, deterministic for a given seed."""
    rng = random.Random(seed)
    out = [
        f"// bench_parse.py: {n} objects, seed {seed}",
        "settings { image 320 240  antialias 3  max_trace_level 6  background rgb <0.3, 0.4, 0.6> }",
        "camera { location <0, 40, -120>  look_at <0, 0, 0>  angle 60 }",
        "light point { location <-50, 100, -80>  color rgb 1 }",
        "light spot { location <0, 80, 0>  point_at <0, 0, 0>  radius 20  falloff 30 }",
        "let R = 0.3",
        "let H = 0.8",
        "let S = 1.5",
        "let lift = <0, 0.01, 0>",
        MATERIALS,
        "plane { normal y  offset 0  material tiles }",
    ]
    side = max(1, int(n ** 0.5))
    for i in range(n):
        gx, gz = i % side - side // 2, i // side - side // 2
        x, z = gx * 1.5, gz * 1.5
        mat = MATERIAL_NAMES[rng.randrange(len(MATERIAL_NAMES))]
        kind = i % 3
        tr = rng.random()
        if tr < 0.4:
            t = f"  rotate <0, {rng.randrange(360)}, 0>  translate <{x:g}, 0, {z:g}>"
        elif tr < 0.8:
            t = f"  translate <{x:g}, 0, {z:g}> + lift"
        else:
            t = f"  scale <1, {1 + rng.random():.3f}, 1>  translate <{x:g}, 0, {z:g}>"
        if kind == 0:
            out.append(f"sphere {{ center <0, R, 0>  radius R * {0.5 + rng.random():.3f}"
                       f"{t}  material {mat} }}")
        elif kind == 1:
            out.append(f"box {{ corner1 <-R, 0, -R>  corner2 <R, H * {0.5 + rng.random():.3f}, R>"
                       f"{t}  material {mat} }}")
        else:
            over = "  finish { phong 0.9 }" if rng.random() < 0.1 and mat != "glass" else ""
            out.append(f"cylinder {{ base <0, 0, 0>  cap <0, H * S, 0>  radius R / 2"
                       f"{t}  material {mat}{over} }}")
    return "\n".join(out) + "\n"


def generate_spheres(n: int, seed: int = 1) -> str:
    """n spheres, one a line, with literal centres, radii and colours."""
    rng = random.Random(seed)
    out = [f"// bench_parse.py --form spheres: {n} spheres, seed {seed}",
           "settings { image 320 240 }",
           "camera { location <0, 40, -120> look_at <0, 0, 0> angle 60 }",
           "light point { location <-50, 100, -80> }"]
    for _ in range(n):
        c = ", ".join(f"{rng.uniform(-50, 50):.3f}" for _ in range(3))
        rgb = ", ".join(f"{rng.random():.3f}" for _ in range(3))
        out.append(f"sphere {{ center <{c}> radius {rng.uniform(0.1, 0.5):.3f} "
                   f"material {{ pigment rgb <{rgb}> }} }}")
    return "\n".join(out) + "\n"


_MEASURE = """
import json, resource, subprocess, sys, time
t0 = time.perf_counter()
proc = subprocess.run(sys.argv[2:], cwd=sys.argv[1], capture_output=True, text=True)
wall = time.perf_counter() - t0
print(json.dumps([wall, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss,
                  proc.returncode, proc.stderr[-2000:]]))
"""


def peak_rss_mb(cmd: list[str], cwd: Path | None = None) -> tuple[float, float, int]:
    """(wall seconds, peak resident MB, exit status) of one command, run by a process of its
    own that measures it (so that the peak is that command's alone)."""
    import json
    # Each whitted run in a process of its own (WHITTED_SERVER=0): a warm server's child is
    # not this measurer's child, so its memory would go uncounted.
    out = subprocess.run([sys.executable, "-c", _MEASURE, str(cwd or Path.cwd()), *cmd],
                         capture_output=True, text=True, check=True,
                         env=dict(os.environ, WHITTED_SERVER="0"))
    wall, peak_kb, code, err = json.loads(out.stdout)
    if code != 0:
        sys.stderr.write(err)
    return wall, peak_kb / 1024, code


def render_comparison(path: Path, runs: int) -> int:
    """Whole `whitted render` (320x240) against `povray` on the translation, in turn."""
    import json
    import statistics
    tmp = path.parent
    pov = tmp / "bench.pov"
    proc = subprocess.run(whitted_command() + ["pov", str(path), "-o", str(pov)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr[-2000:])
        return 1
    ours = whitted_command() + ["render", str(path), "-o", str(tmp / "ours.png"),
                                "--width", "320", "--height", "240",
                                "--stats-json", str(tmp / "stats.json")]
    theirs = ["povray", f"+I{pov.name}", "+Otheirs.png", "+W320", "+H240", "-D", "-P", "-V",
              "+FN", "-A", "+WT2"]
    subprocess.run(ours, capture_output=True)  # warm the kernel cache
    walls: dict[str, list[float]] = {"whitted": [], "povray": []}
    phases: dict[str, list[float]] = {}
    peaks: dict[str, float] = {}
    for _ in range(runs):
        wall, peak, code = peak_rss_mb(ours)
        if code != 0:
            return 1
        walls["whitted"].append(wall)
        peaks["whitted"] = max(peaks.get("whitted", 0.0), peak)
        for k, v in json.loads((tmp / "stats.json").read_text())["times"].items():
            phases.setdefault(k, []).append(v)
        wall, peak, code = peak_rss_mb(theirs, cwd=tmp)
        if code != 0:
            return 1
        walls["povray"].append(wall)
        peaks["povray"] = max(peaks.get("povray", 0.0), peak)
    med = {k: statistics.median(v) for k, v in walls.items()}
    print(f"whole process, 320x240, median of {runs} (in turn): whitted render "
          f"{med['whitted']:.2f} s ({', '.join(f'{k} {statistics.median(v):.2f}' for k, v in phases.items())}), "
          f"peak {peaks['whitted']:.0f} MB; povray {med['povray']:.2f} s, peak "
          f"{peaks['povray']:.0f} MB; ratio whitted/povray {med['whitted'] / med['povray']:.2f}")
    return 0


def time_parse(path: Path, repeat: int) -> list[tuple[float, float]]:
    """(wall, cpu) seconds per run. CPU time is the steadier figure on a shared machine."""
    from lang import parse_file
    times = []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        scene = parse_file(path)
        times.append((time.perf_counter() - t0, time.process_time() - c0))
        del scene
    return times


def whitted_command() -> list[str]:
    exe = shutil.which("whitted")
    return [exe] if exe else [sys.executable, "-m", "lang.cli"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--objects", type=int, default=100_000, help="objects in the scene (default 100000)")
    ap.add_argument("--repeat", type=int, default=3, help="timed parse_file runs; the best is reported (default 3)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--profile", action="store_true",
                    help="cProfile one more parse and print the top 10 functions by cumulative and by own time")
    ap.add_argument("--no-check", action="store_true", help="skip the `whitted check` subprocess run")
    ap.add_argument("--keep", metavar="FILE", help="also save the generated scene here")
    ap.add_argument("--form", choices=("mixed", "spheres"), default="mixed",
                    help="the generated scene (see above; default mixed)")
    ap.add_argument("--render", action="store_true",
                    help="also time the whole `whitted render` against `povray`")
    ap.add_argument("--runs", type=int, default=3, help="runs of each with --render (default 3)")
    args = ap.parse_args(argv)
    if args.objects < 1 or args.repeat < 1:
        ap.error("--objects and --repeat must be at least 1")

    t0 = time.perf_counter()
    text = (generate_spheres if args.form == "spheres" else generate)(args.objects, args.seed)
    gen_s = time.perf_counter() - t0

    with tempfile.TemporaryDirectory(prefix="bench_parse_") as tmp:
        path = Path(tmp) / "bench.scene"
        path.write_text(text, encoding="utf-8")
        if args.keep:
            shutil.copyfile(path, args.keep)
        size = path.stat().st_size
        lines = text.count("\n")
        print(f"scene      {args.objects} objects, {lines} lines, {size / 1e6:.2f} MB "
              f"({size} bytes), generated in {gen_s:.2f} s")

        times = time_parse(path, args.repeat)
        best, best_cpu = min(times)
        print(f"parse_file best of {args.repeat}: {best:.2f} s wall, {best_cpu:.2f} s CPU  "
              f"(wall: {', '.join(f'{t:.2f}' for t, _ in times)})")
        print(f"           {args.objects / best:,.0f} objects/s, {size / 1e6 / best:.2f} MB/s; "
              f"{args.objects / best_cpu:,.0f} objects per CPU second")

        if not args.no_check:
            one = Path(tmp) / "one.scene"
            one.write_text((generate_spheres if args.form == "spheres" else generate)(1, args.seed))
            _, base_mb, _ = peak_rss_mb(whitted_command() + ["check", str(one)])
            wall, peak_mb, code = peak_rss_mb(whitted_command() + ["check", str(path)])
            status = "ok" if code == 0 else f"exit {code}"
            print(f"whitted check (one process, wall clock): {wall:.2f} s, {status}, "
                  f"{args.objects / wall:,.0f} objects/s; peak {peak_mb:.0f} MB, "
                  f"{(peak_mb - base_mb) * 1024 * 1024 / args.objects:,.0f} bytes an object")
            if code != 0:
                return 1
        if args.render and render_comparison(path, args.runs) != 0:
            return 1

        if args.profile:
            from lang import parse_file
            prof = cProfile.Profile()
            prof.enable()
            parse_file(path)
            prof.disable()
            for key in ("cumulative", "tottime"):
                s = io.StringIO()
                pstats.Stats(prof, stream=s).sort_stats(key).print_stats(10)
                body = s.getvalue()
                start = body.find("   ncalls")
                print(f"\nprofile, top 10 by {key}:\n" + body[start:].rstrip())
    return 0


if __name__ == "__main__":
    sys.exit(main())
