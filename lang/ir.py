"""The typed scene IR: frozen dataclasses, fully resolved, knowing nothing of lark or Numba.

Every node carries `pos`, its source position. Positions are excluded from equality so that a
scene and its canonical re-print compare equal. Vectors are `(x, y, z)` tuples of floats in
POV-Ray's left-handed frame (x right, y up, z into the screen); angles are degrees.
Defaults live in `lang/defaults.py`, not here: the builder fills every field.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass, field
from typing import NamedTuple, Union

Vec3 = tuple[float, float, float]


class Pos(NamedTuple):
    """A source position. A named tuple, not a dataclass like the rest: a parse makes one per
    token, and a tuple is made in a third of the time."""

    file: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"


NOWHERE = Pos("<generated>", 0, 0)


def _pos() -> Pos:
    return field(default=NOWHERE, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Color:
    """Linear RGB with POV-Ray's filter (tinted pass-through) and transmit (untinted)."""

    r: float
    g: float
    b: float
    filter: float = 0.0
    transmit: float = 0.0

    @property
    def rgb(self) -> Vec3:
        return (self.r, self.g, self.b)


# ---------------------------------------------------------------------------------- transforms
@dataclass(frozen=True, slots=True)
class Translate:
    v: Vec3
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Rotate:
    """Degrees about x, then y, then z (POV-Ray's order)."""

    v: Vec3
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Scale:
    v: Vec3
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Matrix:
    """POV-Ray's row-major 4x3 matrix: p' = (x, y, z, 1) * M; the last row is the translation."""

    m: tuple[float, ...]  # 12 values
    pos: Pos = _pos()


Transform = Union[Translate, Rotate, Scale, Matrix]


# ------------------------------------------------------------------------------------ pigments
@dataclass(frozen=True, slots=True)
class Solid:
    color: Color
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Checker:
    """POV-Ray's checker: cell parity of floor(x)+floor(y)+floor(z); even cells get `even`."""

    even: "Pigment"
    odd: "Pigment"
    transforms: tuple[Transform, ...] = ()
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Gradient:
    """Ramp along a unit `direction`; `color_map` is sorted (value, colour) entries in [0, 1]."""

    direction: Vec3
    color_map: tuple[tuple[float, Color], ...]
    transforms: tuple[Transform, ...] = ()
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class ImageMap:
    """Planar image map onto the unit square of the x-y plane, top row at y = 1."""

    file: str  # absolute path, resolved against the scene file
    interpolate: str = "nearest"  # "nearest" | "bilinear"
    once: bool = False
    transforms: tuple[Transform, ...] = ()
    pos: Pos = _pos()


Pigment = Union[Solid, Checker, Gradient, ImageMap]


# ------------------------------------------------------------------------------------ finishes
@dataclass(frozen=True, slots=True)
class Reflection:
    """POV-Ray's reflection block: min/max colours, falloff exponent, exact Fresnel on request."""

    min: Vec3
    max: Vec3
    falloff: float
    fresnel: bool
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Finish:
    ambient: Vec3
    emission: Vec3
    diffuse: float
    brilliance: float
    phong: float
    phong_size: float
    specular: float
    roughness: float
    metallic: float
    reflection: Reflection
    conserve_energy: bool
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Interior:
    ior: float
    fade_distance: float
    fade_power: float
    fade_color: Vec3
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Material:
    pigment: Pigment
    finish: Finish
    interior: Interior
    name: str | None = None  # set when the material is a named one used unchanged
    pos: Pos = _pos()


# ---------------------------------------------------------------------------------- primitives
@dataclass(frozen=True, slots=True)
class Sphere:
    center: Vec3
    radius: float
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Plane:
    """The surface dot(normal, p) = offset with a unit normal; inside is dot(normal, p) < offset."""

    normal: Vec3
    offset: float
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Box:
    corner1: Vec3
    corner2: Vec3
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Cylinder:
    base: Vec3
    cap: Vec3
    radius: float
    open: bool = False
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Cone:
    base: Vec3
    base_radius: float
    cap: Vec3
    cap_radius: float
    open: bool = False
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Disc:
    """Flat disc with a unit normal; inside (for CSG) is the half-space behind the normal."""

    center: Vec3
    normal: Vec3
    radius: float
    hole_radius: float = 0.0
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Torus:
    """In the x-z plane around the y axis, centred at the origin (POV-Ray's placement)."""

    major: float
    minor: float
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Triangle:
    a: Vec3
    b: Vec3
    c: Vec3
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class SmoothTriangle:
    a: Vec3
    b: Vec3
    c: Vec3
    na: Vec3  # unit vertex normals
    nb: Vec3
    nc: Vec3
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Mesh:
    """Inline triangles (`vertices`, `faces`, optional per-vertex unit `normals`), or a `file`
    (OBJ or PLY; its resolved path: `lang.meshfile.triangles` reads it, once). `flat`: no
    shading normals (a file mesh is otherwise smooth, with the file's normals or normals
    computed per vertex)."""

    vertices: tuple[Vec3, ...] = ()
    faces: tuple[tuple[int, int, int], ...] = ()
    normals: tuple[Vec3, ...] = ()
    file: str | None = None
    flat: bool = False
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Prism:
    """POV-Ray's prism with straight edges (linear_spline): an outline of <x, z> points swept
    along y from height1 to height2 (height1 < height2), or with `conic` scaled by y on the
    way (conic_sweep: the outline at height y is the points times y). The points are one or
    more closed sub-outlines, each ending with its first point again; inside is decided by
    the even-odd rule over all their edges (`prism_edges`), so an outline within another is a
    hole. `open`: no caps."""

    height1: float
    height2: float
    points: tuple[tuple[float, float], ...]
    conic: bool = False
    open: bool = False
    pos: Pos = _pos()


# Two prism points within this of each other are the same point when an outline's closing is
# looked for: POV-Ray's own test (EPSILON in its Parse_Prism), kept absolute so that both
# renderers read the same outlines from the same numbers.
PRISM_SAME_POINT = 1e-10


def prism_edges(points) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The edges of a prism's outlines as POV-Ray reads them (Compute_Prism): each point to
    the next, except from a point that closes its sub-outline to the next one's start."""
    edges = []
    first = points[0]
    i = 0
    while i < len(points) - 1:
        a, b = points[i], points[i + 1]
        edges.append((a, b))
        if abs(b[0] - first[0]) < PRISM_SAME_POINT and abs(b[1] - first[1]) < PRISM_SAME_POINT:
            i += 1  # b closes this outline: the next one starts after it
            if i + 1 < len(points):
                first = points[i + 1]
        i += 1
    return edges


CSG_OPS = ("group", "union", "intersection", "difference", "merge")


@dataclass(frozen=True, slots=True)
class Csg:
    """`group` and `union` keep every surface; `merge` drops inner ones; `difference` is the
    first child minus the rest; `intersection` keeps what is inside all children."""

    op: str
    children: tuple["Object", ...]
    pos: Pos = _pos()


Shape = Union[Sphere, Plane, Box, Cylinder, Cone, Disc, Torus, Triangle, SmoothTriangle, Mesh, Prism,
              Csg]

# Each primitive's block: its parameter keywords and the form of the value after each.
# The grammar's shape rules (lang/_parser.py `grammar`), the fast reader's table
# (lang/descent.py), the keyword lists and the feature names all come from here, so a new
# kind is its dataclass above, its entries here and in `_KIND_OF`, and its builder.
ONE, TWO, THREE, FLAG, LIST, STRING = "e", "e2", "e3", "b", "list", "string"  # (descent's codes)
SHAPE_PARAMS = {
    "sphere": {"center": ONE, "radius": ONE},
    "plane": {"normal": ONE, "offset": ONE},
    "box": {"corner1": ONE, "corner2": ONE},
    "cylinder": {"base": ONE, "cap": ONE, "radius": ONE, "open": FLAG},
    "cone": {"base": ONE, "base_radius": ONE, "cap": ONE, "cap_radius": ONE, "open": FLAG},
    "disc": {"center": ONE, "normal": ONE, "radius": ONE, "hole_radius": ONE},
    "torus": {"major": ONE, "minor": ONE},
    "triangle": {"corners": THREE},
    "smooth_triangle": {"corners": THREE, "normals": THREE},
    # vertices; faces as <i, j, k> indices into them; normals one per vertex; file an OBJ or
    # PLY file; flat: no shading normals
    "mesh": {"vertices": LIST, "faces": LIST, "normals": LIST, "file": STRING, "flat": FLAG},
    # points: <x, z> corners in order; conic_sweep: the outline scaled by y; open: no caps
    "prism": {"height1": ONE, "height2": ONE, "points": LIST, "conic_sweep": FLAG,
              "open": FLAG},
}
PRIMITIVE_KINDS = tuple(SHAPE_PARAMS)


def shape_kind(shape: Shape) -> str:
    """The language's keyword for a shape."""
    if isinstance(shape, Csg):
        return shape.op
    return _KIND_OF[type(shape)]


_KIND_OF = {Sphere: "sphere", Plane: "plane", Box: "box", Cylinder: "cylinder", Cone: "cone",
            Disc: "disc", Torus: "torus", Triangle: "triangle",
            SmoothTriangle: "smooth_triangle", Mesh: "mesh", Prism: "prism"}


@dataclass(frozen=True, slots=True)
class Object:
    """A shape placed in the scene.

    `transforms` apply in the order written, to the shape and to its material's patterns.
    `material` None means: inherit the parent's (POV-Ray's CSG rule), or the default material
    at the top level. `name` is the named object this one was instanced from, if any.
    """

    shape: Shape
    material: Material | None = None
    transforms: tuple[Transform, ...] = ()
    inverse: bool = False
    no_shadow: bool = False
    name: str | None = field(default=None, compare=False)  # provenance, like pos
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True, eq=False)
class SphereRun:
    """Top-level spheres written one after another with literal values and a solid colour,
    `sphere { center <x, y, z> radius r material { pigment rgb <r, g, b> } }` (or `pigment`
    for `material { pigment }`): what an exporter writes, a large scene's bulk. They are kept
    as arrays, not as an Object apiece (four IR nodes and three positions each), and read as
    the Objects they stand for (`object`, `objects`; a scene's `Objects` does this). The
    arrays are read-only.

    `center` (n, 3), `radius` (n,), `color` (n, 5: r, g, b, filter, transmit), float64; `at`
    (n, 6) int32: the line and column of each object (its `sphere`), of its material (its
    `pigment` word) and of its colour; all share `finish` and `interior`."""

    file: str
    center: object  # numpy arrays (the IR knows nothing of how they were made)
    radius: object
    color: object
    at: object
    finish: Finish
    interior: Interior

    def __len__(self) -> int:
        return len(self.radius)

    @staticmethod
    def joined(runs) -> "SphereRun":
        """Runs of one file, finish and interior, one after another, as one."""
        import numpy as np
        first = runs[0]
        if len(runs) == 1:
            return first
        arrays = [np.concatenate([getattr(r, name) for r in runs])
                  for name in ("center", "radius", "color", "at")]
        for a in arrays:
            a.flags.writeable = False
        return SphereRun(first.file, *arrays, first.finish, first.interior)

    def object(self, i: int) -> Object:
        return self._make(self.center[i].tolist(), float(self.radius[i]),
                          self.color[i].tolist(), self.at[i].tolist())

    def objects(self):
        """Every sphere's Object, in order."""
        for c, r, col, at in zip(self.center.tolist(), self.radius.tolist(),
                                 self.color.tolist(), self.at.tolist()):
            yield self._make(c, r, col, at)

    def _make(self, c, r, col, at) -> Object:
        f = self.file
        here = Pos(f, at[0], at[1])
        return Object(Sphere(tuple(c), r, pos=here),
                      Material(Solid(Color(*col), pos=Pos(f, at[4], at[5])), self.finish,
                               self.interior, None, pos=Pos(f, at[2], at[3])),
                      pos=here)


class Objects:
    """A scene's top-level objects when some are SphereRuns: a read-only sequence of
    Objects, equal to the tuple of them (elsewhere `Scene.objects` is that tuple). `parts`
    holds the Objects and SphereRuns in order, for a reader that takes runs whole (the
    renderer's packer)."""

    __slots__ = ("parts", "_ends")

    def __init__(self, parts):
        self.parts = tuple(parts)
        ends, n = [], 0
        for p in self.parts:
            n += len(p) if type(p) is SphereRun else 1
            ends.append(n)
        self._ends = tuple(ends)

    def __len__(self) -> int:
        return self._ends[-1] if self._ends else 0

    def __iter__(self):
        for p in self.parts:
            if type(p) is SphereRun:
                yield from p.objects()
            else:
                yield p

    def __getitem__(self, i):
        if isinstance(i, slice):
            return tuple(self)[i]
        n = len(self)
        i = i.__index__()
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError("object index out of range")
        k = bisect_right(self._ends, i)
        p = self.parts[k]
        return p.object(i - (self._ends[k] - len(p))) if type(p) is SphereRun else p

    def __eq__(self, other):
        if not isinstance(other, (tuple, list, Objects)):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other))

    def __hash__(self) -> int:
        return hash(tuple(self))

    def __repr__(self) -> str:
        return f"Objects({len(self)} objects, {len(self.parts)} parts)"


# ------------------------------------------------------------------------- camera and lights
@dataclass(frozen=True, slots=True)
class Camera:
    """POV-Ray's camera. `right` None means x * width/height of the rendered image (POV-Ray's own
    default is 1.33 x; the translator always writes it out). `angle` None keeps `direction`.
    `look_at` None: the camera is not turned, it looks along `direction` (POV-Ray turns it only
    when look_at is given). `up` None: y, not given (an orthographic camera given neither up
    nor right is sized from |look_at - location|, as POV-Ray does)."""

    kind: str  # "perspective" | "orthographic"
    location: Vec3
    look_at: Vec3 | None
    angle: float | None
    up: Vec3 | None
    right: Vec3 | None
    sky: Vec3
    direction: Vec3
    pos: Pos = _pos()


LIGHT_KINDS = ("point", "spot", "parallel", "area")
# Every light parameter keyword (of any kind: lang/build.py LIGHT_PARAMS says which kind
# takes which) and the form of its value, as SHAPE_PARAMS: the grammar's `light_item` and
# the fast reader's table are made from it.
LIGHT_SYNTAX = {"location": ONE, "color": ONE, "colour": ONE, "point_at": ONE, "radius": ONE,
                "falloff": ONE, "tightness": ONE, "axis1": ONE, "axis2": ONE, "samples": TWO,
                "jitter": FLAG, "seed": ONE, "shadowless": FLAG, "fade_distance": ONE,
                "fade_power": ONE}


@dataclass(frozen=True, slots=True)
class Light:
    """A light source. `spot` uses point_at/radius/falloff/tightness (degrees); `parallel` shines
    along point_at - location everywhere; `area` is a point light whose shadows are sampled over
    a size1 x size2 grid spanning axis1 and axis2 (optional jitter from a fixed seed)."""

    kind: str
    location: Vec3
    color: Vec3
    point_at: Vec3
    radius: float
    falloff: float
    tightness: float
    axis1: Vec3
    axis2: Vec3
    size1: int
    size2: int
    jitter: bool
    seed: int
    shadowless: bool
    fade_distance: float
    fade_power: float
    pos: Pos = _pos()


# ----------------------------------------------------------------------------------- settings
AA_METHODS = ("none", "grid", "pov", "adaptive")


@dataclass(frozen=True, slots=True)
class Antialias:
    """`grid`: n x n samples per pixel, box-averaged. `pov`: POV-Ray's method 1 weighting,
    (centre + n x n grid) / (n*n + 1). `adaptive`: POV-Ray's method 2, corner samples recursively
    subdivided where they differ by `threshold`, down to `depth`."""

    method: str
    samples: int = 1
    threshold: float = 0.0
    depth: int = 1
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Settings:
    width: int
    height: int
    antialias: Antialias
    background: Color
    ambient_light: Vec3
    max_trace_level: int
    adc_bailout: float
    pos: Pos = _pos()


@dataclass(frozen=True, slots=True)
class Scene:
    settings: Settings
    camera: Camera
    lights: tuple[Light, ...]
    objects: tuple[Object, ...]
    materials: tuple[Material, ...] = ()  # the named materials, in definition order
    file: str = field(default="<string>", compare=False)
    pos: Pos = _pos()

    @property
    def features(self) -> frozenset[str]:
        from lang.features import scene_features
        return scene_features(self)
