"""Compile latency as a user meets it, from empty kernel caches, beside POV-Ray.

    python bench/bench_compile.py [--size 320x240] [--exact] [--examples a,b,...]

1. The very first `whitted render` of an example (empty WHITTED_CACHE_DIR and
   NUMBA_CACHE_DIR): the scene's own kernel compiles in the foreground, and the
   all-features kernel starts compiling in the background.
2. Waits for that background compile (its time is printed).
3. The first render of every other example (feature sets never compiled): served by the
   compiled all-features kernel where the cost model says so, each whole process.
4. With --exact: each example's own kernel compile (`--kernel exact`, empty cache each).

Every whitted figure is the whole process (`whitted render ... --aa 1`), beside POV-Ray's
whole process for the same scene and size (`whitted povray ... --aa 1` minus nothing: it
includes our translation, a few ms). Timing only; no test depends on it.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run(cmd, env) -> tuple[float, dict]:
    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / "s.json"
        t = time.perf_counter()
        r = subprocess.run(cmd + ["--stats-json", str(stats)] if cmd[3] == "render" else cmd,
                           env=env, capture_output=True, text=True)
        wall = time.perf_counter() - t
        if r.returncode != 0:
            raise SystemExit(f"failed: {' '.join(cmd)}\n{r.stderr}")
        return wall, (json.loads(stats.read_text()) if stats.exists() else {})


def whitted(env, scene, size, out, *extra):
    w, h = size
    return run([sys.executable, "-m", "lang.cli", "render", str(scene), "-o", str(out),
                "--width", str(w), "--height", str(h), "--aa", "1", "--quiet", *extra], env)


def povray(env, scene, size, out):
    w, h = size
    return run([sys.executable, "-m", "lang.cli", "povray", str(scene), "-o", str(out),
                "--width", str(w), "--height", str(h), "--aa", "1"], env)[0]


def wait_for_background(cache: Path, timeout: float = 1800) -> float:
    t = time.perf_counter()
    lock = cache / "background-compile.lock"
    while lock.exists() and time.perf_counter() - t < timeout:
        time.sleep(0.5)
    return time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--exact", action="store_true", help="also time each exact compile")
    ap.add_argument("--examples", help="comma-separated names (default: all)")
    ap.add_argument("--first", default="classic", help="the example rendered first")
    a = ap.parse_args()
    size = tuple(int(v) for v in a.size.split("x"))
    names = (a.examples.split(",") if a.examples else
             [p.stem for p in sorted((ROOT / "examples").glob("*.scene"))
              if p.stem != "studio-lights"])
    names = [a.first] + [n for n in names if n != a.first]
    if shutil.which("povray") is None:
        print("POV-Ray is not installed: whitted figures only")
    cache = Path(tempfile.mkdtemp(prefix="whitted-bench-cache-"))
    out = cache / "out.png"
    env = {**os.environ, "WHITTED_CACHE_DIR": str(cache), "NUMBA_CACHE_DIR": str(cache),
           "WHITTED_BACKGROUND_COMPILE": "1"}
    print(f"machine: {os.cpu_count()} cores; size {size[0]}x{size[1]}, no anti-aliasing; "
          f"empty caches in {cache}")
    print(f"{'scene':<16}{'whitted s':>10}{'compile s':>10}{'render s':>9}  served   "
          f"{'POV-Ray s':>9}{'ratio':>7}")
    rows = []
    for i, name in enumerate(names):
        scene = ROOT / "examples" / f"{name}.scene"
        wall, st = whitted(env, scene, size, out)
        pov = povray(env, scene, size, out) if shutil.which("povray") else float("nan")
        rows.append((name, wall, st, pov))
        print(f"{name:<16}{wall:>10.2f}{st['times']['compile']:>10.2f}"
              f"{st['times']['render']:>9.2f}  {st['kernel_served']:<8} {pov:>9.2f}"
              f"{wall / pov:>7.2f}", flush=True)
        if i == 0:
            waited = wait_for_background(cache)
            print(f"  (then waited {waited:.1f} s for the background all-features compile)",
                  flush=True)
    later = [r[1] for r in rows[1:]]
    if later:
        print(f"first render of the other examples: {min(later):.2f}-{max(later):.2f} s "
              f"whole process (median {sorted(later)[len(later) // 2]:.2f} s)")
    if a.exact:
        print(f"\n{'scene':<16}{'exact compile s':>16}")
        for name in names:
            fresh = Path(tempfile.mkdtemp(prefix="whitted-bench-exact-"))
            env2 = {**env, "WHITTED_CACHE_DIR": str(fresh), "NUMBA_CACHE_DIR": str(fresh),
                    "WHITTED_BACKGROUND_COMPILE": "0"}
            _, st = whitted(env2, ROOT / "examples" / f"{name}.scene", size, fresh / "o.png",
                            "--kernel", "exact")
            print(f"{name:<16}{st['times']['compile']:>16.2f}", flush=True)
            shutil.rmtree(fresh, ignore_errors=True)
    shutil.rmtree(cache, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
