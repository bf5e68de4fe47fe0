"""Literal objects read from the tokens straight into the IR: the builder's fast path for the
lines an exporter writes, such as

    sphere { center <1.5, 0, -2> radius 0.25 material { pigment rgb <0.8, 0.2, 0.1> } }

The general path reads such a line into about sixteen syntax nodes with a position each
(lang/descent.py), and the builder then evaluates and checks them one by one
(lang/build.py): about 50 microseconds an object, most of a 100,000-sphere file's parse. Here
one pass over the tokens reads it into the Object the general path would build, with the same
values and the same positions, in about a fifth of that.

It reads a subset of the language: a sphere, box, cylinder, cone, torus or triangle at the top
level whose values are numbers (each maybe negated) and vectors of them, with `translate`,
`rotate` and `scale`, `inverse` and `no_shadow`, `material NAME`, `material { ... }`, and
`pigment` and `finish` of literal colours and numbers. It never reports an error: at anything
else, and at any value the general path would refuse (a zero radius, a flat box, a repeated
parameter, a colour filter above 1, an unknown material), it declines before it has consumed
a token, and the general path reads the statement and says what is wrong. Tests read
generated objects, right and wrong, both ways and compare the two (tests/test_lang_literal.py).
`literal_objects` reads a run of them at once, and keeps RUN_FROM or more spheres in a row of
the commonest form (`sphere_row`) as arrays, a SphereRun (lang/ir.py), which the renderer's
packer takes whole.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable, NamedTuple

import numpy as np

from lang import defaults
from lang.descent import _BOOL, _CONTINUES
from lang.evaluate import COLOR_ARITY as _COLOR_ARITY
from lang.geometry import collinear, flat_axis, zero_axis
from lang.ir import (Box, Color, Cone, Cylinder, Material, Object, Reflection, Rotate,
                     Scale, Solid, Sphere, SphereRun, Torus, Translate, Triangle)

_isfinite = math.isfinite


# ---------------------------------------------------------------------------------- values
# Each reader takes the token kinds k, values v and an index i; it returns (value, index
# after it), or None where the value is not a literal it reads. A value must end there: a
# token that would continue it (`+ lift`, `* 2`, `.x`) leaves it to the general path.

def number(k, v, i, names=None):
    """A number or a negated number: the float the general path's evaluation gives; with
    `names`, also an expression of numbers and names (`expression`) whose value is one."""
    if k[i] == "n":
        x = float(v[i])
        j = i + 1
    elif k[i] == "-" and k[i + 1] == "n":
        x = -float(v[i + 1])  # (the general path's -1 * x, exactly)
        j = i + 2
    else:
        j = None
    if j is not None and k[j] not in _CONTINUES:
        return (x, j) if _isfinite(x) else None
    if names is None:
        return None
    got = expression(k, v, i, names)
    return got if got is not None and type(got[0]) is float else None


def vector(k, v, i):
    """`<a, b, ...>` of two or more numbers, each maybe negated: a tuple of floats."""
    if k[i] != "<":
        return None
    out = []
    j = i + 1
    while True:
        t = k[j]
        if t == "n":
            out.append(float(v[j]))
            j += 1
        elif t == "-" and k[j + 1] == "n":
            out.append(-float(v[j + 1]))
            j += 2
        else:
            return None
        t = k[j]
        j += 1
        if t != ",":
            if t == ">":
                break
            return None
    # (a sum is finite only if every component is, or declines where it overflows: safe)
    if len(out) < 2 or k[j] in _CONTINUES or not _isfinite(sum(out)):
        return None
    return tuple(out), j


def vec3(k, v, i, names=None):
    """A 3-vector, or a number promoted to <n, n, n> as POV-Ray does (with `names`, of an
    expression too)."""
    got = vector(k, v, i) if k[i] == "<" else number(k, v, i)
    if got is None and names is not None:
        got = expression(k, v, i, names)
    if got is None:
        return None
    x, j = got
    if type(x) is float:
        return (x, x, x), j
    return (x, j) if len(x) == 3 else None


def positive(k, v, i, names=None):
    got = number(k, v, i, names)
    return got if got is not None and got[0] > 0.0 else None


def nonnegative(k, v, i, names=None):
    got = number(k, v, i, names)
    return got if got is not None and got[0] >= 0.0 else None


def flag(k, v, i, names=None):
    """What follows a flag word (`open`, `no_shadow`): nothing (on), or on/off."""
    if k[i] == "w" and v[i] in _BOOL:
        return _BOOL[v[i]], i + 1
    return True, i


# Expressions of numbers and names (`R * 0.5`, `<x, 0, z> + lift`, `(a + b) / 2`): the
# grammar's sums, products and unary signs over numbers, names of numbers and 3-vectors,
# vectors and parentheses, evaluated as lang/evaluate.py evaluates them (the same operations
# on the same floats, in the same order); anything else (a component `.x`, a call, a
# colour, a name of anything but a number or a vector, a division by zero, a result that is
# not finite) is None, for the general path.
MAX_DEPTH = 40  # nested signs and parentheses read here (deeper: the general path)


def expression(k, v, i, names):
    """(value, index after it): a float or a tuple of floats; or None."""
    return _sum(k, v, i, names, 0)


_OPERAND_ENDS = frozenset(",>)")  # what may follow a lone operand that is a whole value


def _sum(k, v, i, names, depth):
    if k[i + 1] in _OPERAND_ENDS:  # a lone number or name (a vector's component, mostly)
        t = k[i]
        if t == "n":
            x = float(v[i])
            return (x, i + 1) if _isfinite(x) else None
        if t == "w":
            x = names.value(v[i])
            return None if x is None else (x, i + 1)
    return _binary(k, v, i, names, depth, "+-", _product)


def _product(k, v, i, names, depth):
    return _binary(k, v, i, names, depth, "*/", _unary)


def _binary(k, v, i, names, depth, ops: str, operand):
    """operand (op operand)*, left to right, as the grammar's sums and products."""
    got = operand(k, v, i, names, depth)
    while got is not None and k[got[1]] in ops:
        x, j = got
        right = operand(k, v, j + 1, names, depth)
        if right is None:
            return None
        x = _arith(k[j], x, right[0])
        got = None if x is None else (x, right[1])
    return got


def _unary(k, v, i, names, depth):
    if depth > MAX_DEPTH:
        return None
    t = k[i]
    if t == "-":
        got = _unary(k, v, i + 1, names, depth + 1)
        if got is None:
            return None
        x = _arith("*", -1.0, got[0])  # (the general path's negation)
        return None if x is None else (x, got[1])
    if t == "+":
        return _unary(k, v, i + 1, names, depth + 1)
    got = _atom(k, v, i, names, depth)
    if got is None or k[got[1]] == ".":
        return None
    return got


def _atom(k, v, i, names, depth):
    t = k[i]
    if t == "n":
        x = float(v[i])
        return (x, i + 1) if _isfinite(x) else None
    if t == "w":
        if k[i + 1] == "(":
            return None  # a call
        x = names.value(v[i])
        return None if x is None else (x, i + 1)
    if t == "<":
        items = []
        j = i + 1
        while True:
            got = _sum(k, v, j, names, depth + 1)
            if got is None or type(got[0]) is not float:
                return None
            items.append(got[0])
            j = got[1] + 1
            if k[got[1]] == ">":
                break
            if k[got[1]] != ",":
                return None
        return (tuple(items), j) if len(items) >= 2 else None
    if t == "(":
        got = _sum(k, v, i + 1, names, depth + 1)
        if got is None or k[got[1]] != ")":
            return None
        return got[0], got[1] + 1
    return None


def _arith(op: str, a, b):
    """a op b as lang.evaluate._arith does it, for numbers and vectors; None where it would
    report an error, or where the result is not finite."""
    if type(a) is float and type(b) is float:
        return _scalar(op, a, b)
    if type(a) is tuple and type(b) is tuple and len(a) != len(b):
        return None
    n = len(a) if type(a) is tuple else len(b)
    xs = a if type(a) is tuple else (a,) * n
    ys = b if type(b) is tuple else (b,) * n
    out = []
    for x, y in zip(xs, ys):
        r = _scalar(op, x, y)
        if r is None:
            return None
        out.append(r)
    return tuple(out)


def _scalar(op: str, x: float, y: float):
    if op == "+":
        r = x + y
    elif op == "-":
        r = x - y
    elif op == "*":
        r = x * y
    elif y == 0.0:
        return None
    else:
        r = x / y
    return r if _isfinite(r) else None


def color_values(k, v, i):
    """A colour as a pigment or `color` takes it: `rgb`/`rgbf`/`rgbt`/`rgbft` of a number
    or a vector, or a bare number (grey) or 3- or 5-vector; filter and transmit in [0, 1].
    Its (r, g, b, filter, transmit)."""
    if k[i] == "w":
        arity = _COLOR_ARITY.get(v[i])
        if arity is None:
            return None
        got = vector(k, v, i + 1) if k[i + 1] == "<" else number(k, v, i + 1)
        if got is None:
            return None
        x, j = got
        if type(x) is float:
            comps = (x,) * arity
        elif len(x) == arity:
            comps = x
        else:
            return None
        keyword = v[i]
        c = (comps[0], comps[1], comps[2], comps[3] if keyword in ("rgbf", "rgbft") else 0.0,
             comps[-1] if keyword in ("rgbt", "rgbft") else 0.0)
    else:
        got = vector(k, v, i) if k[i] == "<" else number(k, v, i)
        if got is None:
            return None
        x, j = got
        if type(x) is float:
            c = (x, x, x, 0.0, 0.0)
        elif len(x) == 3:
            c = x + (0.0, 0.0)
        elif len(x) == 5:
            c = x
        else:
            return None
    if not (0.0 <= c[3] <= 1.0 and 0.0 <= c[4] <= 1.0):
        return None
    return c, j


def rgb(k, v, i):
    """A colour that must be plain rgb and not negative (a finish's ambient, emission and
    reflection): its (r, g, b)."""
    got = color_values(k, v, i)
    if got is None:
        return None
    c, j = got
    if c[3] != 0.0 or c[4] != 0.0 or min(c[0], c[1], c[2]) < 0.0:
        return None
    return c[:3], j


# ---------------------------------------------------------------------------------- shapes
# Per kind: its parameters' readers, and the shape from their values (None when one is
# missing, or the shape is degenerate: the general path says which).

def _sphere(ps, pos):
    if len(ps) != 2:
        return None
    return Sphere(ps["center"], ps["radius"], pos=pos)


def _box(ps, pos):
    if len(ps) != 2:
        return None
    c1, c2 = ps["corner1"], ps["corner2"]
    if flat_axis(c1, c2) is not None:
        return None
    return Box((min(c1[0], c2[0]), min(c1[1], c2[1]), min(c1[2], c2[2])),
               (max(c1[0], c2[0]), max(c1[1], c2[1]), max(c1[2], c2[2])), pos=pos)


def _cylinder(ps, pos):
    base, cap, r = ps.get("base"), ps.get("cap"), ps.get("radius")
    if base is None or cap is None or r is None or zero_axis(base, cap):
        return None
    return Cylinder(base, cap, r, ps.get("open", False), pos=pos)


def _cone(ps, pos):
    base, cap = ps.get("base"), ps.get("cap")
    r1, r2 = ps.get("base_radius"), ps.get("cap_radius")
    if base is None or cap is None or r1 is None or r2 is None or zero_axis(base, cap) \
            or (r1 == 0.0 and r2 == 0.0):
        return None
    return Cone(base, r1, cap, r2, ps.get("open", False), pos=pos)


def _torus(ps, pos):
    if len(ps) != 2:
        return None
    return Torus(ps["major"], ps["minor"], pos=pos)


def corners(k, v, i, names=None):
    """`a, b, c`: three 3-vectors (a triangle's corners)."""
    out = []
    for n in range(3):
        if n:
            if k[i] != ",":
                return None
            i += 1
        got = vec3(k, v, i, names)
        if got is None:
            return None
        out.append(got[0])
        i = got[1]
    return tuple(out), i


def _triangle(ps, pos):
    if len(ps) != 1 or collinear(*ps["corners"]):
        return None
    return Triangle(*ps["corners"], pos=pos)


SHAPES = {
    "sphere": ({"center": vec3, "radius": positive}, _sphere),
    "box": ({"corner1": vec3, "corner2": vec3}, _box),
    "cylinder": ({"base": vec3, "cap": vec3, "radius": positive, "open": flag}, _cylinder),
    "cone": ({"base": vec3, "base_radius": nonnegative, "cap": vec3,
              "cap_radius": nonnegative, "open": flag}, _cone),
    "torus": ({"major": positive, "minor": positive}, _torus),
    "triangle": ({"corners": corners}, _triangle),
}


def _nonzero_vec3(k, v, i, names=None):
    got = vec3(k, v, i, names)
    return got if got is not None and 0.0 not in got[0] else None


_TRANSFORMS = {"translate": (vec3, Translate), "rotate": (vec3, Rotate),
               "scale": (_nonzero_vec3, Scale)}  # ('matrix' and its checks: the general path)

_FINISH = {"ambient": rgb, "emission": rgb, "diffuse": nonnegative, "brilliance": positive,
           "phong": nonnegative, "phong_size": positive, "specular": nonnegative,
           "roughness": positive, "reflection": rgb, "conserve_energy": flag}


# ---------------------------------------------------------------------------------- blocks
def solid(k, v, i):
    """After `pigment`, a solid colour: (its values, the index of the value that gives it,
    the index after it), or None."""
    if k[i] == "{":  # POV-Ray's braces, where `color` may lead the colour
        j = i + 1
        if k[j] == "w" and (v[j] == "color" or v[j] == "colour"):
            got = color_values(k, v, j + 1)
        else:
            got = color_values(k, v, j)
        if got is None or k[got[1]] != "}":
            return None
        return got[0], j, got[1] + 1
    got = color_values(k, v, i)
    if got is None:
        return None
    return got[0], i, got[1]


def _pigment(k, v, i, pos):
    """After `pigment`: (Solid, index after it), or None."""
    got = solid(k, v, i)
    if got is None:
        return None
    return Solid(Color(*got[0]), pos=pos(got[1])), got[2]


def _finish(k, v, i, pos):
    """After `finish`: ((the finish's values by name, their `reflection`'s position), index
    after it), or None."""
    if k[i] != "{":
        return None
    values = {}
    i += 1
    while k[i] != "}":
        if k[i] != "w":
            return None
        name = v[i]
        read = _FINISH.get(name)
        if read is None or name in values or (name == "reflection" and k[i + 1] == "{"):
            return None
        got = read(k, v, i + 1)
        if got is None:
            return None
        values[name] = got[0] if name != "reflection" else \
            Reflection(got[0], got[0], 1.0, False, pos=pos(i))
        i = got[1]
    return values, i + 1


def _material(k, v, i, pos, named):
    """After `material`: (Material, index after it), or None."""
    if k[i] == "w":  # a named one, unchanged (a name with braces after it: the general path)
        m = named(v[i])
        if m is None or k[i + 1] == "{":
            return None
        return m, i + 1
    if k[i] != "{":
        return None
    i += 1
    pigment = finish = None
    first = None
    while k[i] != "}":
        at = i
        w = v[i] if k[i] == "w" else None
        if w == "pigment" and pigment is None:
            got = _pigment(k, v, i + 1, pos)
        elif w == "finish" and finish is None:
            got = _finish(k, v, i + 1, pos)
        else:
            return None
        if got is None:
            return None
        if w == "pigment":
            pigment = got[0]
        else:
            finish = (got[0], at)
        i = got[1]
        if first is None:
            first = at
    if first is None:
        return defaults.MATERIAL, i + 1
    return _changed(defaults.MATERIAL, pigment, finish, pos(first), pos), i + 1


def _changed(base: Material, pigment, finish, at, pos) -> Material:
    """`base` with a new pigment and finish values (either may be None), at `at`."""
    f = base.finish
    if finish is not None:
        values, where = finish
        f = dataclasses.replace(f, **values, pos=pos(where))  # (as build_finish does)
    return Material(pigment if pigment is not None else base.pigment, f, base.interior,
                    None, pos=at)


# ---------------------------------------------------------------------------------- objects
class Names(NamedTuple):
    """What the reader may look up: `material(name)`, the material of that name or None;
    `value(name)`, the number (a float) or 3-vector (a tuple) of that name or None (a name
    of anything else, or of nothing)."""

    material: Callable
    value: Callable
    object: Callable = lambda name: None  # the Object of that name or None (for `use`)


def literal_object(k, v, at, pos, names: Names):
    """The Object of the statement at token `at` and the index after it, when the statement
    is a literal object this module reads; None otherwise. `pos(i)` is token i's position."""
    base = None
    if k[at] == "w" and v[at] == "use" and k[at + 1] == "w" and k[at + 2] == "{":
        base = names.object(v[at + 1])  # (a placement of a named object)
        if base is None:
            return None
        readers, make, first = _USE, None, at + 3
    elif k[at] != "w" or k[at + 1] != "{":
        return None
    else:
        spec = SHAPES.get(v[at])
        if spec is None:
            return None
        (readers, make), first = spec, at + 2
    ps = {}
    transforms = []
    inverse = no_shadow = None
    material = None
    pigment = finish = None
    first_override = None
    i = first
    while k[i] != "}":
        if k[i] != "w":
            return None
        w = v[i]
        read = readers.get(w)
        if read is not None:
            if w in ps:
                return None
            got = read(k, v, i + 1, names)
            if got is None:
                return None
            ps[w], i = got
            continue
        t = _TRANSFORMS.get(w)
        if t is not None:
            got = t[0](k, v, i + 1, names)
            if got is None:
                return None
            transforms.append(t[1](got[0], pos=pos(i)))
            i = got[1]
        elif w == "material":
            if material is not None:
                return None
            got = _material(k, v, i + 1, pos, names.material)
            if got is None:
                return None
            material, i = got
        elif w == "pigment" or w == "finish":
            if (pigment if w == "pigment" else finish) is not None:
                return None
            got = (_pigment if w == "pigment" else _finish)(k, v, i + 1, pos)
            if got is None:
                return None
            if first_override is None:
                first_override = i
            if w == "pigment":
                pigment = got[0]
            else:
                finish = (got[0], i)
            i = got[1]
        elif w == "inverse" or w == "no_shadow":
            if (inverse if w == "inverse" else no_shadow) is not None:
                return None
            value, i = flag(k, v, i + 1)
            if w == "inverse":
                inverse = value
            else:
                no_shadow = value
        else:
            return None
    here = pos(at)
    name = None
    if base is not None:  # as the builder's `use`: the named object's, then these
        shape, name = base.shape, v[at + 1]
        material = base.material if material is None else material
        transforms = list(base.transforms) + transforms
        inverse = base.inverse != bool(inverse)
        no_shadow = base.no_shadow if no_shadow is None else no_shadow
    else:
        shape = make(ps, here)
        if shape is None:
            return None
    if first_override is not None:
        material = _changed(material or defaults.MATERIAL, pigment, finish,
                            pos(first_override), pos)
    return Object(shape, material, tuple(transforms), bool(inverse), bool(no_shadow), name,
                  pos=here), i + 1


_USE: dict = {}  # a placement has no parameters of its own


# ---------------------------------------------------------------------------------- runs
RUN_FROM = 256  # spheres in a row kept as a SphereRun (fewer: Objects, as everywhere else)


def sphere_row(k, v, at):
    """`sphere { center V radius R material { pigment C } }` (or `pigment C` for the
    material; items in any order) at token `at`: (the centre's and radius's values, the
    colour's five, the indices of `sphere`, of `pigment` and of the colour's value, the index
    after it), or None for any other statement (literal_object may still read it)."""
    if v[at] != "sphere" or k[at] != "w" or k[at + 1] != "{":
        return None
    center = radius = c = None
    i = at + 2
    while k[i] != "}":
        if k[i] != "w":
            return None
        w = v[i]
        if w == "center" and center is None:
            got = vec3(k, v, i + 1)
            if got is None:
                return None
            center, i = got
        elif w == "radius" and radius is None:
            got = positive(k, v, i + 1)
            if got is None:
                return None
            radius, i = got
        elif c is not None:
            return None
        elif w == "pigment":
            got = solid(k, v, i + 1)
            if got is None:
                return None
            c, at_pigment, at_color, i = got[0], i, got[1], got[2]
        elif w == "material" and k[i + 1] == "{" and k[i + 2] == "w" and v[i + 2] == "pigment":
            got = solid(k, v, i + 3)
            if got is None or k[got[2]] != "}":
                return None
            c, at_pigment, at_color, i = got[0], i + 2, got[1], got[2] + 1
        else:
            return None
    if center is None or radius is None or c is None:
        return None
    return center, radius, c, at, at_pigment, at_color, i + 1


def _run(rows, parser) -> SphereRun:
    """The SphereRun of sphere_row's rows (positions from the parser's line and column of
    every token)."""
    n = len(rows)
    center = np.array([r[0] for r in rows], np.float64).reshape(n, 3)
    radius = np.array([r[1] for r in rows], np.float64)
    color = np.array([r[2] for r in rows], np.float64).reshape(n, 5)
    tokens = np.array([r[3:6] for r in rows], np.int64).reshape(n, 3)
    lines = np.frombuffer(parser.lines, np.int32)[tokens]
    cols = np.frombuffer(parser.cols, np.int32)[tokens]
    at = np.stack([lines[:, 0], cols[:, 0], lines[:, 1], cols[:, 1], lines[:, 2],
                   cols[:, 2]], axis=1).astype(np.int32)
    for a in (center, radius, color, at):
        a.flags.writeable = False
    return SphereRun(parser.file, center, radius, color, at, defaults.FINISH,
                     defaults.INTERIOR)


def literal_objects(parser, names: Names, most: int = 65536):
    """The literal objects from the parser's cursor on, while statements are literal objects,
    at most `most`: (a list of Objects and of SphereRuns for RUN_FROM or more spheres in a
    row, the index after the last), or None when the first statement is not one. (One call
    for a run of them: the caller's steps for each cost as much as reading it.)"""
    k, v, pos = parser.k, parser.v, parser.pos
    at = parser.i
    out, rows = [], []
    n = 0
    while n < most:
        row = sphere_row(k, v, at)
        if row is not None:
            rows.append(row)
            at = row[-1]
            n += 1
            continue
        got = literal_object(k, v, at, pos, names)
        if got is None:
            break
        _flush(rows, out, parser)
        out.append(got[0])
        at = got[1]
        n += 1
    _flush(rows, out, parser)
    return (out, at) if out else None


def _flush(rows: list, out: list, parser) -> None:
    """Pending sphere rows into `out`: a SphereRun, or Objects when they are few."""
    if len(rows) >= RUN_FROM:
        out.append(_run(rows, parser))
    elif rows:
        run = _run(rows, parser)
        out.extend(run.objects())
    rows.clear()
