"""Which features a scene uses: the renderer compiles exactly this set."""

from __future__ import annotations

from lang.ir import (PRIMITIVE_KINDS, Checker, Color, Csg, Gradient, ImageMap, Material, Mesh,
                     Scene, Solid, SphereRun, shape_kind)

# Every feature name the language can report, grouped for `whitted check`.
PRIMITIVE_FEATURES = tuple(f for kind in PRIMITIVE_KINDS  # (a mesh read from a file: mesh_file)
                           for f in ((kind, "mesh_file") if kind == "mesh" else (kind,)))
LIGHT_FEATURES = ("light_point", "light_spot", "light_parallel", "light_area",
                  "area_jitter", "shadowless", "light_fade")
SHADING_FEATURES = ("emission", "phong", "specular", "metallic", "brilliance",
                    "reflection", "fresnel", "transparency", "refraction", "interior_fade",
                    "conserve_energy")
STRUCTURE_FEATURES = ("csg", "merge", "inverse", "transform", "no_shadow")
TEXTURE_FEATURES = ("checker", "gradient", "image_map")
ALL_FEATURES = (PRIMITIVE_FEATURES + LIGHT_FEATURES + SHADING_FEATURES + STRUCTURE_FEATURES
                + TEXTURE_FEATURES + ("antialias",))


def walk_objects(objects):
    """Every object node, depth first, parents before children."""
    for obj in objects:
        yield obj
        if isinstance(obj.shape, Csg):
            yield from walk_objects(obj.shape.children)


def top_parts(objects):
    """A scene's top-level objects with each SphereRun as itself, not as its Objects (see
    lang.ir.Objects): for readers that can take a run of spheres whole."""
    return getattr(objects, "parts", objects)


def split_runs(objects) -> tuple[list, list]:
    """A scene's top-level objects as (the Objects, the SphereRuns), for readers that take
    the runs whole."""
    parts = top_parts(objects)
    return ([p for p in parts if type(p) is not SphereRun],
            [p for p in parts if type(p) is SphereRun])


def run_material_features(run: SphereRun) -> set[str]:
    """material_features of every sphere of a run together: they share a finish and an
    interior, and differ in a solid colour, which matters only as see-through or not."""
    most = Color(0.0, 0.0, 0.0, float(run.color[:, 3].max()), float(run.color[:, 4].max()))
    return material_features(Material(Solid(most), run.finish, run.interior))


def _pigment_features(pigment, out: set) -> None:
    if isinstance(pigment, Checker):
        out.add("checker")
        _pigment_features(pigment.even, out)
        _pigment_features(pigment.odd, out)
    elif isinstance(pigment, Gradient):
        out.add("gradient")
    elif isinstance(pigment, ImageMap):
        out.add("image_map")


def _pigment_colors(pigment):
    if isinstance(pigment, Solid):
        yield pigment.color
    elif isinstance(pigment, Checker):
        yield from _pigment_colors(pigment.even)
        yield from _pigment_colors(pigment.odd)
    elif isinstance(pigment, Gradient):
        yield from (c for _, c in pigment.color_map)


def material_features(m: Material) -> set[str]:
    out: set[str] = set()
    _pigment_features(m.pigment, out)
    f = m.finish
    if any(f.emission):
        out.add("emission")
    if f.phong > 0:
        out.add("phong")
    if f.specular > 0:
        out.add("specular")
    if f.metallic > 0:
        out.add("metallic")
    if f.brilliance != 1.0:
        out.add("brilliance")
    r = f.reflection
    if any(r.min) or any(r.max):
        out.add("reflection")
        if r.fresnel:
            out.add("fresnel")
    if f.conserve_energy:
        out.add("conserve_energy")
    # Image maps may carry alpha, so they count as possibly transparent.
    transparent = isinstance(m.pigment, ImageMap) or any(
        c.filter > 0 or c.transmit > 0 for c in _pigment_colors(m.pigment))
    if transparent:
        out.add("transparency")
        if m.interior.ior != 1.0:
            out.add("refraction")
        if m.interior.fade_distance != 0.0:
            out.add("interior_fade")
    return out


def scene_features(scene: Scene) -> frozenset[str]:
    out: set[str] = set()
    from lang.defaults import MATERIAL
    objects, runs = split_runs(scene.objects)
    for run in runs:
        out.add("sphere")
        out |= run_material_features(run)
    for obj in walk_objects(objects):
        kind = shape_kind(obj.shape)
        if isinstance(obj.shape, Csg):
            if kind != "group":
                out.add("csg")
            if kind == "merge":
                out.add("merge")
        elif isinstance(obj.shape, Mesh) and obj.shape.file is not None:
            out.add("mesh_file")
        else:
            out.add(kind)
        if obj.transforms:
            out.add("transform")
        if obj.inverse:
            out.add("inverse")
        if obj.no_shadow:
            out.add("no_shadow")
        out |= material_features(obj.material or MATERIAL)
    for light in scene.lights:
        out.add("light_" + light.kind)
        if light.kind == "area" and light.jitter:
            out.add("area_jitter")
        if light.shadowless:
            out.add("shadowless")
        if light.fade_power > 0 and light.fade_distance != 0:
            out.add("light_fade")
    if scene.settings.antialias.method != "none":
        out.add("antialias")
    return frozenset(out)
