"""Rays per second on meshes of 1k to 1M triangles: whitted's kernel beside Embree 4 (through
`embreex`, a benchmark-only anchor: `pip install embreex`, not a dependency) and POV-Ray 3.7
on the `mesh2` translation, one thread each.

The mesh is bench_mesh.py's jittered UV sphere over nothing (no plane), seen by the same
perspective camera at --width x --height, one ray a pixel centre; the same camera rays go to
Embree (float32, as Embree takes them). For each size:

  embree build   the scene committed (TriangleMesh and the first query's commit), best of 3
  embree primary rtcIntersect over every camera ray (embreex's `run`, one thread), best of 3
  embree shadow  rtcOccluded from every hit toward the light, best of 3
  whitted        in-process renders on one thread with the scene's own kernel, warm: with no
                 light (ambient only: the render is the camera rays, their closest hits and
                 a trivial shading), and with one point light; primary rate = camera rays /
                 render time without the light, shadow rate = shadow rays / the time the
                 light adds; best of 3
  povray         POV-Ray's "Trace Time" on the translation with the light, +WT1, no AA:
                 camera rays / trace time (its shading and shadow rays included)

    python bench/bench_embree.py                        # 1k, 10k, 100k, 1M triangles
    python bench/bench_embree.py --sizes 1000 100000

The issue's targets: whitted's primary rate >= 70 % of Embree's on the 1M-triangle mesh;
its per-ray cost from 1k to 1M triangles grows <= 2.5x.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench_mesh import sphere_obj  # noqa: E402

LIGHT = (-4.0, 6.0, -5.0)
SCENE = """settings {{ background rgb 0 }}
camera {{ location <0, 0.6, -3.2> look_at <0, 0, 0> angle 45 }}
{light}
mesh {{ file "mesh.obj" material {{ pigment rgb <0.8, 0.55, 0.35> finish {{ {finish} }} }} }}
"""


def best(f, repeat=3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def camera_rays(S, width, height):
    """whitted's camera rays through every pixel centre (renderer/camera.py), as arrays."""
    from renderer import pack as P
    c = S.cam
    loc = c[P.CAM_LOCATION:P.CAM_LOCATION + 3]
    dr, rt = c[P.CAM_DIRECTION:P.CAM_DIRECTION + 3], c[P.CAM_RIGHT:P.CAM_RIGHT + 3]
    up = c[P.CAM_UP:P.CAM_UP + 3]
    i, j = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    x0, y0 = (i / width - 0.5).reshape(-1, 1), (0.5 - j / height).reshape(-1, 1)
    d = dr + rt * x0 + up * y0
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.broadcast_to(loc, d.shape).copy(), d


def embree_rates(vertices, faces, o, d):
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh
    tri = np.ascontiguousarray(vertices[faces], np.float32)
    o32, d32 = np.ascontiguousarray(o, np.float32), np.ascontiguousarray(d, np.float32)

    def build():
        scene = rtcs.EmbreeScene()
        TriangleMesh(scene, tri)
        scene.run(o32[:1], d32[:1])  # commits the scene (builds its hierarchy)
        return scene

    t_build = best(build)
    scene = build()
    t_primary = best(lambda: scene.run(o32, d32))
    hit = scene.run(o32, d32, output=1)
    ok = hit["primID"] >= 0
    p = o32[ok] + d32[ok] * hit["tfar"][ok, None]
    n = hit["Ng"][ok]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    to = np.array(LIGHT, np.float32) - p
    side = np.sign(np.sum(n * to, axis=1, keepdims=True))
    so = np.ascontiguousarray(p + n * side * 1e-4, np.float32)  # off the surface, lit side
    sd = np.ascontiguousarray(to / np.linalg.norm(to, axis=1, keepdims=True), np.float32)
    t_shadow = best(lambda: scene.run(so, sd, query="OCCLUDED"))
    return t_build, len(o) / t_primary, len(so) / t_shadow, int(ok.sum())


def whitted_rates(folder: Path, width, height):
    import lang
    import renderer
    dark = lang.parse_text(SCENE.format(light="", finish="ambient 1 diffuse 0"),
                           str(folder / "dark.scene"))
    lit = lang.parse_text(SCENE.format(light=f"light point {{ location <{LIGHT[0]}, "
                                       f"{LIGHT[1]}, {LIGHT[2]}> }}", finish="phong 0.4"),
                          str(folder / "lit.scene"))
    times, stats = {}, {}
    for name, sc in (("dark", dark), ("lit", lit)):
        renderer.render(sc, width=width, height=height, threads=1, kernel="exact")  # warm
        runs = [renderer.render(sc, width=width, height=height, threads=1, kernel="exact")
                for _ in range(3)]
        times[name] = min(r.stats["times"]["render"] for r in runs)
        stats[name] = runs[0].stats
    cam = stats["dark"]["rays"]["camera"]
    shadow = stats["lit"]["rays"]["shadow"]
    extra = max(times["lit"] - times["dark"], 1e-9)
    return cam / times["dark"], (shadow / extra if shadow else float("nan")), cam


def povray_rate(folder: Path, width, height):
    subprocess.run([sys.executable, "-m", "lang.cli", "pov", "lit.scene", "-o", "lit.pov",
                    "--width", str(width), "--height", str(height)], cwd=folder, check=True,
                   capture_output=True)
    r = subprocess.run(["povray", "+Ilit.pov", "+Otheirs.png", f"+W{width}", f"+H{height}",
                        "-D", "-P", "-V", "+FN", "-A", "+WT1"], cwd=folder, capture_output=True,
                       text=True)
    m = re.search(r"Trace Time:.*\(([\d.]+) seconds\)", r.stderr)
    return width * height / float(m.group(1)) if m else float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000, 1000000])
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    args = ap.parse_args(argv)
    try:
        import embreex  # noqa: F401
    except ImportError:
        print("embreex is not installed (pip install embreex): it is the benchmark's anchor")
        return 1
    import lang
    from lang import meshfile
    from renderer import pack as P
    print(f"{args.width}x{args.height}, one ray a pixel, one thread each; rates in million "
          "rays a second")
    per_ray = []
    with tempfile.TemporaryDirectory(prefix="bench_embree_") as tmp:
        for n in args.sizes:
            folder = Path(tmp) / f"m{n}"
            folder.mkdir()
            made = sphere_obj(folder / "mesh.obj", n)
            (folder / "lit.scene").write_text(SCENE.format(
                light=f"light point {{ location <{LIGHT[0]}, {LIGHT[1]}, {LIGHT[2]}> }}",
                finish="phong 0.4"))
            m = meshfile.load(str(folder / "mesh.obj"))
            S = P.pack(lang.parse_file(folder / "lit.scene"), args.width, args.height)
            o, d = camera_rays(S, args.width, args.height)
            e_build, e_prim, e_shadow, e_hits = embree_rates(m.vertices, m.faces, o, d)
            w_prim, w_shadow, cams = whitted_rates(folder, args.width, args.height)
            p_rate = povray_rate(folder, args.width, args.height)
            per_ray.append(1.0 / w_prim)
            print(f"{made:>9,} triangles: primary whitted {w_prim / 1e6:.2f}, Embree "
                  f"{e_prim / 1e6:.2f} (whitted/Embree {w_prim / e_prim:.2f}); shadow whitted "
                  f"{w_shadow / 1e6:.2f}, Embree {e_shadow / 1e6:.2f}; POV-Ray (shaded, with "
                  f"shadows) {p_rate / 1e6:.2f}; Embree build {e_build:.3f} s; hits "
                  f"{e_hits:,} of {cams:,}", flush=True)
    if len(per_ray) > 1:
        print(f"whitted per primary ray, {args.sizes[-1]:,} against {args.sizes[0]:,} "
              f"triangles: {per_ray[-1] / per_ray[0]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
