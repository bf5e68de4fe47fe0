"""`whitted check`'s one-screen summary of a scene."""

from __future__ import annotations

from collections import Counter

from lang import meshfile
from lang.features import split_runs, walk_objects
from lang.ir import Mesh, Scene, shape_kind


def summarize(scene: Scene) -> str:
    objects, runs = split_runs(scene.objects)
    kinds = Counter(shape_kind(o.shape) for o in walk_objects(objects))
    if runs:  # (spheres, each with a material of its own)
        kinds["sphere"] += sum(len(r) for r in runs)
    meshes = [o.shape for o in walk_objects(objects) if isinstance(o.shape, Mesh)]
    count = {}  # triangles of each distinct mesh (a `use` shares the shape)
    for m in meshes:
        if id(m) not in count:
            count[id(m)] = (len(meshfile.load(m.file).faces) if m.file is not None
                            else len(m.faces))
    triangles = sum(count[id(m)] for m in meshes)
    shared = (f" ({len(count)} distinct mesh{'es' if len(count) > 1 else ''} of "
              f"{sum(count.values())} triangles, placed {len(meshes)} times)"
              if len(count) < len(meshes) else "")
    lights = Counter(light.kind for light in scene.lights)
    materials = {id(o.material) for o in walk_objects(objects) if o.material is not None}
    s = scene.settings
    lines = [f"{scene.file}: ok",
             f"  image      {s.width} x {s.height}, antialias {_aa(s.antialias)}, "
             f"max_trace_level {s.max_trace_level}",
             f"  camera     {scene.camera.kind}",
             f"  objects    {sum(kinds.values())} ({_counts(kinds)})"
             + (f", {triangles} mesh triangles{shared}" if triangles else ""),
             f"  lights     {len(scene.lights)}" + (f" ({_counts(lights)})" if lights else ""),
             f"  materials  {len(scene.materials)} named, "
             f"{len(materials) + sum(len(r) for r in runs)} distinct in use",
             f"  features   {', '.join(sorted(scene.features)) or 'none'}"]
    return "\n".join(lines)


def _counts(counter: Counter) -> str:
    return ", ".join(f"{n} {k}" for k, n in sorted(counter.items()))


def _aa(aa) -> str:
    if aa.method == "none":
        return "off"
    if aa.method == "adaptive":
        return f"adaptive (threshold {aa.threshold:g}, depth {aa.depth})"
    return f"{aa.method} {aa.samples}x{aa.samples}"
