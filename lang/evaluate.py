"""Expression evaluation: numbers, vectors, colours, booleans and strings. No Python eval.

Evaluation walks the expression with an explicit stack, so a very long chain such as
`1 + 1 + ... + 1` cannot exhaust Python's recursion limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lang.errors import clip
from lang.ir import Color, Pos
from lang.syntax import Expr


class Word(str):
    """A bare keyword value such as an anti-aliasing method name."""


@dataclass(frozen=True)
class Vector:
    """A vector value of any arity (3 for points and directions, 12 for a matrix)."""

    v: tuple[float, ...]


class EvalError(Exception):
    def __init__(self, pos: Pos, message: str):
        super().__init__(message)
        self.pos = pos
        self.message = message


class Poisoned(Exception):
    """An expression used a name whose definition already failed: no second report."""


BUILTINS = {"pi": math.pi, "x": Vector((1.0, 0.0, 0.0)), "y": Vector((0.0, 1.0, 0.0)),
            "z": Vector((0.0, 0.0, 1.0))}

COLOR_ARITY = {"rgb": 3, "rgbf": 4, "rgbt": 4, "rgbft": 5}


def type_name(value) -> str:
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, float):
        return "a number"
    if isinstance(value, Vector):
        return "a vector" if len(value.v) == 3 else f"a {len(value.v)}-vector"
    if isinstance(value, Color):
        return "a colour"
    if isinstance(value, Word):
        return f"the word '{value}'"
    if isinstance(value, str):
        return "a string"
    return type(value).__name__


def _children(e: Expr) -> tuple:
    if e.op in ("vector", "add", "sub", "mul", "div", "neg"):
        return e.value
    if e.op in ("color", "color_word"):
        return (e.value[1],)
    if e.op == "component":
        return (e.value[0],)
    if e.op == "call":
        return e.value[1]
    return ()


def evaluate(expr: Expr, lookup):
    """The value of `expr`; `lookup(name, pos)` resolves names. Raises EvalError."""
    # Most values in a large scene are literals: a number, a vector of numbers, `rgb` of
    # one. They skip the general walk below (which gives the same value, and every error).
    op = expr.op
    if op == "number" or op == "vector":
        value = _plain(expr, lookup)
        if value is not None:
            return value
    elif op == "color" and expr.value[1].op in ("number", "vector"):
        value = _plain(expr.value[1], lookup)
        if value is not None:
            return _color(expr.pos, expr.value[0], value)
    try:
        return _evaluate_nested(expr, lookup, 0)
    except _TooDeep:
        pass  # a long chain (`1 + 1 + ... + 1`): the walk below, which has no depth limit
    results: dict[int, object] = {}
    stack = [(expr, False)]
    while stack:
        e, ready = stack.pop()
        kids = _children(e)
        if not ready:
            stack.append((e, True))
            stack.extend((k, False) for k in reversed(kids))
            continue
        args = [results.pop(id(k)) for k in kids]
        results[id(e)] = _apply(e, args, lookup)
    return results[id(expr)]


class _TooDeep(Exception):
    pass


RECURSION_DEPTH = 40  # operands deeper than this are left to the walk (Python's stack is finite)


def _evaluate_nested(e: Expr, lookup, depth: int):
    """`evaluate` by recursion: the walk's order (operands left to right, each before its
    operator), so the same value or the same first error, without its stack and table."""
    if depth > RECURSION_DEPTH:
        raise _TooDeep
    return _apply(e, [_evaluate_nested(k, lookup, depth + 1) for k in _children(e)], lookup)


def _plain(e: Expr, lookup):
    """A finite number, or a vector of them and of names of numbers, each maybe negated
    (`<0, R, -R>`): its value, as the walk gives it; None for anything else, or where a
    name is not a number (the walk then says what is wrong, at the first thing wrong)."""
    if e.op == "number":
        x = float(e.value)
        return x if math.isfinite(x) else None
    v = []
    for k in e.value:
        neg = k.op == "neg"
        if neg:
            k = k.value[0]
        if k.op == "number":
            x = float(k.value)
            if not math.isfinite(x):
                return None  # (the walk's error, before any name after it is looked up)
        elif k.op == "ref":
            x = BUILTINS[k.value] if k.value in BUILTINS else lookup(k.value, k.pos)
            if not isinstance(x, float) or isinstance(x, bool):
                return None
        else:
            return None
        v.append(-x if neg else x)  # (-x is the walk's -1 * x, exactly)
    return Vector(tuple(v))


def _finite(pos: Pos, x: float) -> float:
    if not math.isfinite(x):
        raise EvalError(pos, "result is not a finite number")
    return x


def _apply(e: Expr, args: list, lookup):
    op, pos = e.op, e.pos
    if op == "number":
        x = float(e.value)
        if not math.isfinite(x):
            raise EvalError(pos, f"number out of range: {clip(e.value)}")
        return x
    if op == "bool":
        return bool(e.value)
    if op == "string":
        return str(e.value)
    if op == "word":
        return Word(e.value)
    if op == "ref":
        if e.value in BUILTINS:
            return BUILTINS[e.value]
        return lookup(e.value, pos)
    if op == "vector":
        for a, k in zip(args, e.value):
            if not isinstance(a, float) or isinstance(a, bool):
                raise EvalError(k.pos, f"a vector component must be a number, got {type_name(a)}")
        return Vector(tuple(args))
    if op == "color":
        return _color(pos, e.value[0], args[0])
    if op == "color_word":
        c = as_color(args[0])
        if c is None:
            raise EvalError(pos, f"'{e.value[0]}' {color_problem(args[0])}")
        return c
    if op == "component":
        return component(pos, args[0], e.value[1])
    if op == "call":
        return _call(pos, e.value[0], args)
    if op == "neg":
        return _arith(pos, "mul", -1.0, args[0])
    return _arith(pos, op, args[0], args[1])


def _color(pos: Pos, keyword: str, value) -> Color:
    n = COLOR_ARITY[keyword]
    if isinstance(value, float) and not isinstance(value, bool):
        comps = [value] * n
    elif isinstance(value, Vector):
        if len(value.v) != n:
            raise EvalError(pos, f"'{keyword}' needs {n} components, got {len(value.v)}")
        comps = list(value.v)
    else:
        raise EvalError(pos, f"'{keyword}' expects a number or a vector, got {type_name(value)}")
    r, g, b = comps[:3]
    f = comps[3] if keyword in ("rgbf", "rgbft") else 0.0
    t = comps[-1] if keyword in ("rgbt", "rgbft") else 0.0
    return Color(r, g, b, f, t)


def as_color(value) -> Color | None:
    """`value` where a colour is expected, as POV-Ray reads it: a colour; a number n as
    rgb n; a vector of 3 components as rgb, of 5 as rgbft. None for anything else (a vector
    of 4 is rgbf or rgbt: it must say which)."""
    if isinstance(value, Color):
        return value
    if isinstance(value, float) and not isinstance(value, bool):
        return Color(value, value, value)
    if isinstance(value, Vector) and len(value.v) in (3, 5):
        return Color(*value.v)
    return None


def color_problem(value) -> str:
    """Why `value` is not a colour, to follow "'pigment' " or "'color' "."""
    if isinstance(value, Vector) and len(value.v) == 4:
        return ("expects a colour, got a 4-vector: write 'rgbf <r, g, b, f>' for filter or "
                "'rgbt <r, g, b, t>' for transmit")
    return f"expects a colour, got {type_name(value)}"


# Components by name: POV-Ray's dot items (parser_expressions.cpp, Parse_Num_Factor: a
# component is picked by its index, so .x .y .z name a colour's red, green and blue too).
VECTOR_COMPONENTS = ("x", "y", "z")
COLOR_COMPONENTS = ("red", "green", "blue", "filter", "transmit")
_COLOR_INDEX = {**{n: i for i, n in enumerate(COLOR_COMPONENTS)}, "x": 0, "y": 1, "z": 2}


def component(pos: Pos, value, name: str) -> float:
    """`value.name`: a vector's .x .y .z; a colour's .red .green .blue .filter .transmit
    (or .x .y .z for red, green, blue)."""
    shown = clip(name)
    if isinstance(value, Color):
        if name in _COLOR_INDEX:
            return _as_components(value)[_COLOR_INDEX[name]]
        raise EvalError(pos, f"a colour has no component '.{shown}'" + _component_hint(
            name, tuple(_COLOR_INDEX), ".red, .green, .blue, .filter, .transmit (or .x, .y, .z)"))
    if isinstance(value, Vector):
        if name in VECTOR_COMPONENTS:
            i = VECTOR_COMPONENTS.index(name)
            if i >= len(value.v):
                raise EvalError(pos, f"'.{name}' needs 3 components, got {type_name(value)}")
            return value.v[i]
        if name in COLOR_COMPONENTS:
            raise EvalError(pos, f"a vector has no component '.{name}' (a colour's); its "
                            "components are .x, .y, .z")
        raise EvalError(pos, f"a vector has no component '.{shown}'"
                        + _component_hint(name, VECTOR_COMPONENTS, ".x, .y, .z"))
    raise EvalError(pos, f"'.{shown}' takes a vector or a colour, got {type_name(value)}")


def _component_hint(name: str, accepted, listed: str) -> str:
    """"; did you mean '.red'?" for a near miss (another case, a prefix such as '.r', a
    typo), else the list of components."""
    import difflib
    lower = name.lower()
    close = [n for n in accepted if n == lower] or \
        [n for n in accepted if n.startswith(lower)][:1] or \
        difflib.get_close_matches(lower, accepted, n=1, cutoff=0.6)
    if close:
        return f"; did you mean '.{close[0]}'?"
    return f"; its components are {listed}"


_COLOR_FIELDS = ("r", "g", "b", "filter", "transmit")


def _as_components(x):
    if isinstance(x, bool):
        return None
    if isinstance(x, float):
        return None
    if isinstance(x, Vector):
        return x.v
    if isinstance(x, Color):
        return tuple(getattr(x, f) for f in _COLOR_FIELDS)
    return None


def _arith(pos: Pos, op: str, a, b):
    symbol = {"add": "+", "sub": "-", "mul": "*", "div": "/"}[op]
    for v in (a, b):
        if isinstance(v, (bool, str)) or not isinstance(v, (float, Vector, Color)):
            raise EvalError(pos, f"cannot apply '{symbol}' to {type_name(v)}")
    if isinstance(a, Vector) and isinstance(b, Color) or isinstance(a, Color) and isinstance(b, Vector):
        raise EvalError(pos, f"cannot apply '{symbol}' to a vector and a colour")
    ca, cb = _as_components(a), _as_components(b)
    if ca is not None and cb is not None and len(ca) != len(cb):
        raise EvalError(pos, f"cannot apply '{symbol}' to vectors of {len(ca)} and {len(cb)} components")
    if ca is None and cb is None:
        return _finite(pos, _scalar(pos, op, a, b))
    n = len(ca if ca is not None else cb)
    xs = ca if ca is not None else (a,) * n
    ys = cb if cb is not None else (b,) * n
    out = tuple(_finite(pos, _scalar(pos, op, x, y)) for x, y in zip(xs, ys))
    if isinstance(a, Color) or isinstance(b, Color):
        return Color(*out)
    return Vector(out)


def _scalar(pos: Pos, op: str, x: float, y: float) -> float:
    if op == "add":
        return x + y
    if op == "sub":
        return x - y
    if op == "mul":
        return x * y
    if y == 0.0:
        raise EvalError(pos, "division by zero")
    return x / y


FUNCTIONS = {"sqrt": 1, "sin": 1, "cos": 1, "tan": 1, "radians": 1, "abs": 1, "pow": 2,
             "min": -2, "max": -2}  # -2: two or more arguments


def _call(pos: Pos, name: str, args: list) -> float:
    if name not in FUNCTIONS:
        import difflib
        close = difflib.get_close_matches(name, FUNCTIONS, n=1)
        hint = f"; did you mean '{close[0]}'?" if close else \
            "; functions are " + ", ".join(sorted(FUNCTIONS))
        raise EvalError(pos, f"unknown function '{name}'{hint}")
    arity = FUNCTIONS[name]
    if arity > 0 and len(args) != arity:
        raise EvalError(pos, f"'{name}' takes {arity} argument{'s' * (arity > 1)}, got {len(args)}")
    if arity < 0 and len(args) < 2:
        raise EvalError(pos, f"'{name}' takes two or more arguments, got {len(args)}")
    for a in args:
        if isinstance(a, bool) or not isinstance(a, float):
            raise EvalError(pos, f"'{name}' expects numbers, got {type_name(a)}")
    if name == "sqrt":
        if args[0] < 0:
            raise EvalError(pos, f"sqrt of a negative number ({_short(args[0])})")
        return math.sqrt(args[0])
    if name == "radians":
        return math.radians(args[0])
    if name == "abs":
        return abs(args[0])
    if name == "min":
        return min(args)
    if name == "max":
        return max(args)
    if name == "pow":
        try:
            return _finite(pos, math.pow(args[0], args[1]))
        except (ValueError, OverflowError):
            raise EvalError(pos, f"pow({_short(args[0])}, {_short(args[1])}) is not a real number") from None
    return _finite(pos, getattr(math, name)(args[0]))


def _short(x: float) -> str:
    return f"{x:g}"
