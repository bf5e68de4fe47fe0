"""Syntax tree -> validated IR: names and includes resolved, defaults filled, every value
checked. Problems are collected and raised together as one SceneError."""

from __future__ import annotations

import dataclasses
import difflib
import gc
import math
import os
import stat
from pathlib import Path

from lang import defaults, meshfile
from lang._parser import MAX_NESTING, StreamStopped, parse_syntax, stream_syntax
from lang.colors import COLORS
from lang.geometry import DEGENERATE_REL, collinear, flat_axis, zero_axis
from lang.geometry import cross as _cross, length as _length, normalize as _normalize, sub as _sub
from lang.errors import Diagnostic, FilePos, SceneError, clip, quote
from lang.evaluate import (BUILTINS, EvalError, Poisoned, Vector, as_color, color_problem,
                           evaluate, type_name)
from lang.ir import (Antialias, Box, Camera, Checker, Color, Cone, Csg, Cylinder, Disc,
                     Finish, Gradient, ImageMap, Interior, Light, Material, Matrix, Mesh,
                     Object, Plane, Pos, Reflection, Rotate, Scale, Scene, Settings,
                     SmoothTriangle, Solid, Sphere, SphereRun, Torus, Translate, Triangle)
from lang.ir import Objects
from lang.ir import PRISM_SAME_POINT, Prism
from lang.literal import Names, literal_objects
from lang.orient import face_camera
from lang.syntax import Block, Expr, Param, Stmt
from lang.transform import LOG_MAX_SCALE, LOG_MIN_SCALE, describe_factor, log_add, log_bounds


SHAPE_KINDS = ("sphere", "plane", "box", "cylinder", "cone", "disc", "torus", "triangle",
               "smooth_triangle", "mesh", "prism")
CSG_KINDS = ("group", "union", "intersection", "difference", "merge")
OBJECT_KINDS = SHAPE_KINDS + CSG_KINDS + ("use",)
TRANSFORMS = ("translate", "rotate", "scale", "matrix")
FLAGS = ("inverse", "no_shadow")
NO_INSIDE = ("triangle", "smooth_triangle", "mesh")

# Words that an expression reads as keywords: a value (`let`) named so could never be used.
# Materials and objects are named where no expression is read, so these names are theirs to use.
EXPRESSION_KEYWORDS = ("color", "colour", "rgb", "rgbf", "rgbt", "rgbft", "true", "false", "on",
                       "off")

LIGHT_PARAMS = {
    "point": ("location", "color", "shadowless", "fade_distance", "fade_power"),
    "spot": ("location", "color", "shadowless", "fade_distance", "fade_power",
             "point_at", "radius", "falloff", "tightness"),
    "parallel": ("location", "color", "shadowless", "fade_distance", "fade_power",
                 "point_at"),
    "area": ("location", "color", "shadowless", "fade_distance", "fade_power",
             "axis1", "axis2", "samples", "jitter", "seed"),
}
LIGHT_REQUIRED = {"point": ("location",), "spot": ("location", "point_at"),
                  "parallel": ("location", "point_at"),
                  "area": ("location", "axis1", "axis2", "samples")}

MAX_IMAGE_SIDE = 1 << 15  # larger images are a typo, not a render
MAX_AA_SAMPLES = 16
MAX_AREA_SAMPLES = 64

# Include statements carried out in one scene, counting a file included again each time:
# a scene of hand-written files includes tens; a file included over and over (each file
# including the next twice) would otherwise take exponential time.
MAX_INCLUDES = 1000

# After this many errors the builder stops: the rest are very likely consequences of the
# first ones, and each costs time (only MAX_ERRORS_SHOWN of them are printed).
MAX_ERRORS = 1000

# A scene file larger than this is refused before it is read: it bounds the memory one
# file can take (scene text of this size would take hours to check anyway).
MAX_SOURCE_BYTES = 256 * 2**20

# Primitives in the scene once every `use` is expanded (a mesh counts its triangles). The
# IR shares a named object between its uses, and the renderer expands them, at about 1 KB
# each, except a mesh placed at the top level (through unions and groups): such a mesh
# counts its triangles once and 1 for each placement, as the renderer packs its triangles
# once and instances it (renderer/pack.py, INSTANCE_FROM). This keeps the renderer near
# 1 GB, and is far above any hand-written scene. Counted without expanding, so a `use`
# that doubles each level is refused at once.
MAX_EXPANDED_PRIMITIVES = 1_000_000


_MIN_SCALE, _MAX_SCALE = describe_factor(LOG_MIN_SCALE), describe_factor(LOG_MAX_SCALE)


class _Failed(Exception):
    """A node could not be built; its diagnostics are already recorded."""


class _Stop(Exception):
    """Checking cannot usefully go on (too many errors, a runaway scene): report now."""


class _SourceProblem(Exception):
    """A scene file that cannot be used: `what` completes "file ..."; `line` and `col`
    (from 1) are set when the problem is at a place in the file, such as bad UTF-8."""

    def __init__(self, what: str, line: int = 0, col: int = 0, text: str | None = None):
        super().__init__(what)
        self.what, self.line, self.col, self.text = what, line, col, text


def _file_problem(path: Path, allow_pipe: bool = False) -> str | None:
    """None if `path` is a regular file (or a link to one; or, with `allow_pipe`, a pipe),
    else what it is instead."""
    try:
        st = os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return "not found"
    except ValueError:  # os.stat refuses a NUL character
        return "not found: its name contains a NUL character"
    except OSError as e:
        return f"cannot be opened: {(e.strerror or str(e)).lower()}"
    if stat.S_ISDIR(st.st_mode):
        return "is a folder"
    if not stat.S_ISREG(st.st_mode) and not (allow_pipe and stat.S_ISFIFO(st.st_mode)):
        return "is not a regular file (a device, pipe or socket)"
    return None


def read_source(path: Path, allow_pipe: bool = False) -> str:
    """The text of a scene file, or _SourceProblem: checked to be a regular file first (so
    `/dev/zero` or a pipe is never read; `allow_pipe` admits a pipe, for the file named on
    the command line, such as `<(generate)`), at most MAX_SOURCE_BYTES, UTF-8, a leading
    byte order mark dropped."""
    problem = _file_problem(path, allow_pipe)
    if problem is not None:
        raise _SourceProblem(problem)
    try:  # not blocking: a file swapped for a pipe since the check cannot hang the open
        fd = os.open(path, os.O_RDONLY | (0 if allow_pipe else getattr(os, "O_NONBLOCK", 0)))
    except OSError as e:
        raise _SourceProblem(f"cannot be opened: {(e.strerror or str(e)).lower()}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) and not (allow_pipe and stat.S_ISFIFO(st.st_mode)):
            raise _SourceProblem("is not a regular file (a device, pipe or socket)")
        if st.st_size > MAX_SOURCE_BYTES:
            raise _SourceProblem(f"is too large: {st.st_size:,} bytes, more than the limit "
                                 f"of {MAX_SOURCE_BYTES:,}")
        with os.fdopen(fd, "rb", closefd=True) as f:
            fd = -1
            data = f.read(MAX_SOURCE_BYTES + 1)
    except OSError as e:
        raise _SourceProblem(f"cannot be read: {(e.strerror or str(e)).lower()}") from None
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > MAX_SOURCE_BYTES:
        raise _SourceProblem(f"is too large: more than the limit of {MAX_SOURCE_BYTES:,} bytes")
    return decode_source(data)


def decode_source(data: bytes) -> str:
    """Scene bytes as text: UTF-8 with an optional byte order mark, which is dropped (so
    columns on line 1 count from the first real character). Invalid UTF-8 is a
    _SourceProblem at the line and column of the first bad byte."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        bad = e.start
        line_start = data.rfind(b"\n", 0, bad) + 1
        line_end = data.find(b"\n", bad)
        line = data.count(b"\n", 0, bad) + 1
        col = len(data[line_start:bad].decode("utf-8")) + 1
        text = data[line_start:len(data) if line_end < 0 else line_end].decode(
            "utf-8", "replace").rstrip("\r")
        raise _SourceProblem(f"is not valid UTF-8: byte 0x{data[bad]:02x} here ({e.reason}); "
                             "scene files are UTF-8 text", line, col, text) from None


@dataclasses.dataclass
class _Extent:
    """What a shape or object expands to, counted without expanding it: primitives, levels
    of objects, and bounds (natural logs) on how far the transforms inside it, combined,
    shrink (lo) or stretch (hi) a direction and how far they move (move) a point."""

    prims: int
    depth: int
    lo: float = 0.0
    hi: float = 0.0
    move: float = -math.inf


@dataclasses.dataclass
class _Frame:
    """A file being run: its statements still to do, its name in positions, its path."""

    statements: object
    filename: str
    path: Path | None


_ONE = _Extent(1, 0)  # a primitive placed in its own frame (no transforms inside)

# An object of at most _PLAIN_COUNT translations, rotations and scales, each scale factor and
# each coordinate moved within 1/_PLAIN.._PLAIN, of a shape whose own frame is within them
# too, is within the transform limits whatever their order: combined, a direction shrinks
# or stretches by at most _PLAIN^5 = 1e75 and a point moves at most about 7e75, short of
# MIN_TRANSFORM_SCALE and MAX_TRANSFORM_SCALE (1e-100, 1e100). `check_extent` skips the
# transform-by-transform scan (12 microseconds an object) for such objects, nearly all.
_PLAIN = 1e15
_PLAIN_COUNT = 4
_LOG_PLAIN = math.log(_PLAIN)


def _plainly_within(transforms, inner: _Extent) -> bool:
    if (len(transforms) > _PLAIN_COUNT or inner.move != -math.inf
            or not -_LOG_PLAIN <= inner.lo <= inner.hi <= _LOG_PLAIN):
        return False
    for t in transforms:
        kind = type(t)
        if kind is Translate:
            x, y, z = t.v
            if not (abs(x) <= _PLAIN and abs(y) <= _PLAIN and abs(z) <= _PLAIN):
                return False
        elif kind is Scale:
            x, y, z = t.v
            if not (1.0 / _PLAIN <= abs(x) <= _PLAIN and 1.0 / _PLAIN <= abs(y) <= _PLAIN
                    and 1.0 / _PLAIN <= abs(z) <= _PLAIN):
                return False
        elif kind is not Rotate:  # (a matrix: the scan)
            return False
    return True


@dataclasses.dataclass
class _Binding:
    kind: str  # value | material | object
    value: object
    pos: Pos


def build_file(path) -> Scene:
    path = Path(path)
    try:
        text = read_source(path, allow_pipe=True)
    except _SourceProblem as p:
        if p.what == "not found":  # about the file as a whole: `missing.scene: file not found`
            raise SceneError([Diagnostic(FilePos(str(path), 0, 0), "file not found")]) from None
        raise SceneError([Diagnostic(Pos(str(path), p.line, p.col), f"file {p.what}",
                                     p.text)]) from None
    return build_scene(text, str(path))


def build_scene(text: str, filename: str = "<string>") -> Scene:
    if text.startswith("\ufeff"):  # a byte order mark: not part of the scene
        text = text[1:]
    # Parsing allocates millions of small objects that all stay alive: the cyclic garbage
    # collector would scan them over and over for nothing (measured: 40 % of the time).
    enabled = gc.isenabled()
    gc.disable()
    try:
        try:
            # The main file is built statement by statement as it is read, its syntax tree
            # let go of as it goes (a large scene's tree would double the peak memory)...
            return _Builder(filename, stream=True).build(text)
        except _Restart:
            # ...unless reading stops: then it is parsed whole first, as any file is, and its
            # syntax errors are all that is reported.
            return _Builder(filename).build(text)
    finally:
        if enabled:
            gc.enable()


class _Restart(Exception):
    """The main file's stream stopped: build again from a whole parse."""


class _Builder:
    def __init__(self, filename: str, stream: bool = False):
        self.filename = filename
        self.stream = stream
        self.main = None  # the main file's statements, while they stream
        self.streams: list = []  # and the included files' streams
        self.sources: dict[str, str] = {}
        self.diagnostics: list[Diagnostic] = []
        self.env: dict[str, _Binding] = {}
        self.poisoned: set[str] = set()
        self.reported: set[tuple[Pos, str]] = set()
        self.lines: dict[str, list[str]] = {}
        self.parsed: dict[Path, tuple[str, object]] = {}  # resolved path -> (name, statements)
        self.includes = 0
        self.extents: dict[int, tuple[object, _Extent]] = {}  # id(shape) -> (shape, extent)
        self.primitives = 0  # in the placed objects, as MAX_EXPANDED_PRIMITIVES counts them
        self.counted_meshes: set[int] = set()  # id()s of the top-level meshes counted
        self.file_meshes: dict[tuple, Mesh] = {}  # (resolved path, flat) -> its one shape
        self.top_costs: dict[int, tuple] = {}  # id(shape) -> (shape, top_cost)
        self.settings: Settings | None = None
        self.settings_pos: Pos | None = None
        self.camera: Camera | None = None
        self.camera_pos: Pos | None = None
        self.lights: list[Light] = []
        self.objects: list[Object] = []
        self.materials: list[Material] = []
        self.names = Names(self.named_material, self.named_value,
                           self.named_object)  # (for lang.literal)

    # ------------------------------------------------------------------ reporting
    def error(self, pos: Pos, message: str) -> None:
        line = None
        if pos.file in self.sources and pos.line >= 1:
            lines = self.lines.get(pos.file)
            if lines is None:
                lines = self.lines[pos.file] = self.sources[pos.file].split("\n")
            if pos.line <= len(lines):
                line = lines[pos.line - 1].removesuffix("\r")
        self.add(Diagnostic(pos, message, line))

    def add(self, d: Diagnostic) -> None:
        """Record a diagnostic once (a file included twice repeats its errors), and stop
        after MAX_ERRORS."""
        key = (d.pos, d.message)
        if key in self.reported:
            return
        self.reported.add(key)
        self.diagnostics.append(d)
        if len(self.diagnostics) >= MAX_ERRORS:
            raise _Stop

    def fail(self, pos: Pos, message: str):
        self.error(pos, message)
        raise _Failed

    def at(self, pos: Pos) -> str:
        return f"line {pos.line}, column {pos.col}" if pos.file == self.filename else str(pos)

    # ------------------------------------------------------------------ top level
    def build(self, text: str) -> Scene:
        try:
            self.run(text)
        except _Stop:
            # the rest must read, or its syntax errors come first (an include's first)
            for stream in reversed(self.streams + ([self.main] if self.main else [])):
                try:
                    for _ in stream:
                        pass
                except StreamStopped:
                    raise _Restart from None
            raise SceneError(self.diagnostics, stopped=True) from None
        if self.diagnostics:
            raise SceneError(self.diagnostics)
        camera = self.camera or Camera(**defaults.CAMERA)
        objects = tuple(face_camera(o, camera.location) if type(o) is not SphereRun else o
                        for o in self.objects)
        if any(type(o) is SphereRun for o in objects):
            objects = Objects(_joined(objects))
        scene = Scene(settings=self.settings or defaults.SETTINGS, camera=camera,
                      lights=tuple(self.lights), objects=objects,
                      materials=tuple(self.materials), file=self.filename,
                      pos=Pos(self.filename, 1, 1))
        return scene

    def run(self, text: str) -> None:
        """Run the main file and everything it includes. Included files are a stack of
        frames, not recursion, so a chain of includes of any length is no deeper here."""
        filename = self.filename
        here = None if filename.startswith("<") else Path(filename).resolve()
        if self.stream:
            self.sources[filename] = text
            # (objects of literal values are read from the tokens into the IR at once)
            statements = self.main = stream_syntax(text, filename, self.literal)
        else:
            statements = self.parse(text, filename)
            if statements is None:
                return
        frames = [_Frame(iter(statements), filename, here)]
        del statements
        while frames:
            frame = frames[-1]
            try:
                stmt = next(frame.statements, None)
            except StreamStopped:
                raise _Restart from None
            if stmt is None:
                frames.pop()
                continue
            try:
                if isinstance(stmt, Stmt) and stmt.kind == "include":
                    new = self.include(stmt, frame, frames)
                    if new is not None:
                        frames.append(new)
                else:
                    self.statement(stmt, frame.filename)
            except _Failed:
                pass

    def parse(self, text: str, filename: str):
        """The file's statements, or None when it has syntax errors (recorded)."""
        self.sources[filename] = text
        try:
            return parse_syntax(text, filename, self.literal_alone)
        except SceneError as e:
            for d in e.diagnostics:
                self.add(d)
            return None

    def literal(self, parser):
        """The stream's shortcut: the literal objects from the parser's cursor on, read by
        lang.literal (a list of Objects and SphereRuns)."""
        return literal_objects(parser, self.names)

    def literal_alone(self, parser):
        """`literal` for a file parsed whole before it runs (an include, which may run
        again): objects that name a material or a value are left to the builder, which
        looks names up when the statement runs; what is read is the same wherever it runs."""
        return literal_objects(parser, _NO_NAMES)

    def named_material(self, name: str) -> Material | None:
        b = self.env.get(name)
        return b.value if b is not None and b.kind == "material" else None

    def named_object(self, name: str) -> Object | None:
        b = self.env.get(name)
        return b.value if b is not None and b.kind == "object" else None

    def named_value(self, name: str):
        """A name's value for lang.literal: a float or a tuple of floats (a vector), or
        None for a name of anything else or of nothing (the general path then decides)."""
        if name in BUILTINS:
            x = BUILTINS[name]
        else:
            b = self.env.get(name)
            if b is None or b.kind != "value":
                return None
            x = b.value
        if type(x) is float:
            return x
        return x.v if type(x) is Vector else None

    def statement(self, stmt, filename: str) -> None:
        if type(stmt) is list:  # literal objects, already read (lang.literal)
            for obj in stmt:
                if type(obj) is SphereRun:
                    self.place_run(obj)
                    continue
                try:
                    self.check_extent(obj)
                    self.place(obj)
                except _Failed:
                    pass
            return
        if isinstance(stmt, Stmt):
            if stmt.kind == "let":
                name, expr = stmt.value
                if name in EXPRESSION_KEYWORDS:  # an expression would read it as the keyword
                    self.fail(stmt.name_pos, f"{quote(name)} is a keyword and cannot be a name")
                self.check_new_name(name, stmt.name_pos)
                try:
                    value = self.eval(expr)
                except _Failed:
                    self.poisoned.add(name)
                    raise
                self.env[name] = _Binding("value", value, stmt.name_pos)
                return
            if stmt.kind == "material_def":
                name, body = stmt.value
                self.check_new_name(name, stmt.name_pos)
                try:
                    base = defaults.MATERIAL
                    if body.name is not None:
                        base = self.lookup_material(body.name, body.name_pos)
                    material = dataclasses.replace(
                        self.material_items(body.items, base, "material"), name=name,
                        pos=stmt.pos)
                except _Failed:
                    self.poisoned.add(name)
                    raise
                self.env[name] = _Binding("material", material, stmt.name_pos)
                self.materials.append(material)
                return
            if stmt.kind == "object_def":
                name, body = stmt.value
                self.check_new_name(name, stmt.name_pos)
                try:
                    obj = dataclasses.replace(self.object(body), name=name)
                except _Failed:
                    self.poisoned.add(name)
                    raise
                self.env[name] = _Binding("object", obj, stmt.name_pos)
                return
        assert isinstance(stmt, Block), stmt
        if stmt.kind == "settings":
            if self.settings is not None:
                self.fail(stmt.pos, f"settings given twice; first at {self.at(self.settings_pos)}")
            self.settings, self.settings_pos = self.build_settings(stmt), stmt.pos
        elif stmt.kind == "camera":
            if self.camera is not None:
                self.fail(stmt.pos, f"camera given twice; first at {self.at(self.camera_pos)}")
            self.camera, self.camera_pos = self.build_camera(stmt), stmt.pos
        elif stmt.kind == "light":
            self.lights.append(self.build_light(stmt))
        else:
            self.place(self.object(stmt))

    def place(self, obj: Object) -> None:
        """Add a top-level object, within MAX_EXPANDED_PRIMITIVES."""
        shared = isinstance(obj.shape, (Csg, Mesh))  # (a plain primitive counts 1, fast)
        total = self.primitives + (self.placed_cost(obj.shape, self.counted_meshes)
                                   if shared else self.extent(obj.shape).prims)
        if total > MAX_EXPANDED_PRIMITIVES:
            self.error(obj.pos, f"too many primitives: this brings the scene to {total:,} "
                       "once every 'use' is expanded, more than the limit of "
                       f"{MAX_EXPANDED_PRIMITIVES:,}")
            raise _Stop
        self.primitives = total
        if shared:
            self.counted_meshes.update(self.top_cost(obj.shape)[1])
        self.objects.append(obj)

    def place_run(self, run: SphereRun) -> None:
        """Add a run of spheres (each a primitive within limits) as `place` adds each."""
        room = MAX_EXPANDED_PRIMITIVES - self.primitives
        if len(run) > room:  # the limit's error, at the sphere that crosses it
            self.primitives += room
            self.place(run.object(room))
        self.primitives += len(run)
        self.objects.append(run)

    def include(self, stmt: Stmt, frame: _Frame, frames: list[_Frame]) -> _Frame | None:
        """The frame that runs the included file, or None when it has syntax errors. Each
        file is read and parsed once; including it again runs the same statements again."""
        name, filename = stmt.value[0], frame.filename
        if "\0" in name:
            self.fail(stmt.pos, "include path contains a NUL character")
        base = Path(filename).parent if not filename.startswith("<") else Path.cwd()
        try:
            path = (base / name).resolve()
        except (OSError, ValueError, RuntimeError) as e:
            self.fail(stmt.pos, f"include file {quote(name)} cannot be opened: "
                      f"{(getattr(e, 'strerror', None) or str(e)).lower()}")
        chain = [f.path for f in frames if f.path is not None]
        if path in chain:
            names = [clip(p.name) for p in chain[chain.index(path):]]
            self.fail(stmt.pos, "include cycle: " + " -> ".join(names + [clip(path.name)]))
        self.includes += 1
        if self.includes > MAX_INCLUDES:
            self.error(stmt.pos, f"more than {MAX_INCLUDES} includes (counting a file "
                       "included again each time): is a file included over and over?")
            raise _Stop
        if path not in self.parsed:
            display = str(Path(filename).parent / name) if not filename.startswith("<") \
                else name
            try:
                text = read_source(path)
            except _SourceProblem as p:
                if p.line:  # a problem inside the file: show it there, once
                    self.parsed[path] = (display, None)
                    self.add(Diagnostic(Pos(display, p.line, p.col), f"file {p.what}", p.text))
                    raise _Failed from None
                if p.what == "not found":
                    self.fail(stmt.pos, f"include file not found: {quote(name)}")
                self.fail(stmt.pos, f"include file {quote(name)} {p.what}")
            if self.stream:
                # Streamed as the main file is, its literal objects read with the names
                # defined by then (a syntax error restarts the build from whole parses, as
                # in the main file); run again, it is parsed whole then.
                self.parsed[path] = (display, _STREAMED)
                self.sources[display] = text
                stream = stream_syntax(text, display, self.literal)
                self.streams.append(stream)
                return _Frame(stream, display, path)
            self.parsed[path] = (display, self.parse(text, display))
        display, statements = self.parsed[path]
        if statements is _STREAMED:
            statements = self.parse(self.sources[display], display)
            self.parsed[path] = (display, statements)
        if statements is None:
            return None
        return _Frame(iter(statements), display, path)

    # ------------------------------------------------------------------ names
    def check_new_name(self, name: str, pos: Pos) -> None:
        if name in BUILTINS:
            self.fail(pos, f"{quote(name)} is built in and cannot be redefined")
        if name in self.env:
            first = self.env[name].pos
            if first == pos:  # the very same statement, run again
                self.fail(pos, f"{quote(name)} is defined twice by this same line: "
                          f"{quote(Path(pos.file).name)} is included more than once")
            self.fail(pos, f"{quote(name)} is already defined (at {self.at(first)})")
        if name in self.poisoned:
            raise _Failed

    def lookup_value(self, name: str, pos: Pos):
        """A name's value: the scene's own (which wins), else POV-Ray's named colour."""
        b = self.env.get(name)
        if b is None:
            if name in self.poisoned:
                raise Poisoned
            if name in COLORS:
                return Color(*COLORS[name])
            values = [n for n, v in self.env.items() if v.kind == "value"] + list(BUILTINS)
            close = difflib.get_close_matches(name, values, n=1) or \
                [c for c in COLORS if c.lower() == name.lower()] or \
                difflib.get_close_matches(name, COLORS, n=1, cutoff=0.8)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise EvalError(pos, f"undefined name {quote(name)}{hint}")
        if b.kind != "value":
            raise EvalError(pos, f"{quote(name)} is {'a material' if b.kind == 'material' else 'an object'}, not a value")
        return b.value

    def _lookup(self, kind: str, name: str, pos: Pos):
        b = self.env.get(name)
        if b is not None and b.kind == kind:
            return b.value
        if b is None and name in self.poisoned:
            raise _Failed
        if b is not None:
            self.fail(pos, f"{quote(name)} is {'a value' if b.kind == 'value' else 'a ' + b.kind}, not {'an' if kind == 'object' else 'a'} {kind}")
        known = [n for n, v in self.env.items() if v.kind == kind]
        close = difflib.get_close_matches(name, known, n=1)
        if close:
            hint = f"; did you mean '{close[0]}'?"
        elif known:
            hint = f"; defined {kind}s: " + ", ".join(known)
        else:
            hint = f"; no {kind}s are defined"
        self.fail(pos, f"{kind} {quote(name)} is not defined{hint}")

    def lookup_material(self, name: str, pos: Pos) -> Material:
        return self._lookup("material", name, pos)

    def lookup_object(self, name: str, pos: Pos) -> Object:
        return self._lookup("object", name, pos)

    # ------------------------------------------------------------------ values
    def eval(self, expr: Expr):
        if expr.op == "number":  # (most values of a large scene: evaluate's answer, sooner)
            x = float(expr.value)
            if math.isfinite(x):
                return x
        try:
            return evaluate(expr, self.lookup_value)
        except Poisoned:
            raise _Failed from None
        except EvalError as e:
            self.fail(e.pos, e.message)

    def params(self, block: Block, allowed, what: str | None = None,
               repeatable=()) -> dict[str, Param]:
        """The block's parameters by name; duplicates and parameters not in `allowed` are
        reported (the grammar already refuses unknown words)."""
        what = what or block.kind
        out: dict[str, Param] = {}
        bad = False
        for item in block.items:
            if not isinstance(item, Param) or item.name in repeatable:
                continue
            if item.name not in allowed:
                self.error(item.pos, f"'{item.name}' does not apply to {what}")
                bad = True
                continue
            if item.name in out:
                first = out[item.name].pos
                self.error(item.pos, f"'{item.name}' given twice in {what} (first at {self.at(first)})")
                bad = True
                continue
            out[item.name] = item
        if bad:
            raise _Failed
        return out

    def require(self, block: Block, params: dict, names, what: str | None = None) -> None:
        missing = [n for n in names if n not in params]
        if missing:
            listed = ", ".join(f"'{n}'" for n in missing)
            self.fail(block.pos, f"{what or block.kind} is missing {listed}")

    def value(self, p: Param, index: int = 0):
        return self.eval(p.args[index])

    def number(self, p: Param, index: int = 0, lo=None, hi=None, lo_open=False) -> float:
        v = self.value(p, index)
        if isinstance(v, bool) or not isinstance(v, float):
            self.fail(p.args[index].pos, f"'{p.name}' expects a number, got {type_name(v)}")
        self.check_range(p, v, lo, hi, lo_open, p.args[index].pos)
        return v

    def check_range(self, p: Param, v: float, lo, hi, lo_open, pos: Pos) -> None:
        if lo is not None and (v < lo or (lo_open and v == lo)):
            self.fail(pos, f"'{p.name}' must be {'>' if lo_open else '>='} {_num(lo)}, got {_num(v)}")
        if hi is not None and v > hi:
            self.fail(pos, f"'{p.name}' must be <= {_num(hi)}, got {_num(v)}")

    def integer(self, p: Param, index: int = 0, lo=None, hi=None) -> int:
        v = self.number(p, index)
        if v != int(v):
            self.fail(p.args[index].pos, f"'{p.name}' expects a whole number, got {_num(v)}")
        self.check_range(p, v, lo, hi, False, p.args[index].pos)
        return int(v)

    def vec3(self, p: Param, index: int = 0, nonzero=False) -> tuple[float, float, float]:
        v = self.value(p, index)
        if isinstance(v, float) and not isinstance(v, bool):
            out = (v, v, v)  # POV-Ray promotes a number to <n, n, n>
        elif isinstance(v, Vector) and len(v.v) == 3:
            out = v.v
        else:
            self.fail(p.args[index].pos, f"'{p.name}' expects a vector, got {type_name(v)}")
        if nonzero and _length(out) == 0.0:
            self.fail(p.args[index].pos, f"'{p.name}' must not be a zero vector")
        return out

    def color(self, p: Param, index: int = 0, rgb_only=False) -> Color:
        v = self.value(p, index)
        pos = p.args[index].pos
        c = as_color(v)  # a number is grey, <r, g, b> rgb and <r, g, b, f, t> rgbft
        if c is None:
            self.fail(pos, f"'{p.name}' {color_problem(v)}")
        if rgb_only and (c.filter != 0.0 or c.transmit != 0.0):
            self.fail(pos, f"'{p.name}' takes an rgb colour; filter and transmit mean nothing here")
        for name in ("filter", "transmit"):
            x = getattr(c, name)
            if not 0.0 <= x <= 1.0:
                self.fail(pos, f"colour {name} must be in [0, 1], got {_num(x)}")
        return c

    def rgb(self, p: Param, index: int = 0, nonnegative=False):
        c = self.color(p, index, rgb_only=True)
        if nonnegative and min(c.rgb) < 0:
            self.fail(p.args[index].pos, f"'{p.name}' must not be negative")
        return c.rgb

    def flag(self, p: Param) -> bool:
        if not p.args:
            return True
        v = self.value(p)
        if not isinstance(v, bool):
            self.fail(p.args[0].pos, f"'{p.name}' expects on or off, got {type_name(v)}")
        return v

    def string(self, p: Param) -> str:
        return self.value(p)

    def check_file(self, pos: Pos, what: str, name: str, path: Path) -> None:
        """A file the scene names (an image, a mesh) must be a regular file."""
        problem = "not found: its name contains a NUL character" if "\0" in name else \
            _file_problem(path)
        if problem == "not found":
            self.fail(pos, f"{what} file not found: {quote(name)}")
        if problem is not None:
            self.fail(pos, f"{what} file {quote(name)} {problem}")

    # ------------------------------------------------------------------ settings, camera
    def build_settings(self, block: Block) -> Settings:
        ps = self.params(block, ("image", "width", "height", "antialias", "max_trace_level",
                                 "adc_bailout", "background", "ambient_light"))
        d = defaults
        width, height = d.WIDTH, d.HEIGHT
        if "image" in ps and ("width" in ps or "height" in ps):
            other = ps.get("width") or ps.get("height")
            self.fail(other.pos, "give the size either as 'image W H' or as 'width'/'height', not both")
        if "image" in ps:
            width = self.integer(ps["image"], 0, lo=1, hi=MAX_IMAGE_SIDE)
            height = self.integer(ps["image"], 1, lo=1, hi=MAX_IMAGE_SIDE)
        if "width" in ps:
            width = self.integer(ps["width"], lo=1, hi=MAX_IMAGE_SIDE)
        if "height" in ps:
            height = self.integer(ps["height"], lo=1, hi=MAX_IMAGE_SIDE)
        aa = self.build_antialias(ps["antialias"]) if "antialias" in ps else d.ANTIALIAS
        return Settings(
            width=width, height=height, antialias=aa,
            background=self.color(ps["background"]) if "background" in ps else d.BACKGROUND,
            ambient_light=self.rgb(ps["ambient_light"]) if "ambient_light" in ps else d.AMBIENT_LIGHT,
            max_trace_level=self.integer(ps["max_trace_level"], lo=1, hi=d.MAX_TRACE_LEVEL_LIMIT)
            if "max_trace_level" in ps else d.MAX_TRACE_LEVEL,
            adc_bailout=self.number(ps["adc_bailout"], lo=0.0, hi=1.0)
            if "adc_bailout" in ps else d.ADC_BAILOUT,
            pos=block.pos)

    def build_antialias(self, p: Param) -> Antialias:
        arg = p.args[0]
        if isinstance(arg, Block):
            ps = self.params(arg, ("method", "samples", "threshold", "depth"), "antialias")
            method = str(self.value(ps["method"])) if "method" in ps else "grid"
            uses = {"none": (), "grid": ("samples",), "pov": ("samples",),
                    "adaptive": ("threshold", "depth")}[method]
            for name, q in ps.items():
                if name != "method" and name not in uses:
                    self.fail(q.pos, f"'{name}' does not apply to antialias method {method}")
            return _antialias(
                method,
                self.integer(ps["samples"], lo=1, hi=MAX_AA_SAMPLES) if "samples" in ps else defaults.AA_SAMPLES,
                self.number(ps["threshold"], lo=0.0) if "threshold" in ps else defaults.AA_THRESHOLD,
                self.integer(ps["depth"], lo=1, hi=9) if "depth" in ps else defaults.AA_DEPTH,
                arg.pos)
        v = self.value(p)
        if isinstance(v, bool):
            return _antialias("grid" if v else "none", defaults.AA_SAMPLES, 0, 1, p.pos)
        n = self.integer(p, lo=1, hi=MAX_AA_SAMPLES)
        return _antialias("none" if n == 1 else "grid", n, 0, 1, p.pos)

    def build_camera(self, block: Block) -> Camera:
        ps = self.params(block, ("perspective", "orthographic", "location", "look_at", "angle",
                                 "up", "right", "sky", "direction"))
        if "perspective" in ps and "orthographic" in ps:
            self.fail(ps["orthographic"].pos, "a camera is either perspective or orthographic")
        c = dict(defaults.CAMERA)
        c["kind"] = "orthographic" if "orthographic" in ps else "perspective"
        for name in ("location", "look_at"):
            if name in ps:
                c[name] = self.vec3(ps[name])
        for name in ("up", "right", "sky", "direction"):
            if name in ps:
                c[name] = self.vec3(ps[name], nonzero=True)
        if "angle" in ps:  # POV-Ray applies it to both the perspective and orthographic
            c["angle"] = self.number(ps["angle"], lo=0.0, lo_open=True)
            if c["angle"] >= 180.0:
                self.fail(ps["angle"].args[0].pos, f"'angle' must be < 180, got {_num(c['angle'])}")
        if c["look_at"] is None:  # not turned: it looks along direction
            return Camera(**c, pos=block.pos)
        view = _sub(c["look_at"], c["location"])
        scale = max(_length(c["look_at"]), _length(c["location"]), 1e-300)
        if _length(view) <= DEGENERATE_REL * scale:
            p = ps.get("look_at") or ps.get("location") or None
            self.fail(p.pos if p else block.pos,
                      "'look_at' equals 'location': the camera has no view direction")
        if _length(_cross(c["sky"], view)) <= DEGENERATE_REL * _length(c["sky"]) * _length(view):
            p = ps.get("sky") or ps.get("look_at") or block
            self.fail(p.pos, "'sky' is parallel to the view direction: the camera's roll is undefined")
        return Camera(**c, pos=block.pos)

    # ------------------------------------------------------------------ lights
    def build_light(self, block: Block) -> Light:
        kind = block.name
        what = f"a {kind} light"
        allowed = LIGHT_PARAMS[kind]
        for item in block.items:
            if isinstance(item, Param) and item.name not in allowed:
                owners = [k for k, names in LIGHT_PARAMS.items() if item.name in names]
                self.fail(item.pos, f"'{item.name}' does not apply to {what} (only to "
                          + ", ".join(f"{k}" for k in owners) + " lights)")
        ps = self.params(block, allowed, what)
        self.require(block, ps, LIGHT_REQUIRED[kind], f"light {kind}")
        d = dict(defaults.LIGHT)
        d["location"] = self.vec3(ps["location"])
        if "color" in ps:
            d["color"] = self.rgb(ps["color"])
        if "point_at" in ps:
            d["point_at"] = self.vec3(ps["point_at"])
            if _length(_sub(d["point_at"], d["location"])) == 0.0:
                self.fail(ps["point_at"].pos, "'point_at' equals 'location': the light has no direction")
        if "radius" in ps:
            d["radius"] = self.number(ps["radius"], lo=0.0, hi=90.0)
        if "falloff" in ps:
            d["falloff"] = self.number(ps["falloff"], lo=0.0, hi=90.0)
        if kind == "spot" and d["falloff"] < d["radius"]:
            p = ps.get("falloff") or ps["radius"]
            self.fail(p.pos, f"spot 'falloff' ({_num(d['falloff'])}) must be >= 'radius' ({_num(d['radius'])})")
        if "tightness" in ps:
            d["tightness"] = self.number(ps["tightness"], lo=0.0)
        for name in ("axis1", "axis2"):
            if name in ps:
                d[name] = self.vec3(ps[name], nonzero=True)
        if "samples" in ps:
            d["size1"] = self.integer(ps["samples"], 0, lo=1, hi=MAX_AREA_SAMPLES)
            d["size2"] = self.integer(ps["samples"], 1, lo=1, hi=MAX_AREA_SAMPLES)
        if "jitter" in ps:
            d["jitter"] = self.flag(ps["jitter"])
        if "seed" in ps:
            d["seed"] = self.integer(ps["seed"], lo=0, hi=2**31 - 1)
        if "shadowless" in ps:
            d["shadowless"] = self.flag(ps["shadowless"])
        if "fade_distance" in ps:
            d["fade_distance"] = self.number(ps["fade_distance"], lo=0.0, lo_open=True)
        if "fade_power" in ps:
            d["fade_power"] = self.number(ps["fade_power"], lo=0.0)
        return Light(kind=kind, **d, pos=block.pos)

    # ------------------------------------------------------------------ materials
    def material_items(self, items, base: Material, what: str) -> Material:
        """Apply pigment/finish/interior blocks onto `base`; the result has no name unless
        nothing was changed."""
        seen: dict[str, Block] = {}
        pigment, finish, interior = base.pigment, base.finish, base.interior
        for item in items:
            if item.kind in seen:
                self.fail(item.pos, f"'{item.kind}' given twice in {what} (first at {self.at(seen[item.kind].pos)})")
            seen[item.kind] = item
            if item.kind == "pigment":
                self.check_pigment_color_word(item)
                pigment = self.build_pigment(item.items[0])
            elif item.kind == "finish":
                finish = self.build_finish(item, finish)
            elif item.kind == "interior":
                interior = self.build_interior(item, interior)
        if not seen:
            return base
        return Material(pigment, finish, interior, None, pos=items[0].pos)

    def check_pigment_color_word(self, item: Block) -> None:
        """`pigment color Red` is neither whitted's form (`pigment Red`) nor POV-Ray's
        (`pigment { color Red }`): say which to write."""
        body = item.items[0]
        if item.name == "{" or body.kind != "solid":
            return
        e = body.items[0]
        while e.op in ("add", "sub", "mul", "div"):
            e = e.value[0]
        if e.op != "color_word":
            return
        word, value = e.value
        if value.op == "ref":
            self.fail(e.pos, f"write the colour directly, without '{word}': for example "
                      f"'pigment {clip(value.value)}', or in braces as POV-Ray does: "
                      f"'pigment {{ {word} {clip(value.value)} }}'")
        shown = value.value[0] if value.op == "color" else None
        example = f"pigment {shown} ..." if shown else "pigment rgb ..."
        self.fail(e.pos, f"write the colour directly, without '{word}': for example '{example}'")

    def build_pigment(self, body: Block):
        if body.kind == "solid":
            p = Param("pigment", body.pos, body.items)
            return Solid(self.color(p), pos=body.pos)
        transforms = tuple(self.transform(t) for t in body.items
                           if isinstance(t, Param) and t.name in TRANSFORMS)
        self.scan_transforms(transforms, _Extent(0, 0), check=True)  # the renderer inverts them
        if body.kind == "checker":
            if body.args:
                even, odd = (self.build_pigment(a) for a in body.args)
            else:
                even, odd = Solid(defaults.CHECKER_EVEN), Solid(defaults.CHECKER_ODD)
            return Checker(even, odd, transforms, pos=body.pos)
        if body.kind == "gradient":
            ps = self.params(body, ("direction", "color_map"), "gradient", repeatable=TRANSFORMS)
            self.require(body, ps, ("direction",), "gradient")
            direction = _normalize(self.vec3(ps["direction"], nonzero=True))
            cmap = defaults.GRADIENT_MAP
            if "color_map" in ps:
                cmap = self.color_map(ps["color_map"])
            return Gradient(direction, cmap, transforms, pos=body.pos)
        assert body.kind == "image_map"
        ps = self.params(body, ("file", "interpolate", "once"), "image_map", repeatable=TRANSFORMS)
        self.require(body, ps, ("file",), "image_map")
        name = self.string(ps["file"])
        path = (Path(body.pos.file).parent / name) if not body.pos.file.startswith("<") else Path(name)
        self.check_file(ps["file"].args[0].pos, "image", name, path)
        interp = str(self.value(ps["interpolate"])) if "interpolate" in ps else "nearest"
        once = self.flag(ps["once"]) if "once" in ps else False
        return ImageMap(str(path.resolve()), interp, once, transforms, pos=body.pos)

    def color_map(self, p: Param):
        entries = []
        for e in p.args:
            v = self.number(Param("color_map value", e.pos, e.args), 0, lo=0.0, hi=1.0)
            c = self.color(Param("color_map colour", e.pos, e.args), 1)
            if entries and v < entries[-1][0]:
                self.fail(e.args[0].pos, f"color_map values must not decrease: {_num(v)} after {_num(entries[-1][0])}")
            entries.append((v, c))
        if not entries:
            self.fail(p.pos, "color_map needs at least one entry")
        return tuple(entries)

    def build_finish(self, block: Block, base: Finish) -> Finish:
        names = ("ambient", "emission", "diffuse", "brilliance", "phong", "phong_size",
                 "specular", "roughness", "metallic", "reflection", "conserve_energy")
        ps = self.params(block, names, "finish")
        f = {}
        for name in ("ambient", "emission"):
            if name in ps:
                f[name] = self.rgb(ps[name], nonnegative=True)
        for name, lo, lo_open in (("diffuse", 0.0, False), ("brilliance", 0.0, True),
                                  ("phong", 0.0, False), ("phong_size", 0.0, True),
                                  ("specular", 0.0, False), ("roughness", 0.0, True)):
            if name in ps:
                f[name] = self.number(ps[name], lo=lo, lo_open=lo_open)
        if "metallic" in ps:
            f["metallic"] = self.number(ps["metallic"], lo=0.0, hi=1.0) if ps["metallic"].args else 1.0
        if "reflection" in ps:
            f["reflection"] = self.build_reflection(ps["reflection"])
        if "conserve_energy" in ps:
            f["conserve_energy"] = self.flag(ps["conserve_energy"])
        return dataclasses.replace(base, **f, pos=block.pos)

    def build_reflection(self, p: Param) -> Reflection:
        arg = p.args[0]
        if not isinstance(arg, Block):
            c = self.rgb(p, nonnegative=True)
            return Reflection(c, c, 1.0, False, pos=p.pos)
        ps = self.params(arg, ("fresnel", "falloff"), "reflection")
        values = [self.rgb(Param("reflection", a.pos, [a]), nonnegative=True) for a in arg.args]
        fresnel = self.flag(ps["fresnel"]) if "fresnel" in ps else False
        falloff = self.number(ps["falloff"], lo=0.0, lo_open=True) if "falloff" in ps else 1.0
        if len(values) == 2:
            lo, hi = values
        elif fresnel:  # POV-Ray: one value with fresnel means min 0, max value
            lo, hi = (0.0, 0.0, 0.0), values[0]
        else:
            lo = hi = values[0]
        return Reflection(lo, hi, falloff, fresnel, pos=arg.pos)

    def build_interior(self, block: Block, base: Interior) -> Interior:
        ps = self.params(block, ("ior", "fade_distance", "fade_power", "fade_color"), "interior")
        f = {}
        if "ior" in ps:
            f["ior"] = self.number(ps["ior"], lo=0.0, lo_open=True)
        if "fade_distance" in ps:
            f["fade_distance"] = self.number(ps["fade_distance"], lo=0.0, lo_open=True)
        if "fade_power" in ps:
            f["fade_power"] = self.number(ps["fade_power"], lo=0.0)
        if "fade_color" in ps:
            f["fade_color"] = self.rgb(ps["fade_color"], nonnegative=True)
        return dataclasses.replace(base, **f, pos=block.pos)

    # ------------------------------------------------------------------ objects
    def object(self, block: Block) -> Object:
        kind = block.kind
        transforms, flags, mats, overrides, children, own = [], {}, [], [], [], []
        errors = False
        for item in block.items:
            try:
                if isinstance(item, Param):
                    if item.name in TRANSFORMS:
                        transforms.append(self.transform(item))
                    elif item.name in FLAGS:
                        if item.name in flags:
                            self.fail(item.pos, f"'{item.name}' given twice in {kind}")
                        flags[item.name] = self.flag(item)
                    else:
                        own.append(item)
                elif not isinstance(item, Block):
                    own.append(item)
                elif item.kind in ("material", "material_ref"):
                    if mats:
                        self.fail(item.pos, f"'material' given twice in {kind} (first at {self.at(mats[0].pos)})")
                    mats.append(item)
                elif item.kind in ("pigment", "finish", "interior"):
                    overrides.append(item)
                elif item.kind in OBJECT_KINDS:
                    children.append(self.object(item))
                else:
                    own.append(item)
            except _Failed:
                errors = True
        if errors:
            raise _Failed
        if kind == "use":
            base = self.lookup_object(block.name, block.name_pos)
            shape, material = base.shape, base.material
            transforms = list(base.transforms) + transforms
            inverse = base.inverse != flags.get("inverse", False)
            no_shadow = flags.get("no_shadow", base.no_shadow)
            name = block.name
        else:
            shape = self.csg(block, children) if kind in CSG_KINDS else \
                self.shape(Block(kind, block.pos, own))
            material, inverse, name = None, flags.get("inverse", False), None
            no_shadow = flags.get("no_shadow", False)
        if mats:
            material = self.material_block(mats[0])
        if overrides:
            material = self.material_items(overrides, material or defaults.MATERIAL, kind)
        obj = Object(shape, material, tuple(transforms), inverse, no_shadow, name, pos=block.pos)
        if isinstance(shape, Csg) and kind != "use":
            self.check_children(block, shape)
        self.check_extent(obj)
        return obj

    def check_extent(self, obj: Object) -> None:
        """Refuse an object whose transforms scale or move it beyond the limits."""
        inner = self.extent(obj.shape)
        if (obj.transforms or inner is not _ONE) and not _plainly_within(obj.transforms, inner):
            self.object_extent(obj, check=True)

    # ------------------------------------------------------------------ expanded size
    def extent(self, shape) -> _Extent:
        """What `shape` expands to; computed once per shape, which every use shares."""
        if not isinstance(shape, (Csg, Mesh, Cylinder, Cone)):
            return _ONE  # (not remembered: 100,000 spheres would be 100,000 entries)
        hit = self.extents.get(id(shape))
        if hit is not None:
            return hit[1]
        if isinstance(shape, Csg):
            kids = [self.object_extent(c) for c in shape.children]
            e = _Extent(sum(k.prims for k in kids), max(k.depth for k in kids),
                        min(0.0, *(k.lo for k in kids)), max(0.0, *(k.hi for k in kids)),
                        max(k.move for k in kids))
        else:
            lo = hi = 0.0  # the frame the renderer places the primitive in
            if isinstance(shape, (Cylinder, Cone)):
                axis = _log(_length(_sub(shape.cap, shape.base)))
                r = _log(shape.radius) if isinstance(shape, Cylinder) else 0.0
                lo, hi = min(0.0, axis, r), max(0.0, axis, r)
            prims = 1
            if isinstance(shape, Mesh):  # its triangles (a file was read when it was built)
                prims = max(1, len(meshfile.load(shape.file).faces) if shape.file is not None
                            else len(shape.faces))
            e = _Extent(prims, 0, lo, hi)
        self.extents[id(shape)] = (shape, e)
        return e

    def top_cost(self, shape) -> tuple[int, dict[int, int], int]:
        """How `shape` counts at the top level (MAX_EXPANDED_PRIMITIVES): (primitives but
        those of meshes reached through unions and groups, those meshes by id() with their
        triangles, how many placements of them). Computed once per shape."""
        hit = self.top_costs.get(id(shape))
        if hit is not None:
            return hit[1]
        if isinstance(shape, Mesh):
            cost = (0, {id(shape): self.extent(shape).prims}, 1)
        elif isinstance(shape, Csg) and shape.op in ("union", "group"):
            prims, meshes, places = 0, {}, 0
            for child in shape.children:
                p, m, n = self.top_cost(child.shape)
                prims, places = prims + p, places + n
                meshes.update(m)
            cost = (prims, meshes, places)
        else:
            cost = (self.extent(shape).prims, {}, 0)
        self.top_costs[id(shape)] = (shape, cost)
        return cost

    def placed_cost(self, shape, counted: set[int]) -> int:
        """Primitives `shape` adds at the top level, the meshes in `counted` already paid."""
        prims, meshes, places = self.top_cost(shape)
        return prims + places + sum(n for k, n in meshes.items() if k not in counted)

    def check_children(self, block: Block, shape: Csg) -> None:
        """A CSG object may hold at most MAX_EXPANDED_PRIMITIVES primitives, and objects
        MAX_NESTING deep, every use expanded (but for the meshes of a union or group,
        counted as `top_cost` says): the error is at the child that crosses."""
        total = 0
        shared = shape.op in ("union", "group")
        counted: set[int] = set()
        for child in shape.children:
            e = self.extent(child.shape)
            if shared and isinstance(child.shape, (Csg, Mesh)):
                total += self.placed_cost(child.shape, counted)
                counted.update(self.top_cost(child.shape)[1])
            else:
                total += e.prims
            if total > MAX_EXPANDED_PRIMITIVES:
                self.fail(child.pos, f"too many primitives: this brings {block.kind} to "
                          f"{total:,} once every 'use' is expanded, more than the limit of "
                          f"{MAX_EXPANDED_PRIMITIVES:,}")
            if e.depth + 2 > MAX_NESTING:
                self.fail(child.pos, f"nesting deeper than {MAX_NESTING} levels once every "
                          f"'use' is expanded: objects {e.depth + 2} levels deep here")

    def object_extent(self, obj: Object, check: bool = False) -> _Extent:
        """The extent of an object: its shape's, under its transforms. With `check`, a
        combined transform beyond MIN_TRANSFORM_SCALE or MAX_TRANSFORM_SCALE is an error
        at the transform that crosses the limit (or at the object, for its frame)."""
        inner = self.extent(obj.shape)
        if check and (inner.lo < LOG_MIN_SCALE or inner.hi > LOG_MAX_SCALE):
            thin = inner.lo < LOG_MIN_SCALE
            self.fail(obj.pos, f"{_kind(obj.shape)} is too {'thin' if thin else 'large'} to "
                      "render: its radius or length is about "
                      f"{describe_factor(inner.lo if thin else inner.hi)}, beyond the limits "
                      f"{_MIN_SCALE} to {_MAX_SCALE} of the renderer's transforms")
        lo, hi, move = self.scan_transforms(obj.transforms, inner, check)
        return _Extent(inner.prims, inner.depth + 1, lo, hi, move)

    def scan_transforms(self, transforms, inner: _Extent, check: bool):
        """Bounds (lo, hi, move) on `transforms` applied, in the order written, to what
        `inner` bounds; with `check`, every prefix must stay within the limits, and the
        first transform that crosses one is the error."""
        lo = hi = 0.0
        move = -math.inf
        out_lo, out_hi, out_move = inner.lo, inner.hi, inner.move
        for t in transforms:
            t_lo, t_hi, t_move = log_bounds(t)
            move = log_add(t_hi + move, t_move)  # |T p + t| <= |T| |p| + |t|
            lo, hi = lo + t_lo, hi + t_hi
            out_lo, out_hi = lo + inner.lo, hi + inner.hi
            out_move = log_add(hi + inner.move, move)
            if not check:
                continue
            name = type(t).__name__.lower()
            if out_lo < LOG_MIN_SCALE:
                self.fail(t.pos, f"'{name}' makes the combined transform singular: it shrinks "
                          f"some direction by a factor of about {describe_factor(out_lo)}, "
                          f"below the limit {_MIN_SCALE}, so the renderer cannot invert it")
            if out_hi > LOG_MAX_SCALE:
                self.fail(t.pos, f"'{name}' makes the combined transform too large: it "
                          "stretches some direction by a factor of about "
                          f"{describe_factor(out_hi)}, beyond the limit {_MAX_SCALE}")
            if out_move > LOG_MAX_SCALE:
                self.fail(t.pos, f"'{name}' makes the combined transform move points by about "
                          f"{describe_factor(out_move)}, beyond the limit {_MAX_SCALE}")
        return out_lo, out_hi, out_move

    def material_block(self, block: Block) -> Material:
        if block.kind == "material_ref":
            base = self.lookup_material(block.name, block.name_pos)
            return self.material_items(block.items, base, f"material {block.name}")
        return self.material_items(block.items, defaults.MATERIAL, "material")

    def csg(self, block: Block, children: list[Object]) -> Csg:
        if not children:
            self.fail(block.pos, f"{block.kind} has no objects")
        if block.kind in ("intersection", "difference"):
            for child in children:
                k = _kind(child.shape)
                if k in NO_INSIDE:
                    self.fail(child.pos, f"a {k} has no inside, so it cannot be part of {block.kind}")
        return Csg(block.kind, tuple(children), pos=block.pos)

    def shape(self, block: Block):
        kind = block.kind
        build = getattr(self, "shape_" + kind)
        return build(block)

    def shape_sphere(self, b: Block) -> Sphere:
        ps = self.params(b, ("center", "radius"))
        self.require(b, ps, ("center", "radius"))
        return Sphere(self.vec3(ps["center"]), self.number(ps["radius"], lo=0.0, lo_open=True), pos=b.pos)

    def shape_plane(self, b: Block) -> Plane:
        ps = self.params(b, ("normal", "offset"))
        self.require(b, ps, ("normal",))
        n = _normalize(self.vec3(ps["normal"], nonzero=True))
        return Plane(n, self.number(ps["offset"]) if "offset" in ps else 0.0, pos=b.pos)

    def shape_box(self, b: Block) -> Box:
        ps = self.params(b, ("corner1", "corner2"))
        self.require(b, ps, ("corner1", "corner2"))
        c1, c2 = self.vec3(ps["corner1"]), self.vec3(ps["corner2"])
        axis = flat_axis(c1, c2)
        if axis is not None:
            self.fail(ps["corner2"].pos, f"box has zero size along {axis}")
        lo = tuple(min(u, v) for u, v in zip(c1, c2))
        hi = tuple(max(u, v) for u, v in zip(c1, c2))
        return Box(lo, hi, pos=b.pos)

    def _axis(self, b: Block, ps, base: tuple, cap: tuple) -> None:
        if zero_axis(base, cap):
            self.fail(ps["cap"].pos, f"{b.kind} axis has zero length: 'base' equals 'cap'")

    def shape_cylinder(self, b: Block) -> Cylinder:
        ps = self.params(b, ("base", "cap", "radius", "open"))
        self.require(b, ps, ("base", "cap", "radius"))
        base, cap = self.vec3(ps["base"]), self.vec3(ps["cap"])
        self._axis(b, ps, base, cap)
        return Cylinder(base, cap, self.number(ps["radius"], lo=0.0, lo_open=True),
                        self.flag(ps["open"]) if "open" in ps else False, pos=b.pos)

    def shape_cone(self, b: Block) -> Cone:
        ps = self.params(b, ("base", "base_radius", "cap", "cap_radius", "open"))
        self.require(b, ps, ("base", "base_radius", "cap", "cap_radius"))
        base, cap = self.vec3(ps["base"]), self.vec3(ps["cap"])
        self._axis(b, ps, base, cap)
        r1 = self.number(ps["base_radius"], lo=0.0)
        r2 = self.number(ps["cap_radius"], lo=0.0)
        if r1 == 0.0 and r2 == 0.0:
            self.fail(ps["cap_radius"].pos, "cone has both radii zero")
        return Cone(base, r1, cap, r2, self.flag(ps["open"]) if "open" in ps else False, pos=b.pos)

    def shape_disc(self, b: Block) -> Disc:
        ps = self.params(b, ("center", "normal", "radius", "hole_radius"))
        self.require(b, ps, ("center", "normal", "radius"))
        r = self.number(ps["radius"], lo=0.0, lo_open=True)
        hole = self.number(ps["hole_radius"], lo=0.0) if "hole_radius" in ps else 0.0
        if hole >= r:
            self.fail(ps["hole_radius"].pos, f"'hole_radius' ({_num(hole)}) must be smaller than 'radius' ({_num(r)})")
        return Disc(self.vec3(ps["center"]), _normalize(self.vec3(ps["normal"], nonzero=True)),
                    r, hole, pos=b.pos)

    def shape_torus(self, b: Block) -> Torus:
        ps = self.params(b, ("major", "minor"))
        self.require(b, ps, ("major", "minor"))
        return Torus(self.number(ps["major"], lo=0.0, lo_open=True),
                     self.number(ps["minor"], lo=0.0, lo_open=True), pos=b.pos)

    def _corners(self, p: Param):
        pts = tuple(self.vec3(p, i) for i in range(3))
        if collinear(*pts):
            self.fail(p.pos, "degenerate triangle: its corners are collinear")
        return pts

    def shape_triangle(self, b: Block) -> Triangle:
        ps = self.params(b, ("corners",))
        self.require(b, ps, ("corners",))
        return Triangle(*self._corners(ps["corners"]), pos=b.pos)

    def shape_smooth_triangle(self, b: Block) -> SmoothTriangle:
        ps = self.params(b, ("corners", "normals"))
        self.require(b, ps, ("corners", "normals"))
        pts = self._corners(ps["corners"])
        ns = tuple(_normalize(self.vec3(ps["normals"], i, nonzero=True)) for i in range(3))
        return SmoothTriangle(*pts, *ns, pos=b.pos)

    def shape_mesh(self, b: Block) -> Mesh:
        ps = self.params(b, ("vertices", "faces", "normals", "file", "flat"))
        flat = self.flag(ps["flat"]) if "flat" in ps else False
        if "file" in ps:
            for other in ("vertices", "faces", "normals"):
                if other in ps:
                    self.fail(ps[other].pos, f"a mesh takes either 'file' or '{other}', not both")
            name = self.string(ps["file"])
            path = Path(b.pos.file).parent / name if not b.pos.file.startswith("<") else Path(name)
            self.check_file(ps["file"].args[0].pos, "mesh", name, path)
            try:  # read now, so that check rejects what render would
                meshfile.load(str(path))
            except meshfile.MeshFileError as e:
                self.fail(ps["file"].args[0].pos, str(e))
            # One shape per file and flag: meshes of one file are placements of one mesh,
            # which the renderer instances (and `fmt`'s output, which writes a `use` of a
            # mesh out as the mesh, stays within MAX_EXPANDED_PRIMITIVES as its source was).
            key = (str(path.resolve()), flat)
            if key not in self.file_meshes:
                self.file_meshes[key] = Mesh(file=key[0], flat=flat, pos=b.pos)
            return self.file_meshes[key]
        self.require(b, ps, ("vertices", "faces"), "mesh")
        verts = tuple(self.vec3(ps["vertices"], i) for i in range(len(ps["vertices"].args)))
        faces = []
        for i, e in enumerate(ps["faces"].args):
            v = self.eval(e)
            if not isinstance(v, Vector) or len(v.v) != 3 or any(k != int(k) for k in v.v):
                self.fail(e.pos, f"a mesh face is a vector of three vertex indices, got {type_name(v)}")
            idx = tuple(int(k) for k in v.v)
            for k in idx:
                if not 0 <= k < len(verts):
                    self.fail(e.pos, f"face index {k} is out of range: the mesh has {len(verts)} vertices")
            if collinear(*(verts[k] for k in idx)):
                self.fail(e.pos, f"mesh face {i} is degenerate: its corners are collinear")
            faces.append(idx)
        if not faces:
            self.fail(ps["faces"].pos, "a mesh needs at least one face")
        normals = ()
        if "normals" in ps:
            normals = tuple(_normalize(self.vec3(ps["normals"], i, nonzero=True))
                            for i in range(len(ps["normals"].args)))
            if len(normals) != len(verts):
                self.fail(ps["normals"].pos, f"a mesh needs one normal per vertex: {len(verts)} vertices, {len(normals)} normals")
        return Mesh(verts, tuple(faces), () if flat else normals, flat=flat, pos=b.pos)

    def shape_prism(self, b: Block) -> Prism:
        ps = self.params(b, ("height1", "height2", "points", "conic_sweep", "open"))
        self.require(b, ps, ("height1", "height2", "points"))
        h1, h2 = self.number(ps["height1"]), self.number(ps["height2"])
        if h1 == h2:
            self.fail(ps["height2"].pos, f"prism has zero height: 'height1' equals 'height2' ({_num(h1)})")
        points = []
        for e in ps["points"].args:
            v = self.eval(e)
            if not isinstance(v, Vector) or len(v.v) != 2:
                got = f"{len(v.v)} numbers" if isinstance(v, Vector) else type_name(v)
                self.fail(e.pos, f"a prism point is a vector <x, z> of two numbers, got {got}")
            points.append(v.v)
        if len(points) < 3:
            self.fail(ps["points"].pos, f"a prism needs at least three points, got {len(points)}")
        first, closed, i = points[0], False, 1
        while i < len(points):  # POV-Ray's reading: a point equal to the outline's first closes it
            closed = False
            if (abs(points[i][0] - first[0]) < PRISM_SAME_POINT
                    and abs(points[i][1] - first[1]) < PRISM_SAME_POINT):
                i += 1
                if i < len(points):
                    first = points[i]
                closed = True
            i += 1
        if not closed:
            self.fail(ps["points"].args[-1].pos,
                      f"the prism's outline is not closed: end it with its first point "
                      f"<{_num(first[0])}, {_num(first[1])}> again")
        p0 = points[0]
        far = max(points, key=lambda p: math.hypot(p[0] - p0[0], p[1] - p0[1]))
        u = (far[0] - p0[0], far[1] - p0[1])
        if all(abs(u[0] * (p[1] - p0[1]) - u[1] * (p[0] - p0[0]))
               <= DEGENERATE_REL * math.hypot(*u) * max(math.hypot(*u), 1e-300) for p in points):
            self.fail(ps["points"].pos, "degenerate prism: its points are collinear")
        conic = self.flag(ps["conic_sweep"]) if "conic_sweep" in ps else False
        return Prism(min(h1, h2), max(h1, h2), tuple(points), conic,
                     self.flag(ps["open"]) if "open" in ps else False, pos=b.pos)

    # ------------------------------------------------------------------ transforms
    def transform(self, p: Param):
        if p.name == "translate":
            return Translate(self.vec3(p), pos=p.pos)
        if p.name == "rotate":
            return Rotate(self.vec3(p), pos=p.pos)
        if p.name == "scale":
            v = self.vec3(p)
            if any(c == 0.0 for c in v):
                self.fail(p.args[0].pos, "'scale' has a zero component: the object would be flattened")
            return Scale(v, pos=p.pos)
        v = self.value(p)
        if not isinstance(v, Vector) or len(v.v) != 12:
            self.fail(p.args[0].pos, f"'matrix' expects 12 numbers <m00, m01, ..., m32>, got {type_name(v)}")
        m = v.v
        size = max(abs(c) for c in m[:9])  # judged at unit size: no overflow, and relative
        n = [c / size for c in m[:9]] if size > 0.0 else m[:9]
        det = (n[0] * (n[4] * n[8] - n[5] * n[7]) - n[1] * (n[3] * n[8] - n[5] * n[6])
               + n[2] * (n[3] * n[7] - n[4] * n[6]))
        if abs(det) <= DEGENERATE_REL:
            self.fail(p.args[0].pos, "'matrix' is singular: it cannot be inverted")
        return Matrix(m, pos=p.pos)


def _no_name(name: str) -> None:
    return None


_NO_NAMES = Names(_no_name, _no_name)
_STREAMED = object()  # (Builder.parsed: a file streamed once, parsed whole when run again)


def _joined(parts):
    """Consecutive SphereRuns as one (a run is read in pieces)."""
    out = []
    for p in parts:
        if type(p) is SphereRun and out and type(out[-1]) is list:
            out[-1].append(p)
        else:
            out.append([p] if type(p) is SphereRun else p)
    return [SphereRun.joined(p) if type(p) is list else p for p in out]


def _antialias(method, samples, threshold, depth, pos) -> Antialias:
    """A canonical Antialias: parameters a method does not use are set to neutral values."""
    if method == "none":
        return Antialias("none", pos=pos)
    if method in ("grid", "pov"):
        return Antialias(method, samples=samples, pos=pos)
    return Antialias("adaptive", threshold=threshold, depth=depth, pos=pos)


def _kind(shape) -> str:
    from lang.ir import shape_kind
    return shape_kind(shape)


def _num(x: float) -> str:
    return f"{x:g}"


def _log(x: float) -> float:
    return math.log(x) if x > 0.0 else -math.inf


