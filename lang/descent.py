"""A hand-written recursive-descent parser for scenes without errors: the fast path of
lang._parser.parse_syntax.

lark's LALR parser (lang/scene.lark, lang/_parser.py) is the language's reference and the
only source of syntax errors. It costs about 15 microseconds a token in Python, which made a
file of 100,000 spheres take 45 s to parse. This parser reads the same language at a tenth
of that and builds the same lang.syntax tree, position for position (tests compare the two
on every scene in the repository and on generated ones). It never reports an error: at the
first thing it does not expect it raises Fallback, and parse_syntax parses the file again
with lark, which says what is wrong and where.

The rules below are the grammar's, written as code; where the grammar lets a word be a
keyword or a name, the word is the keyword exactly where lark's contextual lexer would make
it one (the keywords the parser state accepts there), and a value followed by `-`, `(` or
`.` continues the value, as LALR's shift does.
"""

from __future__ import annotations

from lang.ir import FLAG, LIGHT_KINDS, LIGHT_SYNTAX, ONE, SHAPE_PARAMS, THREE, TWO, Pos
from lang.syntax import Block, Expr, Param, Stmt
from lang.tokens import positions, tokens


class Fallback(Exception):
    """The text is not one this parser reads: lark parses it instead (and reports why)."""


_new_tuple = tuple.__new__  # Pos without its Python-level __new__: one a token
_SUMS = {"+": "add", "-": "sub"}
_PRODUCTS = {"*": "mul", "/": "div"}
_CONTINUES = frozenset("+-*/.")  # what may follow a number within the same value
_COLOR_KW = frozenset(("rgb", "rgbf", "rgbt", "rgbft"))
_STARTS_COLOR = _COLOR_KW | {"color", "colour"}  # words that take the value after them
_BOOL = {"true": True, "on": True, "false": False, "off": False}
_TRANSFORMS = frozenset(("translate", "rotate", "scale", "matrix"))
_SHAPES = frozenset(SHAPE_PARAMS)
_CSG = frozenset(("group", "union", "intersection", "difference", "merge"))
_LIGHT_KINDS = frozenset(LIGHT_KINDS)

# What follows each parameter keyword: E one value, E2 two values, E3 three separated by
# commas, B an optional on/off, OPT_E an optional value, NONE nothing, and the special forms.
E, E2, E3, B, OPT_E, NONE = ONE, TWO, THREE, FLAG, "opt_e", "none"
_PARAMS = {
    "settings": {"image": E2, "width": E, "height": E, "antialias": "antialias",
                 "max_trace_level": E, "adc_bailout": E, "background": E, "ambient_light": E},
    "antialias": {"method": "method", "samples": E, "threshold": E, "depth": E},
    "camera": {"perspective": NONE, "orthographic": NONE, "location": E, "look_at": E,
               "angle": E, "up": E, "right": E, "sky": E, "direction": E},
    "light": LIGHT_SYNTAX,
    "finish": {"ambient": E, "emission": E, "diffuse": E, "brilliance": E, "phong": E,
               "phong_size": E, "specular": E, "roughness": E, "metallic": OPT_E,
               "reflection": "reflection", "conserve_energy": B},
    "reflection": {"fresnel": B, "falloff": E},
    "interior": {"ior": E, "fade_distance": E, "fade_power": E, "fade_color": E},
    **SHAPE_PARAMS,  # (the same codes: E one value, E3 three, B a flag, "list", "string")
    "flag": {"inverse": B, "no_shadow": B},
}
for _kind in _CSG:
    _PARAMS[_kind] = {}
_FLAGS = _PARAMS["flag"]
# Every keyword of the grammar. lark lexes a word in the parser state left by the token
# before it; after a value (a number, a name, '>' or ')') that state is shared by every place a
# value ends, so a keyword that may follow a value anywhere is read as that keyword even where
# a second value is due (`samples 4 jitter`, `image 320 width`: errors in lark). A second
# value starting with one of these words is left to lark. ('color' and 'colour' start values.)
KEYWORDS = frozenset(
    {w for table in _PARAMS.values() for w in table}
    | _SHAPES | _CSG | _TRANSFORMS | _LIGHT_KINDS
    | {"include", "let", "settings", "camera", "light", "material", "object", "use",
       "pigment", "finish", "interior", "checker", "gradient", "image_map", "direction",
       "color_map", "file", "interpolate", "once", "inverse", "no_shadow"})
_NOT_A_SECOND_VALUE = KEYWORDS - {"color", "colour"}
_WORDS = {"method": frozenset(("none", "grid", "pov", "adaptive")),
          "interpolate": frozenset(("nearest", "bilinear"))}


def parse(text: str, filename: str, max_nesting: int, shortcut=None) -> list:
    """The statements of `text`, or Fallback. `shortcut`: see `statements`."""
    return list(statements(text, filename, max_nesting, shortcut))


def statements(text: str, filename: str, max_nesting: int, shortcut=None):
    """The statements of `text` one at a time, as they are read (so that a large file's
    syntax tree need not exist all at once); Fallback where reading stops.

    `shortcut(parser)`, when given, is asked first at each statement: it may read what
    starts at the parser's cursor itself (the builder's literal objects, lang/literal.py,
    from the parser's tokens and positions), returning (what it read, the index after it),
    which is yielded in the place of the statements it read; or None, and the statement is
    read here."""
    try:
        parser = _Parser(text, filename, max_nesting)
        k = parser.k
        while k[parser.i] != "$END":
            if shortcut is not None:
                got = shortcut(parser)
                if got is not None:
                    item, parser.i = got
                    yield item
                    continue
            yield parser.statement()
    except (RecursionError, IndexError):  # far too deep, or past the end: lark decides
        raise Fallback from None


class _Parser:
    def __init__(self, text: str, filename: str, max_nesting: int):
        kinds, values, starts, depth = tokens(text)
        if None in kinds:
            raise Fallback  # a character the language does not have
        if depth > max_nesting:
            raise Fallback  # too deep: lark's error
        self.lines, self.cols = positions(text, starts)  # (the last: "$END"'s)
        kinds.append("$END")
        values.append("")
        self.k, self.v = kinds, values
        self.i = 0
        self.file = filename

    # ------------------------------------------------------------------ tokens
    def pos(self, i: int) -> Pos:
        # Made when asked (a position a token would cost more memory than the tree).
        return _new_tuple(Pos, (self.file, self.lines[i], self.cols[i]))

    def expect(self, kind: str) -> int:
        i = self.i
        if self.k[i] != kind:
            raise Fallback
        self.i = i + 1
        return i

    def word(self) -> str:
        """The word at the cursor (not consumed), or '' when it is not a word."""
        i = self.i
        return self.v[i] if self.k[i] == "w" else ""

    def name(self) -> int:
        i = self.i
        if self.k[i] != "w":
            raise Fallback
        self.i = i + 1
        return i

    # ------------------------------------------------------------------ statements
    def statement(self):
        i = self.i
        w = self.word()
        if w == "include":
            self.i += 1
            s = self.expect("s")
            return Stmt("include", self.pos(i), (self.v[s][1:-1],))
        if w == "let":
            self.i += 1
            n = self.name()
            self.expect("=")
            return Stmt("let", self.pos(i), (self.v[n], self.expr()), self.pos(n))
        if w == "settings":
            self.i += 1
            return self.block("settings", i)
        if w == "camera":
            self.i += 1
            return self.block("camera", i)
        if w == "light":
            self.i += 1
            kind = self.name()
            if self.v[kind] not in _LIGHT_KINDS:
                raise Fallback
            b = self.block("light", i)
            b.name = self.v[kind]
            return b
        if w == "material":
            self.i += 1
            n = self.name()
            base = None
            if self.k[self.i] == "=":
                self.i += 1
                base = self.name()
            body = Block("material", self.pos(i), self.material_items(),
                         name=self.v[base] if base is not None else None,
                         name_pos=self.pos(base) if base is not None else None)
            return Stmt("material_def", self.pos(i), (self.v[n], body), self.pos(n))
        if w == "object":
            self.i += 1
            n = self.name()
            self.expect("=")
            return Stmt("object_def", self.pos(i), (self.v[n], self.object()), self.pos(n))
        return self.object()

    def object(self) -> Block:
        i = self.i
        w = self.word()
        if w in _SHAPES or w in _CSG:
            self.i += 1
            return self.block(w, i)
        if w == "use":
            self.i += 1
            n = self.name()
            items = []
            if self.k[self.i] == "{":
                self.i += 1
                while self.k[self.i] != "}":
                    items.append(self.object_item(None))
                self.i += 1
            return Block("use", self.pos(i), items, name=self.v[n], name_pos=self.pos(n))
        raise Fallback

    def block(self, kind: str, at: int) -> Block:
        """`{ items }` of a settings, camera, light, finish, interior, shape or CSG block."""
        self.expect("{")
        params = _PARAMS[kind]
        objects = kind in _CSG or kind in _SHAPES
        csg = kind in _CSG
        items = []
        k, v = self.k, self.v
        while k[self.i] != "}":
            i = self.i
            w = v[i] if k[i] == "w" else ""
            if w in params:
                items.append(self.param(w, params[w]))
            elif csg and (w in _SHAPES or w in _CSG or w == "use"):
                items.append(self.object())
            elif objects:
                items.append(self.object_item(w))
            else:
                raise Fallback
        self.i += 1
        return Block(kind, self.pos(at), items)

    def object_item(self, w):
        """A transform, material, pigment, finish, interior or flag inside an object."""
        if w is None:
            w = self.word()
        if w in _TRANSFORMS:
            return self.transform()
        if w == "material":
            return self.material()
        if w == "pigment":
            return self.pigment()
        if w == "finish" or w == "interior":
            i = self.i
            self.i += 1
            return self.block(w, i)
        if w in _FLAGS:
            return self.param(w, B)
        raise Fallback

    def transform(self) -> Param:
        i = self.i
        self.i += 1
        return Param(self.v[i], self.pos(i), [self.expr()])

    def param(self, w: str, shape: str) -> Param:
        i = self.i
        self.i += 1
        k = self.k
        if shape == E:
            args = [self.expr()]
        elif shape == E2:
            args = [self.expr(), self.second_expr()]
        elif shape == E3:
            args = [self.expr()]
            for _ in range(2):
                self.expect(",")
                args.append(self.expr())
        elif shape == B:
            args = []
            j = self.i
            if k[j] == "w" and self.v[j] in _BOOL:
                self.i += 1
                args.append(Expr("bool", self.pos(j), _BOOL[self.v[j]]))
        elif shape == NONE:
            args = []
        elif shape == OPT_E:  # `metallic [value]`: a finish keyword next is not a value
            j = self.i
            args = []
            if not (k[j] == "w" and self.v[j] in _PARAMS["finish"]) and self.starts_expr(j):
                args.append(self.expr())
        elif shape == "antialias" or shape == "reflection":
            if k[self.i] == "{":
                args = [self.reflection() if shape == "reflection" else self.block(shape,
                                                                                   self.i)]
            else:
                args = [self.expr()]
        elif shape == "method":
            j = self.name()
            if self.v[j] not in _WORDS["method"]:
                raise Fallback
            args = [Expr("word", self.pos(j), self.v[j])]
        elif shape == "list":
            self.expect("{")
            args = []
            if k[self.i] != "}":
                args.append(self.expr())
                while k[self.i] == ",":
                    self.i += 1
                    args.append(self.expr())
            self.expect("}")
        elif shape == "string":
            j = self.expect("s")
            args = [Expr("string", self.pos(j), self.v[j][1:-1])]
        else:  # pragma: no cover - a table entry without a rule
            raise AssertionError(shape)
        return Param("color" if w == "colour" else w, self.pos(i), args)

    def reflection(self) -> Block:
        """`{ min [, max] fresnel falloff ... }` after `reflection`."""
        at = self.expect("{")
        args = [self.expr()]
        if self.k[self.i] == ",":
            self.i += 1
            args.append(self.expr())
        params = _PARAMS["reflection"]
        items = []
        while self.k[self.i] != "}":
            w = self.word()
            if w not in params:
                raise Fallback
            items.append(self.param(w, params[w]))
        self.i += 1
        return Block("reflection", self.pos(at), items, args=args)

    # ------------------------------------------------------------------ materials
    def material_items(self) -> list:
        """`{ pigment | finish | interior ... }`."""
        self.expect("{")
        items = []
        while self.k[self.i] != "}":
            w = self.word()
            if w == "pigment":
                items.append(self.pigment())
            elif w == "finish" or w == "interior":
                i = self.i
                self.i += 1
                items.append(self.block(w, i))
            else:
                raise Fallback
        self.i += 1
        return items

    def material(self) -> Block:
        i = self.i
        self.i += 1
        if self.k[self.i] == "{":
            return Block("material", self.pos(i), self.material_items())
        n = self.name()
        items = self.material_items() if self.k[self.i] == "{" else []
        return Block("material_ref", self.pos(i), items, name=self.v[n], name_pos=self.pos(n))

    def pigment(self) -> Block:
        i = self.i
        self.i += 1
        if self.k[self.i] == "{":  # POV-Ray's `pigment { ... }`
            self.i += 1
            body = self.pigment_body()
            self.expect("}")
            return Block("pigment", self.pos(i), [body], name="{")
        return Block("pigment", self.pos(i), [self.pigment_body()])

    def pigment_body(self) -> Block:
        i = self.i
        w = self.word()
        if w == "checker":
            self.i += 1
            self.expect("{")
            args, items = [], []
            w = self.word()
            if self.k[self.i] != "}" and w not in _TRANSFORMS:
                args.append(self.pigment_arg())
                self.expect(",")
                args.append(self.pigment_arg())
            while self.k[self.i] != "}":
                if self.word() not in _TRANSFORMS:
                    raise Fallback
                items.append(self.transform())
            self.i += 1
            return Block("checker", self.pos(i), items, args=args)
        if w == "gradient":
            self.i += 1
            self.expect("{")
            items = []
            while self.k[self.i] != "}":
                w = self.word()
                if w == "direction":
                    items.append(self.param(w, E))
                elif w == "color_map":
                    j = self.i
                    self.i += 1
                    self.expect("{")
                    entries = []
                    while self.k[self.i] == "[":
                        at = self.i
                        self.i += 1
                        entry = [self.expr(), self.second_expr()]
                        self.expect("]")
                        entries.append(Param("entry", self.pos(at), entry))
                    self.expect("}")
                    items.append(Param("color_map", self.pos(j), entries))
                elif w in _TRANSFORMS:
                    items.append(self.transform())
                else:
                    raise Fallback
            self.i += 1
            return Block("gradient", self.pos(i), items)
        if w == "image_map":
            self.i += 1
            self.expect("{")
            items = []
            while self.k[self.i] != "}":
                w = self.word()
                if w == "file":
                    items.append(self.param(w, "string"))
                elif w == "interpolate":
                    j = self.i
                    self.i += 1
                    n = self.name()
                    if self.v[n] not in _WORDS["interpolate"]:
                        raise Fallback
                    items.append(Param(w, self.pos(j), [Expr("word", self.pos(n), self.v[n])]))
                elif w == "once":
                    items.append(self.param(w, B))
                elif w in _TRANSFORMS:
                    items.append(self.transform())
                else:
                    raise Fallback
            self.i += 1
            return Block("image_map", self.pos(i), items)
        value = self.expr()
        return Block("solid", value.pos, [value])

    def pigment_arg(self) -> Block:
        if self.word() == "pigment":
            self.i += 1
            return self.pigment_body()
        value = self.expr()
        return Block("solid", value.pos, [value])

    # ------------------------------------------------------------------ expressions
    def starts_expr(self, i: int) -> bool:
        kind = self.k[i]
        return kind in ("n", "w", "<", "(", "-", "+")

    def second_expr(self) -> Expr:
        """A value that directly follows another (`samples 4 4`, `[0 rgb 1]`)."""
        i = self.i
        if self.k[i] == "w" and self.v[i] in _NOT_A_SECOND_VALUE:
            raise Fallback
        return self.expr()

    def expr(self) -> Expr:
        # A lone number or negated number (most values of a large scene) skips the descent.
        i, k = self.i, self.k
        if k[i] == "n" and k[i + 1] not in _CONTINUES:
            self.i = i + 1
            return Expr("number", self.pos(i), self.v[i])
        if k[i] == "-" and k[i + 1] == "n" and k[i + 2] not in _CONTINUES:
            self.i = i + 2
            return Expr("neg", self.pos(i), (Expr("number", self.pos(i + 1), self.v[i + 1]),))
        if k[i] == "<" or (k[i] == "w" and self.v[i] in _COLOR_KW and k[i + 1] == "<"):
            # A vector, or `rgb` of one: when nothing follows that continues the value, it
            # is the whole value (what the descent below would return, a few calls sooner).
            if k[i] == "<":
                value = self.literal_vector(i) or self.atom()
                # `<...> + lift`: the rest as the general rules read it, the vector their
                # first atom
                return value if k[self.i] not in _CONTINUES else self.rest_of_value(value)
            self.i = i + 1
            value = Expr("color", self.pos(i),
                         (self.v[i], self.literal_vector(i + 1) or self.atom()))
            if k[self.i] not in _CONTINUES:
                return value
            self.i = i  # `rgb <...>.x`: the general rules decide
        return self.binary(self.product, _SUMS)

    def rest_of_value(self, value: Expr) -> Expr:
        """What `binary(self.product, _SUMS)` reads from an expression whose first atom,
        `value`, has just been read: its components, then products, then sums."""
        k = self.k
        while k[self.i] == ".":  # (unary's)
            self.i += 1
            n = self.name()
            value = Expr("component", self.pos(n), (value, self.v[n]))
        while (op := _PRODUCTS.get(k[self.i])) is not None:
            self.i += 1
            value = Expr(op, value.pos, (value, self.unary()))
        while (op := _SUMS.get(k[self.i])) is not None:
            self.i += 1
            value = Expr(op, value.pos, (value, self.product()))
        return value

    def literal_vector(self, i: int) -> Expr | None:
        """`<a, -b, ...>` at i, every component a number, a name or an on/off word, or one
        negated, read without the descent (the Exprs that `atom` would make); None for any
        other vector."""
        k, v = self.k, self.v
        j = i + 1
        items = []
        while True:
            t = j + 1 if k[j] == "-" else j
            if k[t + 1] != "," and k[t + 1] != ">":
                return None
            if k[t] == "n":
                e = Expr("number", self.pos(t), v[t])
            elif k[t] == "w" and v[t] not in _STARTS_COLOR:
                e = Expr("bool", self.pos(t), _BOOL[v[t]]) if v[t] in _BOOL else \
                    Expr("ref", self.pos(t), v[t])
            else:
                return None
            items.append(e if t == j else Expr("neg", self.pos(j), (e,)))
            j = t + 1
            if k[j] == ">":
                break
            j += 1
        if len(items) < 2:
            return None
        self.i = j + 1
        return Expr("vector", self.pos(i), tuple(items))

    def product(self) -> Expr:
        return self.binary(self.unary, _PRODUCTS)

    def binary(self, operand, ops: dict) -> Expr:
        """operand (op operand)*, left-associative; each Expr at its left operand's place."""
        left = operand()
        k = self.k
        while (op := ops.get(k[self.i])) is not None:
            self.i += 1
            left = Expr(op, left.pos, (left, operand()))
        return left

    def unary(self) -> Expr:
        i = self.i
        kind = self.k[i]
        if kind == "-":
            self.i += 1
            return Expr("neg", self.pos(i), (self.unary(),))
        if kind == "+":
            self.i += 1
            return self.unary()
        if kind == "w":
            w = self.v[i]
            if w in _COLOR_KW:
                self.i += 1
                return Expr("color", self.pos(i), (w, self.unary()))
            if w == "color" or w == "colour":
                self.i += 1
                return Expr("color_word", self.pos(i), (w, self.unary()))
        value = self.atom()
        k = self.k
        while k[self.i] == ".":
            self.i += 1
            n = self.name()
            value = Expr("component", self.pos(n), (value, self.v[n]))
        return value

    def atom(self) -> Expr:
        i = self.i
        kind = self.k[i]
        if kind == "n":
            self.i += 1
            return Expr("number", self.pos(i), self.v[i])
        if kind == "<":
            self.i += 1
            items = [self.expr()]
            while self.k[self.i] == ",":
                self.i += 1
                items.append(self.expr())
            if len(items) < 2:
                raise Fallback
            self.expect(">")
            return Expr("vector", self.pos(i), tuple(items))
        if kind == "w":
            w = self.v[i]
            self.i += 1
            if w in _BOOL:
                return Expr("bool", self.pos(i), _BOOL[w])
            if self.k[self.i] == "(":
                self.i += 1
                args = [self.expr()]
                while self.k[self.i] == ",":
                    self.i += 1
                    args.append(self.expr())
                self.expect(")")
                return Expr("call", self.pos(i), (w, tuple(args)))
            return Expr("ref", self.pos(i), w)
        if kind == "(":
            self.i += 1
            value = self.expr()
            self.expect(")")
            return value
        raise Fallback
