"""The plain syntax tree between the parser and the builder: no lark types, no evaluation."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lang.ir import Pos


@dataclass(slots=True)
class Expr:
    """An unevaluated expression: op is number, vector, color, color_word, component, call,
    ref, bool, string, word, add, sub, mul, div or neg; `value` holds the token text or the
    operands: (keyword, operand) for color (`rgb ...`) and color_word (`color ...`), (operand,
    name) for component (`V.x`), whose position is the name's."""

    op: str
    pos: Pos
    value: Any


@dataclass(slots=True)
class Param:
    """`keyword value...` inside a block; transforms are Params named by their operation."""

    name: str
    pos: Pos
    args: list


@dataclass(slots=True)
class Block:
    """`kind { items }`; `name` is a light's kind, a referenced or base material, a used
    object, or "{" for a pigment written in braces (POV-Ray's `pigment { color Red }`);
    `args` are positional values (checker colours, reflection min/max)."""

    kind: str
    pos: Pos
    items: list
    name: str | None = None
    name_pos: Pos | None = None
    args: list = field(default_factory=list)


@dataclass(slots=True)
class Stmt:
    """A top-level statement that is not a block: include, let, material_def, object_def."""

    kind: str
    pos: Pos
    value: tuple
    name_pos: Pos | None = None
