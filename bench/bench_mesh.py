"""Meshes from files at scale: reading, building the hierarchy, packing and rendering meshes
of 1k to 1M triangles, whitted against POV-Ray on the `mesh2` translation.

Each mesh is a finely tessellated, slightly perturbed unit sphere written as a plain OBJ
(`v` lines, then `f i j k`), in a scene with a plane and a point light. For each size:

  read       lang.meshfile.load, cold (the file's first read in this process)
  build      the hierarchy over the triangles' bounds (renderer.bvh.build: two threads
             from BINNED_FROM triangles on), best of 3, with seconds per million triangles;
             and the same on one thread
  pack       renderer.pack.pack of the parsed scene (the build included), best of 3
  got in     the parse and pack phases (the file read, the hierarchy built) of the whole
             renders in a process of their own (`--stats-json`), median: the mesh loaded
             and built as a user meets it
  whitted    whole `whitted render` at --width x --height (warm kernel cache: one untimed run
             first), median of --runs: in a process of its own (WHITTED_SERVER=0), and served
             by a warm server (lang/warm.py, started and confirmed before the timed runs), as
             a user's renders are after the first; the served render's phase per camera ray
             (`--stats-json`)
  povray     whole `povray` on the translation (`whitted pov`, done once, untimed), median
             of --runs, run in turn with whitted's; the ratios whitted / povray

    python bench/bench_mesh.py                       # 1k, 10k, 100k, 1M triangles
    python bench/bench_mesh.py --sizes 1000 100000 --runs 1

Figures in the README come from a run of this on the 2-core machine; both renderers run on
2 threads.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_startup import env_for, wait_served  # noqa: E402


def sphere_obj(path: Path, triangles: int, seed: int = 0) -> int:
    """A UV sphere of about `triangles` triangles (jittered so that no two are alike)."""
    n = max(4, int(round((triangles / 2) ** 0.5)) + 1)
    u, v = np.linspace(0.0, np.pi, n), np.linspace(0.0, 2.0 * np.pi, n)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    p = np.stack([np.sin(uu) * np.cos(vv), np.cos(uu), np.sin(uu) * np.sin(vv)], -1)
    p = p.reshape(-1, 3) + np.random.default_rng(seed).normal(0.0, 1e-4, (n * n, 3))
    idx = np.arange(n * n).reshape(n, n)
    a, b, c, d = (idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(),
                  idx[:-1, 1:].ravel())
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]) + 1
    with open(path, "w") as f:
        f.write("".join(f"v {x:.6f} {y:.6f} {z:.6f}\n" for x, y, z in p))
        f.write("".join(f"f {i} {j} {k}\n" for i, j, k in faces))
    return len(faces)


SCENE = """camera { location <0, 0.6, -3.2> look_at <0, 0, 0> angle 45 }
light point { location <-4, 6, -5> }
plane { normal y offset -1 material { pigment rgb 0.7 } }
mesh { file "mesh.obj" material { pigment rgb <0.8, 0.55, 0.35> finish { phong 0.4 } } }
"""


def best(f, repeat=3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def whitted() -> list[str]:
    return [sys.executable, "-m", "lang.cli"]


def one_size(tmp: Path, triangles: int, width: int, height: int, runs: int) -> dict:
    import lang
    from lang import meshfile
    from renderer import bvh, pack
    folder = tmp / f"m{triangles}"
    folder.mkdir()
    made = sphere_obj(folder / "mesh.obj", triangles)
    (folder / "s.scene").write_text(SCENE)
    t0 = time.perf_counter()
    m = meshfile.load(str(folder / "mesh.obj"))
    read = time.perf_counter() - t0
    tri = m.vertices[m.faces]
    lo, hi = tri.min(axis=1), tri.max(axis=1)
    bvh.build(lo[:40000], hi[:40000])  # compile (or load) both builders first
    bvh.build(lo[:3000], hi[:3000])
    build = best(lambda: bvh.build(lo, hi))
    lo64, hi64 = np.ascontiguousarray(lo, np.float64), np.ascontiguousarray(hi, np.float64)
    build1 = (best(lambda: bvh.build_binned(lo64, hi64, 1)) if len(lo) >= bvh.BINNED_FROM
              else build)  # (below it the build is on one thread anyway)
    scene = lang.parse_file(folder / "s.scene")
    pk = best(lambda: pack.pack(scene, width, height))
    ours = whitted() + ["render", "s.scene", "-o", "ours.png", "--width", str(width),
                        "--height", str(height), "--stats-json", "stats.json"]
    pov = subprocess.run(whitted() + ["pov", "s.scene", "-o", "s.pov"], cwd=folder,
                         capture_output=True, text=True)
    if pov.returncode != 0:
        raise SystemExit(pov.stderr)
    theirs = ["povray", "+Is.pov", "+Otheirs.png", f"+W{width}", f"+H{height}", "-D", "-P",
              "-V", "+FN", "-A", "+WT2"]
    own, served = env_for("own"), env_for("served")
    # Warm: the scene's own kernel compiled (background compiles are off, so a kernel with
    # more features would otherwise serve every run, after a probe).
    subprocess.run(ours + ["--kernel", "exact"], cwd=folder, capture_output=True, check=True,
                   env=own)
    subprocess.run(ours, cwd=folder, capture_output=True, check=True, env=served)  # its server
    wait_served(served)
    w, ws, p, per_ray, got_in = [], [], [], [], []
    for _ in range(runs):
        for env, times in ((own, w), (served, ws)):
            t0 = time.perf_counter()
            subprocess.run(ours, cwd=folder, capture_output=True, check=True, env=env)
            times.append(time.perf_counter() - t0)
            stats = json.loads((folder / "stats.json").read_text())
            if env is own:
                got_in.append(stats["times"]["parse"] + stats["times"]["pack"])
            else:  # (the served render's phase: no thread pool or first call in it)
                per_ray.append(stats["times"]["render"] / max(1, stats["rays"]["camera"]))
        t0 = time.perf_counter()
        subprocess.run(theirs, cwd=folder, capture_output=True, check=True)
        p.append(time.perf_counter() - t0)
    return dict(triangles=made, read=read, build=build, build1=build1, pack=pk,
                got_in=statistics.median(got_in), whitted=statistics.median(w),
                served=statistics.median(ws),
                povray=statistics.median(p), per_ray=statistics.median(per_ray))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000, 1000000])
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    from lang.cli import _small_pages
    _small_pages()  # (as whitted's commands do, for the columns measured in this process)
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_mesh_") as tmp:
        for n in args.sizes:
            rows.append(one_size(Path(tmp), n, args.width, args.height, args.runs))
            r = rows[-1]
            print(f"{r['triangles']:>9,} triangles: read {r['read']:.2f} s, build "
                  f"{r['build']:.3f} s ({r['build'] / r['triangles'] * 1e6:.2f} s per 1M; "
                  f"one thread {r['build1'] / r['triangles'] * 1e6:.2f} s per 1M), "
                  f"pack {r['pack']:.2f} s; in the render's own process parse + pack "
                  f"{r['got_in']:.2f} s; whole process whitted {r['whitted']:.2f} s "
                  f"(served {r['served']:.2f} s), povray {r['povray']:.2f} s, ratio "
                  f"{r['whitted'] / r['povray']:.2f} (served {r['served'] / r['povray']:.2f}); "
                  f"render {r['per_ray'] * 1e9:.0f} ns a camera ray", flush=True)
    if len(rows) > 1:
        print(f"per camera ray, {rows[-1]['triangles']:,} against {rows[0]['triangles']:,} "
              f"triangles: {rows[-1]['per_ray'] / rows[0]['per_ray']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
