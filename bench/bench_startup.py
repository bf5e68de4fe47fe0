"""Benchmark: the fixed cost of a render, whole process, as a user meets it on small scenes.

For each scene, in turn (own, served, POV-Ray, own, served, ...), median of --runs:

* own: `python -m lang.cli render` in a process of its own (WHITTED_SERVER=0): the
  interpreter, numpy, Numba, lark and OpenImageIO load every run;
* served: the same command, answered by a warm server (lang/warm.py), started and
  confirmed before the timed runs;
* POV-Ray: `povray` directly on the scene as `lang.pov` translates it (translated once,
  outside the timing), `-D -P +V -A` at the same size, the same threads.

Kernel caches are warm (each scene is rendered once before the timed runs), and no detached
compile runs. Prints the medians and the ratios POV-Ray / whitted (above 1: whitted is
faster).

    python bench/bench_startup.py [--runs 7] [--width 320 --height 240] [--scenes a,b]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TINY = """// the smallest useful scene: a sphere on a plane, one light
settings { image 80 60 }
camera { location <0, 1, -4> look_at <0, 0.5, 0> angle 40 }
light point { location <-3, 5, -4> }
plane { normal y offset 0 material { pigment rgb 0.6 } }
sphere { center <0, 0.7, 0> radius 0.7 material { pigment rgb <0.9, 0.3, 0.2> finish { phong 0.5 } } }
"""


def env_for(mode: str) -> dict[str, str]:
    return dict(os.environ, WHITTED_BACKGROUND_COMPILE="0",
                WHITTED_SERVER="1" if mode == "served" else "0")


def whitted_cmd(scene: Path, out: Path, width: int, height: int, threads: int) -> list[str]:
    return [sys.executable, "-m", "lang.cli", "render", str(scene), "-o", str(out),
            "--width", str(width), "--height", str(height), "--threads", str(threads),
            "--aa", "1", "--quiet"]


def timed(cmd: list[str], env=None, cwd=None) -> float:
    start = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True,
                          stdin=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"failed ({proc.returncode}): {' '.join(cmd)}\n{proc.stderr[-2000:]}")
    return wall


def served_ready(env) -> bool:
    r = subprocess.run([sys.executable, "-c", "import lang.cli; from lang import warm; "
                        "print(warm.server_pid())"], env=env, capture_output=True, text=True)
    return r.stdout.strip() not in ("", "None")


def wait_served(env, tries: int = 100) -> None:
    """Wait until the warm server that renders under `env` use listens (a render started
    it), or stop the benchmark."""
    for _ in range(tries):
        if served_ready(env):
            return
        time.sleep(0.1)
    raise SystemExit("the warm server did not start")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--scenes", help="comma-separated: tiny and example names "
                                     "(default: tiny and every example)")
    args = ap.parse_args(argv)

    import shutil

    import lang
    from lang import warm
    from lang.pov import image_files, translate

    if not warm.enabled(env_for("served")):
        raise SystemExit("the warm server needs Linux")
    work = Path(tempfile.mkdtemp(prefix="whitted-startup-"))
    (work / "tiny.scene").write_text(TINY)
    scenes = {"tiny": work / "tiny.scene"}
    scenes.update({p.stem: p for p in sorted((ROOT / "examples").glob("*.scene"))})
    if args.scenes:
        wanted = args.scenes.split(",")
        missing = [s for s in wanted if s not in scenes]
        if missing:
            raise SystemExit(f"unknown scenes: {missing}")
        scenes = {k: scenes[k] for k in wanted}

    W, H, T = args.width, args.height, args.threads
    povs = {}
    for name, path in list(scenes.items()):  # image maps copied beside the .pov
        scene = lang.parse_file(path)
        if not scene.objects:  # a file of definitions, for including
            del scenes[name]
            continue
        names = {p: f"{name}-image{i}{Path(p).suffix.lower()}"
                 for i, p in enumerate(image_files(scene))}
        for p, copy in names.items():
            shutil.copyfile(p, work / copy)
        try:
            text, _ = translate(scene, W, H, False, image_path=lambda p: names[p])
        except lang.SceneError:
            text, _ = translate(scene, W, H, True, image_path=lambda p: names[p])
        povs[name] = work / f"{name}.pov"
        povs[name].write_text(text, encoding="ascii", errors="replace")
    served_env = env_for("served")
    # Warm the kernel caches (each scene's own kernel: with background compiles off, a
    # kernel with more features would otherwise serve every run after a probe), and start
    # the server (the first render starts it).
    for name, path in scenes.items():
        timed(whitted_cmd(path, work / f"{name}.png", W, H, T) + ["--kernel", "exact"],
              env_for("own"))
    timed(whitted_cmd(scenes["tiny" if "tiny" in scenes else next(iter(scenes))],
                      work / "first.png", W, H, T), served_env)
    wait_served(served_env)

    print(f"whole process, {W}x{H}, no anti-aliasing, {T} threads, median of {args.runs} "
          f"runs in turn; {os.cpu_count()} cores")
    print(f"{'scene':<16}{'own':>9}{'served':>9}{'POV-Ray':>9}"
          f"{'POV/own':>9}{'POV/served':>11}")
    for name, path in scenes.items():
        t = {"own": [], "served": [], "povray": []}
        pov_cmd = ["povray", f"+I{povs[name].name}", f"+O{name}-pov.png", f"+W{W}", f"+H{H}",
                   "-D", "-P", "+V", "-A", f"+WT{T}"]
        for _ in range(args.runs):
            t["own"].append(timed(whitted_cmd(path, work / f"{name}.png", W, H, T),
                                  env_for("own")))
            t["served"].append(timed(whitted_cmd(path, work / f"{name}.png", W, H, T),
                                     served_env))
            t["povray"].append(timed(pov_cmd, cwd=work))
        m = {k: statistics.median(v) for k, v in t.items()}
        print(f"{name:<16}{m['own']:>8.3f}s{m['served']:>8.3f}s{m['povray']:>8.3f}s"
              f"{m['povray'] / m['own']:>9.2f}{m['povray'] / m['served']:>11.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
