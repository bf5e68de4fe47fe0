"""`whitted check`'s one-screen summary of a scene."""

from __future__ import annotations

from collections import Counter

from lang import meshfile
from lang.features import walk_objects
from lang.ir import Mesh, Scene, shape_kind


def summarize(scene: Scene) -> str:
    kinds = Counter(shape_kind(o.shape) for o in walk_objects(scene.objects))
    triangles = sum(len(meshfile.load(o.shape.file).faces) if o.shape.file is not None
                    else len(o.shape.faces)
                    for o in walk_objects(scene.objects) if isinstance(o.shape, Mesh))
    lights = Counter(light.kind for light in scene.lights)
    materials = {id(o.material) for o in walk_objects(scene.objects) if o.material is not None}
    s = scene.settings
    lines = [f"{scene.file}: ok",
             f"  image      {s.width} x {s.height}, antialias {_aa(s.antialias)}, "
             f"max_trace_level {s.max_trace_level}",
             f"  camera     {scene.camera.kind}",
             f"  objects    {sum(kinds.values())} ({_counts(kinds)})"
             + (f", {triangles} mesh triangles" if triangles else ""),
             f"  lights     {len(scene.lights)}" + (f" ({_counts(lights)})" if lights else ""),
             f"  materials  {len(scene.materials)} named, {len(materials)} distinct in use",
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
