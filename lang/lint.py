"""Warnings for valid scenes that probably do not mean what they say: `whitted check` prints
them. Each names a position; none stops a render."""

from __future__ import annotations

from lang.errors import Diagnostic
from lang.features import split_runs, walk_objects
from lang.ir import Scene


def lint(scene: Scene) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for light in scene.lights:
        if light.fade_distance > 0.0 and light.fade_power == 0.0:
            out.append(Diagnostic(light.pos, "light fade_distance has no effect without "
                                  "fade_power (POV-Ray's rule)"))
        if light.kind == "area" and light.jitter:
            out.append(Diagnostic(light.pos, "area-light jitter: whitted's is seeded and "
                                  "repeatable, POV-Ray's is not (whitted povray renders it on "
                                  "one thread; the two will differ in the soft shadows)"))
    seen = set()
    objects, runs = split_runs(scene.objects)
    for run in runs:  # (its spheres share one interior: read one by one only to be named)
        if _fade_without_power(run.interior):
            objects += run.objects()
    for obj in walk_objects(objects):
        m = obj.material
        if m is None or id(m) in seen:
            continue
        seen.add(id(m))
        i = m.interior
        if _fade_without_power(i):
            out.append(Diagnostic(i.pos if i.pos.line else obj.pos,
                                  "interior fade_distance without fade_power: POV-Ray (and "
                                  "whitted, which follows it) then ignores the distance and "
                                  "scales transmitted light by (1 + fade_color) / 2; give "
                                  "fade_power"))
    return out


def _fade_without_power(i) -> bool:
    return i.fade_distance > 0.0 and i.fade_power == 0.0
