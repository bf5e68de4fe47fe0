"""Scene IR -> POV-Ray 3.7 scene description (SDL): a pure, deterministic translation.

`to_pov(scene)` writes every construct of the IR so that POV-Ray 3.7.0.10 renders what the IR
means, relying on none of POV-Ray's defaults (`docs/pov-semantics.md`, section 13 is the
recipe). What POV-Ray cannot express exactly is reported: a SceneError listing every such
place, or, with `approximate=True`, one warning per difference. Never a silent difference.

Layout of the output: `#version`, global settings, camera, background, lights, declared
materials and named objects, then the objects. Numbers are written with `repr` (shortest
round-trip), so the values POV-Ray reads are exactly the IR's doubles.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import PurePath
from typing import Callable, Iterable

import numpy as np

from lang import meshfile
from lang.defaults import CAMERA_LOOK_AT, CAMERA_UP, MATERIAL
from lang.errors import Diagnostic, SceneError
from lang.imagesize import image_size
from lang.ir import (Box, Camera, Checker, Color, Cone, Csg, Cylinder, Disc, Finish, Gradient,
                     ImageMap, Interior, Light, Material, Matrix, Mesh, Object, Pigment, Plane, Prism,
                     Pos, Rotate, Scale, Scene, SmoothTriangle, Solid, Sphere, SphereRun,
                     Torus, Translate, Triangle)
from lang.features import split_runs, top_parts

INDENT = "  "
ONE_LINE_LIMIT = 96  # a block whose body is one item stays on one line up to this width
MAX_BLEND_MAP_ENTRIES = 256  # POV-Ray's MAX_BLEND_MAP_ENTRIES: longer color_maps are rejected
INTERPOLATE_BILINEAR = 2  # image_map `interpolate 2` (imageutil.h BILINEAR); 0 is rejected,
#                           so nearest-pixel lookup is written as no `interpolate` at all
AREA_ADAPTIVE_FULL = 100  # LightSource's default Adaptive_Level: always subdivide fully
POV_EPSILON = 1e-10  # POV-Ray's EPSILON: its zero test for camera vectors
MAX_CAMERA_ANGLE = 180.0  # Parse_Camera: "Viewing angle has to be smaller than 180 degrees"
MAP_TYPE_PLANAR = 0  # image_map `map_type 0`: projected along z onto the unit square

# image_map file-type keywords by file extension (Parse_Image in parstxtr.cpp).
IMAGE_TYPES = {".png": "png", ".jpg": "jpeg", ".jpeg": "jpeg", ".tif": "tiff",
               ".tiff": "tiff", ".exr": "exr", ".hdr": "hdr", ".ppm": "ppm", ".pgm": "pgm",
               ".tga": "tga", ".gif": "gif", ".bmp": "bmp", ".iff": "iff"}

# Identifier prefixes for #declare: capitalised, so they can never be a POV-Ray keyword
# (all of which are lower case), and distinct per kind so names cannot collide.
TEXTURE_PREFIX = "Tex_"
INTERIOR_PREFIX = "Int_"
OBJECT_PREFIX = "Obj_"
MESH_PREFIX = "Mesh_"  # a mesh placed more than once: declared once (whitted instances it)
DEFAULT_TEXTURE = "Default_texture"
DEFAULT_INTERIOR = "Default_interior"
MAX_IDENTIFIER = 40  # keep declared names short; longer names are written inline instead


def to_pov(scene: Scene, width: int | None = None, height: int | None = None,
           approximate: bool = False, orient_planes: bool = False
           ) -> tuple[str, list[Diagnostic]]:
    """The POV-Ray 3.7 SDL text for `scene`, and the list of differences.

    width/height: the image size the text is for (default: the scene's settings); they only
    fix the camera's `right` vector when the IR leaves it to the image's aspect ratio.
    approximate: False raises SceneError listing every construct POV-Ray cannot express
    exactly; True writes the nearest equivalent and returns one warning per difference.
    orient_planes: turn top-level planes and discs to face the camera (`orient_top_level`).
    The builder already does this for every parsed scene (lang.orient), so it only matters
    for IR built by hand.
    """
    return translate(scene, width, height, approximate, orient_planes=orient_planes)


from lang.orient import face_camera as orient_top_level  # noqa: E402  (re-exported)


def translate(scene: Scene, width: int | None = None, height: int | None = None,
              approximate: bool = False, image_path: Callable[[str], str] | None = None,
              orient_planes: bool = False) -> tuple[str, list[Diagnostic]]:
    """`to_pov` with a hook: `image_path` maps an image_map's file to the name written
    (renderer.povray copies images next to the scene, because POV-Ray reads files only there)."""
    width, height = image_size(scene.settings, width, height)
    w = _Writer(scene, width, height,
                image_path or (lambda path: path), orient_planes)
    text = w.scene()
    if w.differences and not approximate:
        raise SceneError(w.differences)
    return text, list(w.differences)


# ------------------------------------------------------------------------------ formatting
class _NonFinite(ValueError):
    pass


def num(x: float) -> str:
    """A float exactly as POV-Ray should read it: shortest round-trip, '1' rather than '1.0'."""
    x = float(x)
    if not math.isfinite(x):
        raise _NonFinite(x)
    if x == 0.0:
        return "0"  # also -0.0: the sign of zero means nothing to POV-Ray's parser
    text = repr(x)
    return text[:-2] if text.endswith(".0") else text


def vec(v: Iterable[float]) -> str:
    return "<" + ", ".join(num(c) for c in v) + ">"


def nums(values: np.ndarray) -> list[str]:
    """`num` of every value of an array, in order, the same text (repr mapped in C; num's
    rules applied to the strings)."""
    values = np.asarray(values, np.float64).ravel()
    if not np.all(np.isfinite(values)):
        return [num(x) for x in values.tolist()]  # num raises at the first one
    if not len(values):
        return []
    # One string of every repr, each ended by a newline: a trailing ".0" is one replace
    # over it, where a test per string cost 0.6 microseconds each. Zeros of either sign are
    # made +0.0 first (num writes both as 0).
    text = "\n".join(map(repr, np.where(values == 0.0, 0.0, values).tolist())) + "\n"
    return text.replace(".0\n", "\n")[:-1].split("\n")


def vecs(rows: np.ndarray) -> list[str]:
    """`vec` of every row of an (n, 3) array, the same text, for a million rows in a second."""
    texts = nums(rows)
    return list(map("<{}, {}, {}>".format, texts[0::3], texts[1::3], texts[2::3]))


def colors(rows: np.ndarray) -> list[str]:
    """`color` of every row (r, g, b, filter, transmit) of an (n, 5) array, the same text."""
    rows = np.asarray(rows, np.float64).reshape(-1, 5)
    texts = nums(rows)
    out = []
    for k, (f, t) in enumerate(rows[:, 3:].tolist()):
        r, g, b, tf, tt = texts[5 * k:5 * k + 5]
        if f == 0.0 and t == 0.0:
            out.append(f"rgb <{r}, {g}, {b}>")
        elif t == 0.0:
            out.append(f"rgbf <{r}, {g}, {b}, {tf}>")
        elif f == 0.0:
            out.append(f"rgbt <{r}, {g}, {b}, {tt}>")
        else:
            out.append(f"rgbft <{r}, {g}, {b}, {tf}, {tt}>")
    return out


def index_triples(rows: np.ndarray) -> list[str]:
    """`<a, b, c>` of every row of an (n, 3) integer array."""
    flat = np.asarray(rows).ravel().tolist()
    return list(map("<{}, {}, {}>".format, flat[0::3], flat[1::3], flat[2::3]))


def rgb(v: Iterable[float]) -> str:
    return "rgb " + vec(v)


def color(c: Color) -> str:
    """The shortest colour keyword that carries every channel."""
    if c.filter == 0.0 and c.transmit == 0.0:
        return "rgb " + vec(c.rgb)
    if c.transmit == 0.0:
        return "rgbf " + vec(c.rgb + (c.filter,))
    if c.filter == 0.0:
        return "rgbt " + vec(c.rgb + (c.transmit,))
    return "rgbft " + vec(c.rgb + (c.filter, c.transmit))


def pov_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def block(head: str, body: list[str]) -> list[str]:
    """`head { body }`, on one line when the body is one short line."""
    if not body:
        return [head + " { }"]
    if len(body) == 1 and len(head) + len(body[0]) + 4 <= ONE_LINE_LIMIT:
        return [f"{head} {{ {body[0]} }}"]
    return [head + " {"] + [INDENT + line for line in body] + ["}"]


def transform_lines(transforms, inexact=None) -> list[str]:
    """Transforms in the order written; `inexact(pos, message)` hears of zero scales."""
    out = []
    for t in transforms:
        if isinstance(t, Translate):
            out.append("translate " + vec(t.v))
        elif isinstance(t, Rotate):
            out.append("rotate " + vec(t.v))
        elif isinstance(t, Scale):
            if inexact is not None and 0.0 in t.v:
                inexact(t.pos, "POV-Ray replaces a zero scale component by 1")
            out.append("scale " + vec(t.v))
        elif isinstance(t, Matrix):
            if inexact is not None and np.linalg.det(np.reshape(t.m[:9], (3, 3))) == 0.0:
                inexact(t.pos, "POV-Ray rejects a singular matrix")
            out.append("matrix " + vec(t.m))
        else:
            raise TypeError(t)
    return out


# ------------------------------------------------------------------------------- geometry
def _walk(objects):
    for obj in objects:
        yield obj
        if isinstance(obj.shape, Csg):
            yield from _walk(obj.shape.children)


def _pigments(p: Pigment):
    yield p
    if isinstance(p, Checker):
        yield from _pigments(p.even)
        yield from _pigments(p.odd)


def image_files(scene: Scene) -> list[str]:
    """Every image_map file the scene uses, in first-use order."""
    seen: dict[str, None] = {}
    objects = split_runs(scene.objects)[0]  # (a SphereRun's pigments are solid)
    materials = list(scene.materials) + [o.material for o in _walk(objects)
                                         if o.material is not None]
    for m in materials:
        for p in _pigments(m.pigment):
            if isinstance(p, ImageMap):
                seen.setdefault(p.file, None)
    return list(seen)


def _valid_identifier(name: str | None, prefix: str) -> bool:
    return (name is not None and name.isascii() and len(prefix + name) <= MAX_IDENTIFIER
            and (prefix + name).replace("_", "a").isalnum())


# -------------------------------------------------------------------------------- writer
class _Writer:
    """One translation: the text and the list of differences. Used once, then dropped."""

    def __init__(self, scene: Scene, width: int, height: int, image_path, orient_planes):
        self.s = scene
        self.width, self.height = width, height
        self.image_path = image_path
        self.differences: list[Diagnostic] = []
        # Named materials are declared once, and referenced where used unchanged.
        self.materials = {m.name: m for m in scene.materials
                          if _valid_identifier(m.name, TEXTURE_PREFIX)}
        # (a SphereRun stays one: written column by column, `sphere_run`)
        self.parts = [orient_top_level(o, scene.camera.location)
                      if orient_planes and type(o) is not SphereRun else o
                      for o in top_parts(scene.objects)]
        self.objects = [o for o in self.parts if type(o) is not SphereRun]
        self.declared_objects = self._declarable_objects()
        self.declared_meshes = self._shared_meshes()
        self.uses_default = any(o.material is None for o in self.objects)

    def inexact(self, pos: Pos, message: str) -> None:
        self.differences.append(Diagnostic(pos, message))

    def guarded(self, pos: Pos, what: str, emit: Callable[[], list[str]]) -> list[str]:
        try:
            return emit()
        except _NonFinite as e:
            self.inexact(pos, f"{what} has a non-finite number ({e.args[0]}); "
                              "POV-Ray cannot read it")
            return [f"// {what} left out: non-finite number"]

    # ------------------------------------------------------------------------ scene
    def scene(self) -> str:
        s = self.s
        lines = ["#version 3.7;",
                 f"// POV-Ray 3.7 translation of {s.file.replace(chr(10), ' ')}, written by "
                 "whitted (lang/pov.py).",
                 f"// Image {self.width}x{self.height}: pass +W{self.width} +H{self.height};"
                 " anti-aliasing is a command-line setting, not part of the scene.",
                 ""]
        lines += self.guarded(s.settings.pos, "settings", self.global_settings)
        lines += self.guarded(s.camera.pos, "camera", self.camera)
        lines.append("")
        for light in s.lights:
            lines += self.guarded(light.pos, "light", lambda: self.light(light))
        declares = []
        if self.uses_default:
            declares += self.declare_material(DEFAULT_TEXTURE, DEFAULT_INTERIOR, MATERIAL,
                                              "the default material (lang.defaults)")
        for name, m in self.materials.items():
            declares += self.guarded(m.pos, f"material '{name}'", lambda: self.declare_material(
                TEXTURE_PREFIX + name, INTERIOR_PREFIX + name, m, f"material {name}"))
        for mesh, name in self.declared_meshes.values():
            declares += self.guarded(mesh.pos, "mesh", lambda: (
                ["// a mesh placed more than once"]
                + block(f"#declare {name} = mesh2", self.mesh(mesh))))
        for name, obj in self.declared_objects.items():
            declares += self.guarded(obj.pos, f"object '{name}'", lambda: (
                [f"// object {name}"]
                + self.shape_lines(obj, f"#declare {OBJECT_PREFIX}{name} =", transforms=False)))
        if declares:
            lines += [""] + declares
        lines.append("")
        for obj in self.parts:
            if type(obj) is SphereRun:
                lines += self.sphere_run(obj)
            else:
                lines += self.guarded(obj.pos, "object", lambda: self.object(obj, top=True))
        return "\n".join(lines) + "\n"

    def sphere_run(self, run: SphereRun) -> list[str]:
        """`object` of every sphere of a run, the same lines (its numbers are all finite),
        made column by column; the finish and interior, which they share, written once."""
        finish = block("finish", self.finish_body(run.finish))
        interior = block("interior", self.interior_body(run.object(0).material))
        lines = []
        for c, r, col in zip(vecs(run.center), nums(run.radius), colors(run.color)):
            texture = block("texture", block("pigment", [col]) + finish)
            lines += block("sphere", [f"{c}, {r}"] + texture + interior)
        return lines

    def global_settings(self) -> list[str]:
        st = self.s.settings
        bg = st.background
        return block("global_settings", [
            "assumed_gamma 1.0  // colours are linear",
            f"max_trace_level {int(st.max_trace_level)}",
            f"adc_bailout {num(st.adc_bailout)}",
            f"ambient_light {rgb(st.ambient_light)}",
        ]) + [f"background {{ {color(bg)} }}"]

    def camera(self) -> list[str]:
        c: Camera = self.s.camera
        right = c.right if c.right is not None else (self.width / self.height, 0.0, 0.0)
        up = c.up if c.up is not None else CAMERA_UP
        if c.look_at is not None:
            d = np.subtract(c.look_at, c.location)
            if float(np.dot(d, d)) < POV_EPSILON:
                self.inexact(c.pos, "camera: POV-Ray rejects a look_at equal to the location")
            elif np.all(np.abs(np.cross(c.sky, d / np.linalg.norm(d))) < POV_EPSILON):
                self.inexact(c.pos, "camera: sky is parallel to the viewing direction; POV-Ray "
                                    "then keeps the right vector it had, unrotated")
        if c.angle is not None and not 0.0 < c.angle < MAX_CAMERA_ANGLE:
            self.inexact(c.pos, f"camera: POV-Ray needs 0 < angle < {num(MAX_CAMERA_ANGLE)} "
                                f"(it ignores angles <= 0 and rejects larger ones)")
        note = "  // x * width/height" if c.right is None else ""
        if (c.kind == "orthographic" and c.angle is None and c.up is None
                and c.right is None):
            # Sized from |look_at - location| / |direction|. POV-Ray does that only when it is
            # given neither up nor right, and `right` must be written (its default is 1.33):
            # so both are written already scaled, which turns its own scaling off.
            look = c.look_at if c.look_at is not None else CAMERA_LOOK_AT
            k1 = float(np.linalg.norm(np.subtract(look, c.location)))
            k2 = float(np.linalg.norm(c.direction))
            if k1 > POV_EPSILON and k2 > POV_EPSILON:
                right, up = tuple(np.multiply(right, k1 / k2)), tuple(np.multiply(up, k1 / k2))
                note = "  // scaled by |look_at - location| / |direction|, as POV-Ray would"
        body = [c.kind,
                "// POV-Ray applies these in this fixed order, whatever the order written",
                f"right {vec(right)}" + note,
                f"direction {vec(c.direction)}"]
        if c.angle is not None:
            body.append(f"angle {num(c.angle)}")
        body += [f"up {vec(up)}", f"sky {vec(c.sky)}", f"location {vec(c.location)}"]
        if c.look_at is not None:  # without it POV-Ray does not turn the camera
            body.append(f"look_at {vec(c.look_at)}")
        return block("camera", body)

    # ------------------------------------------------------------------------ lights
    def light(self, light: Light) -> list[str]:
        body = [f"{vec(light.location)}, {rgb(light.color)}"]
        shadowless = light.shadowless
        if light.kind == "spot":
            # `spotlight` resets radius/falloff/tightness, so it comes first.
            body += ["spotlight", f"point_at {vec(light.point_at)}",
                     f"radius {num(light.radius)}", f"falloff {num(light.falloff)}",
                     f"tightness {num(light.tightness)}"]
            if shadowless:
                self.inexact(light.pos, "a shadowless spot light cannot be written for "
                                        "POV-Ray: `spotlight` and `shadowless` overwrite each "
                                        "other; written as a spot light that casts shadows")
                shadowless = False
        elif light.kind == "parallel":
            body += ["parallel", f"point_at {vec(light.point_at)}"]
        elif light.kind == "area":
            body.append(f"area_light {vec(light.axis1)}, {vec(light.axis2)}, "
                        f"{int(light.size1)}, {int(light.size2)}")
            body.append(f"adaptive {AREA_ADAPTIVE_FULL}  // subdivide fully")
            if light.jitter:
                self.inexact(light.pos, "area light jitter: POV-Ray's random sample offsets "
                                        "differ from whitted's seeded ones; written as "
                                        "POV-Ray's own `jitter`")
                body.append("jitter")
        elif light.kind != "point":
            raise ValueError(f"unknown light kind {light.kind!r}")
        if shadowless:
            body.append("shadowless  // no shadows, and no highlights")
        body.append(f"fade_distance {num(light.fade_distance)} "
                    f"fade_power {num(light.fade_power)}")
        return block("light_source", body)

    # --------------------------------------------------------------------- materials
    def declare_material(self, tex: str, interior: str, m: Material, what: str) -> list[str]:
        return ([f"// {what}"] + block(f"#declare {tex} = texture", self.texture_body(m))
                + block(f"#declare {interior} = interior", self.interior_body(m)))

    def material_lines(self, m: Material) -> list[str]:
        if m.name is not None and self.materials.get(m.name) == m:
            return [f"texture {{ {TEXTURE_PREFIX}{m.name} }}",
                    f"interior {{ {INTERIOR_PREFIX}{m.name} }}"]
        return (block("texture", self.texture_body(m))
                + block("interior", self.interior_body(m)))

    def texture_body(self, m: Material) -> list[str]:
        return self.pigment(m.pigment) + block("finish", self.finish_body(m.finish))

    def pigment(self, p: Pigment) -> list[str]:
        return block("pigment", self.pigment_body(p))

    def pigment_body(self, p: Pigment) -> list[str]:
        if isinstance(p, Solid):
            return [color(p.color)]
        if isinstance(p, Checker):
            if isinstance(p.even, Solid) and isinstance(p.odd, Solid):
                body = [f"checker {color(p.even.color)}, {color(p.odd.color)}"]
            else:
                even, odd = self.pigment(p.even), self.pigment(p.odd)
                even[-1] += ","
                body = ["checker  // even cells first"] + [INDENT + x for x in even + odd]
            return body + transform_lines(p.transforms, self.inexact)
        if isinstance(p, Gradient):
            if len(p.color_map) > MAX_BLEND_MAP_ENTRIES:
                self.inexact(p.pos, f"POV-Ray allows at most {MAX_BLEND_MAP_ENTRIES} "
                                    f"color_map entries, this one has {len(p.color_map)}")
            entries = [f"[{num(v)} {color(c)}]" for v, c in p.color_map]
            return ([f"gradient {vec(p.direction)}"] + block("color_map", entries)
                    + transform_lines(p.transforms, self.inexact))
        if isinstance(p, ImageMap):
            return self.image_map(p) + transform_lines(p.transforms, self.inexact)
        raise TypeError(p)

    def image_map(self, p: ImageMap) -> list[str]:
        path = self.image_path(p.file)
        kind = IMAGE_TYPES.get(PurePath(p.file).suffix.lower())
        if kind is None:
            self.inexact(p.pos, f"image_map: POV-Ray cannot read {PurePath(p.file).suffix!r} "
                                f"files; it reads {', '.join(sorted(set(IMAGE_TYPES)))}")
            kind = "png"
        if not path.isascii():
            self.inexact(p.pos, "image_map: POV-Ray reads ASCII file names only")
        body = [f"{kind} {pov_string(path)}", f"map_type {MAP_TYPE_PLANAR}"]
        if p.interpolate == "bilinear":
            body.append(f"interpolate {INTERPOLATE_BILINEAR}  // bilinear")
        elif p.interpolate != "nearest":
            raise ValueError(f"unknown interpolation {p.interpolate!r}")
        if p.once:
            body.append("once")
        return block("image_map", body)

    def finish_body(self, f: Finish) -> list[str]:
        r = f.reflection
        body = [f"ambient {rgb(f.ambient)}  emission {rgb(f.emission)}",
                f"diffuse {num(f.diffuse)}  brilliance {num(f.brilliance)}",
                f"phong {num(f.phong)}  phong_size {num(f.phong_size)}",
                f"specular {num(f.specular)}  roughness {num(f.roughness)}  "
                f"metallic {num(f.metallic)}",
                f"reflection {{ {rgb(r.min)}, {rgb(r.max)} fresnel {'on' if r.fresnel else 'off'}"
                f" falloff {num(r.falloff)} exponent 1 metallic 0 }}"]
        # POV-Ray's conserve_energy takes no value: off is its absence.
        body.append("conserve_energy" if f.conserve_energy else "// conserve_energy off")
        return body

    def interior_body(self, m: Material) -> list[str]:
        i: Interior = m.interior
        return [f"ior {num(i.ior)}  fade_distance {num(i.fade_distance)}  "
                f"fade_power {num(i.fade_power)}  fade_color {rgb(i.fade_color)}"]

    # ----------------------------------------------------------------------- objects
    def _declarable_objects(self) -> dict[str, Object]:
        """Named objects whose every use shares shape, material and flags: declared once,
        in dependency order (an object is declared after the named objects inside it)."""
        uses: dict[str, list[Object]] = {}

        def post_order(objs):
            for o in objs:
                if isinstance(o.shape, Csg):
                    post_order(o.shape.children)
                if _valid_identifier(o.name, OBJECT_PREFIX) and not _unwritable_mesh(o.shape):
                    uses.setdefault(o.name, []).append(o)

        post_order(self.objects)
        return {name: objs[0] for name, objs in uses.items()
                if all(_body_key(o) == _body_key(objs[0]) for o in objs)}

    def _shared_meshes(self) -> dict[int, tuple[Mesh, str]]:
        """Meshes (by the id() of the shape `use` shares) placed more than once: each is
        declared once, bare, and placed with `object`, so its triangles are written once
        (a thousand placements of a teapot are a thousand short lines)."""
        seen: dict[int, tuple[Mesh, int]] = {}
        done: set[int] = set()

        def walk(objs):
            for o in objs:
                if isinstance(o.shape, Csg):
                    if id(o.shape) not in done:  # a shared CSG's children: counted once ...
                        done.add(id(o.shape))
                        walk(o.shape.children)
                    else:  # ... and its meshes are shared by its every use
                        for k in _meshes_in(o.shape):
                            if k in seen:
                                seen[k] = (seen[k][0], 2)
                elif isinstance(o.shape, Mesh) and not _unwritable_mesh(o.shape):
                    m, n = seen.get(id(o.shape), (o.shape, 0))
                    seen[id(o.shape)] = (m, n + 1)

        walk(self.objects)
        shared = [m for m, n in seen.values() if n >= 2]
        return {id(m): (m, f"{MESH_PREFIX}{k + 1}") for k, m in enumerate(shared)}

    def object(self, obj: Object, top: bool) -> list[str]:
        """An object: shape, material, flags, then transforms, which therefore move the
        material's patterns with the shape, as the IR means."""
        if _unwritable_mesh(obj.shape):
            mesh = obj.shape
            self.inexact(mesh.pos, "POV-Ray rejects a mesh without faces")
            return ["// mesh left out: no faces"]
        if obj.name is not None and self.declared_objects.get(obj.name) is not None \
                and _body_key(self.declared_objects[obj.name]) == _body_key(obj):
            body = self.default_material_lines() if obj.material is None and top else []
            body += transform_lines(obj.transforms, self.inexact)
            head = f"object {{ {OBJECT_PREFIX}{obj.name}"
            return [head + " }"] if not body else [head] + [INDENT + x for x in body] + ["}"]
        lines = self.shape_lines(obj, None, transforms=True, top=top)
        return ([f"// {obj.name}"] if obj.name else []) + lines

    def default_material_lines(self) -> list[str]:
        return [f"texture {{ {DEFAULT_TEXTURE} }}", f"interior {{ {DEFAULT_INTERIOR} }}"]

    def shape_lines(self, obj: Object, head: str | None, transforms: bool,
                    top: bool = False) -> list[str]:
        kind, body = self.shape(obj)
        if obj.material is not None:
            body += self.material_lines(obj.material)
        elif top:
            body += self.default_material_lines()
        if obj.inverse:
            body.append("inverse")
        if obj.no_shadow:
            body.append("no_shadow")
        if transforms:
            body += transform_lines(obj.transforms, self.inexact)
        return block(kind if head is None else f"{head} {kind}", body)

    def shape(self, obj: Object) -> tuple[str, list[str]]:
        s = obj.shape
        if isinstance(s, Sphere):
            return "sphere", [f"{vec(s.center)}, {num(s.radius)}"]
        if isinstance(s, Plane):
            return "plane", [f"{vec(s.normal)}, {num(s.offset)}"]
        if isinstance(s, Box):
            return "box", [f"{vec(s.corner1)}, {vec(s.corner2)}"]
        if isinstance(s, Cylinder):
            return "cylinder", [f"{vec(s.base)}, {vec(s.cap)}, {num(s.radius)}"
                                + (" open" if s.open else "")]
        if isinstance(s, Cone):
            return "cone", [f"{vec(s.base)}, {num(s.base_radius)}, {vec(s.cap)}, "
                            f"{num(s.cap_radius)}" + (" open" if s.open else "")]
        if isinstance(s, Disc):
            hole = f", {num(s.hole_radius)}" if s.hole_radius != 0.0 else ""
            return "disc", [f"{vec(s.center)}, {vec(s.normal)}, {num(s.radius)}{hole}"]
        if isinstance(s, Torus):
            return "torus", [f"{num(s.major)}, {num(s.minor)}"]
        if isinstance(s, Triangle):
            return "triangle", [f"{vec(s.a)}, {vec(s.b)}, {vec(s.c)}"]
        if isinstance(s, SmoothTriangle):
            return "smooth_triangle", [f"{vec(s.a)}, {vec(s.na)},", f"{vec(s.b)}, {vec(s.nb)},",
                                       f"{vec(s.c)}, {vec(s.nc)}"]
        if isinstance(s, Mesh):
            if id(s) in self.declared_meshes:
                return "object", [self.declared_meshes[id(s)][1]]
            return "mesh2", self.mesh(s)
        if isinstance(s, Prism):
            sweep = "conic_sweep" if s.conic else "linear_sweep"
            pts = [vec(p) for p in s.points]
            rows = [", ".join(pts[k:k + 8]) for k in range(0, len(pts), 8)]
            return "prism", ([f"{sweep} linear_spline {num(s.height1)}, {num(s.height2)}, "
                              f"{len(pts)},"] + [r + "," for r in rows[:-1]] + rows[-1:]
                             + (["open"] if s.open else []))
        if isinstance(s, Csg):
            op = "union" if s.op == "group" else s.op
            body = ["// group: a union"] if s.op == "group" else []
            for child in s.children:
                body += self.object(child, top=False)
            return op, body
        raise TypeError(s)

    def mesh(self, m: Mesh) -> list[str]:
        if m.file is None and m.normals and len(m.normals) != len(m.vertices):
            self.inexact(m.pos, f"mesh has {len(m.normals)} normals for {len(m.vertices)} "
                                "vertices; written flat, without its normals")
            m = dataclasses.replace(m, normals=())
        v, faces, normals, nfaces = meshfile.triangles(m)
        body = _counted("vertex_vectors", vecs(v))
        if normals is not None:
            body += _counted("normal_vectors", vecs(normals))
        body += _counted("face_indices", index_triples(faces))
        if normals is not None and not (len(normals) == len(v) and np.array_equal(nfaces, faces)):
            # Otherwise POV-Ray indexes the normals by the face indices.
            body += _counted("normal_indices", index_triples(nfaces))
        return body


def _counted(head: str, items: list[str]) -> list[str]:
    """A mesh2 section: the count, then one item per line."""
    return ([head + " {", f"{INDENT}{len(items)},"] + [INDENT + x + "," for x in items[:-1]]
            + [INDENT + x for x in items[-1:]] + ["}"])


def _meshes_in(shape) -> list[int]:
    """id()s of the meshes anywhere in a shape (each shared CSG shape walked once)."""
    out, seen, todo = [], set(), [shape]
    while todo:
        s = todo.pop()
        if isinstance(s, Mesh):
            out.append(id(s))
        elif isinstance(s, Csg) and id(s) not in seen:
            seen.add(id(s))
            todo.extend(c.shape for c in s.children)
    return out


def _unwritable_mesh(shape) -> bool:
    """A mesh POV-Ray cannot be given: one without faces."""
    return isinstance(shape, Mesh) and shape.file is None and not shape.faces


def _body_key(obj: Object):
    """What a declared object holds: all but the per-use transforms."""
    return (obj.shape, obj.material, obj.inverse, obj.no_shadow)
