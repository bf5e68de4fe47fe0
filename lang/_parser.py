"""The only module that knows lark: scene text -> a plain syntax tree (lang.syntax), or a
SceneError with the position and a message a person can act on."""

from __future__ import annotations

import difflib
import re
from functools import lru_cache
from pathlib import Path

import lark
from lark import Token, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken
from lark.parsers.lalr_analysis import Shift

from lang import descent
from lang.errors import Diagnostic, SceneError, clip, quote, source_line
from lang.ir import (FLAG, LIGHT_KINDS, LIGHT_SYNTAX, LIST, ONE, SHAPE_PARAMS, STRING, THREE,
                     TWO, Pos)
from lang.syntax import Block, Expr, Param, Stmt

GRAMMAR = Path(__file__).with_name("scene.lark")

# Blocks `{ }` may nest this deep, and so may brackets `( < [` within one value: a sphere
# inside 99 nested unions is at level 100. Far beyond any real scene, and low enough that
# building the IR never nears Python's recursion limit.
MAX_NESTING = 100

_BRACES = ({"LBRACE"}, {"RBRACE"})
_BRACKETS = ({"LPAR", "LESSTHAN", "LSQB"}, {"RPAR", "MORETHAN", "RSQB"})


class _TooDeep(Exception):
    """Raised by the lexer at the first opening brace or bracket past MAX_NESTING."""

    def __init__(self, token: Token):
        super().__init__(token)
        self.token = token


class _Depth:
    """The nesting depth of the parse under way, counted token by token as the lexer makes
    them (brackets inside comments and strings are not tokens, so they do not count)."""

    braces = 0
    brackets = 0
    active = False  # only parse_syntax counts; other uses of the lexer do not

    @classmethod
    def reset(cls) -> None:
        cls.braces = cls.brackets = 0

    @classmethod
    def open_brace(cls, token: Token) -> Token:
        cls.braces += 1
        if cls.braces > MAX_NESTING and cls.active:
            raise _TooDeep(token)
        return token

    @classmethod
    def close_brace(cls, token: Token) -> Token:
        cls.braces -= 1
        return token

    @classmethod
    def open_bracket(cls, token: Token) -> Token:
        cls.brackets += 1
        if cls.brackets > MAX_NESTING and cls.active:
            raise _TooDeep(token)
        return token

    @classmethod
    def close_bracket(cls, token: Token) -> Token:
        cls.brackets -= 1
        return token


_LEXER_CALLBACKS = {
    **{name: _Depth.open_brace for name in _BRACES[0]},
    **{name: _Depth.close_brace for name in _BRACES[1]},
    **{name: _Depth.open_bracket for name in _BRACKETS[0]},
    **{name: _Depth.close_bracket for name in _BRACKETS[1]},
}


class _WholeWords:
    """A postlexer that only passes tokens through; its `always_accept` puts NAME in the
    lexer of every parser state. Without it a state that expects keywords only would lex a
    longer word that starts with one as that keyword and a remainder ('phong_sise' as
    'phong' '_sise', 'light_source' as 'light' '_source'); with it the whole word is a NAME
    (a keyword that is the whole word is still the keyword, by lark's `unless` rule), so
    the error names the word the person wrote."""

    always_accept = ("NAME",)

    def process(self, stream):
        return stream


# How each form of SHAPE_PARAMS value follows its keyword in the grammar.
_FORM_RULES = {ONE: "expr", TWO: "expr expr", THREE: 'expr "," expr "," expr', FLAG: "[BOOL]",
               LIST: '"{" [expr ("," expr)*] "}"', STRING: "STRING"}


def grammar() -> str:
    """scene.lark with the primitives' rules made from SHAPE_PARAMS, and the light kinds and
    parameters from LIGHT_KINDS and LIGHT_SYNTAX."""
    def items(params):
        return " | ".join(f'"{word}" {_FORM_RULES[form]}' for word, form in params.items())

    rules = []
    for kind, params in SHAPE_PARAMS.items():
        rules.append(f'{kind}: "{kind}" "{{" ({kind}_item | _object_item)* "}}"')
        rules.append(f"!{kind}_item: " + items(params))
    return (GRAMMAR.read_text().replace("%%SHAPE_KINDS%%", " | ".join(SHAPE_PARAMS))
            .replace("%%SHAPE_RULES%%", "\n".join(rules))
            .replace("%%LIGHT_KINDS%%", "|".join(LIGHT_KINDS))
            .replace("%%LIGHT_ITEM%%", "!light_item: " + items(LIGHT_SYNTAX)))


@lru_cache(maxsize=1)
def _lark() -> lark.Lark:
    # The transformer runs inside the LALR parser as rules reduce: no tree is built and
    # nothing recurses. Positions come from the tokens, which are all kept for that.
    # cache=True keeps the LALR tables in a temporary file named by a hash of the grammar
    # and these options: a start-up of 20 ms instead of 250.
    # The lexer callbacks count nesting as tokens are made (see _Depth).
    return lark.Lark(grammar(), parser="lalr", keep_all_tokens=True,
                     maybe_placeholders=True, transformer=_TO_SYNTAX, cache=True,
                     lexer_callbacks=_LEXER_CALLBACKS, postlex=_WholeWords())


# After this many syntax errors in one file, stop looking for more.
MAX_SYNTAX_ERRORS = 20


class StreamStopped(Exception):
    """stream_syntax met what only lark can report: parse the whole text with parse_syntax."""


def stream_syntax(text: str, filename: str, shortcut=None):
    """The statements of a text without errors, one at a time as the fast path reads them;
    StreamStopped where it cannot go on (a syntax error, or a text only lark reads).
    `shortcut`: see lang.descent.statements."""
    try:
        yield from descent.statements(text, filename, MAX_NESTING, shortcut)
    except descent.Fallback:
        raise StreamStopped from None


def parse_syntax(text: str, filename: str, shortcut=None) -> list[Stmt]:
    """Parse scene text into statements; raise SceneError on syntax errors.

    After a syntax error the statement holding it is blanked out (newlines kept, so positions
    stay true) and the rest is parsed again, so independent mistakes are reported together.
    `shortcut`: see lang.descent.statements (lark's statements never use it).
    """
    try:
        return descent.parse(text, filename, MAX_NESTING, shortcut)
    except descent.Fallback:
        pass  # lark reads it again and says what is wrong
    diagnostics: list[Diagnostic] = []
    current = text
    global _PUNCT
    parser = _lark()
    _PUNCT = _punctuation()
    _TO_SYNTAX.filename = filename
    while True:
        _Depth.reset()
        _Depth.active = True
        try:
            statements = parser.parse(current)
            break
        except _TooDeep as e:
            deep = e.token
            diagnostics += _error(text, filename, deep.line, deep.column,
                                  f"nesting deeper than {MAX_NESTING} levels").diagnostics
            offset = deep.start_pos
        except UnexpectedInput as e:
            diagnostics += _syntax_error(e, text, filename).diagnostics
            offset = _offset_of(e, current)
        finally:
            _Depth.active = False
        skipped = _blank_statement(current, offset)
        if skipped is None or len(diagnostics) >= MAX_SYNTAX_ERRORS:
            raise SceneError(diagnostics)
        current = skipped
    if diagnostics:
        raise SceneError(diagnostics)
    return statements


_STATEMENT_WORDS = frozenset(
    "include let settings camera light material object use group union intersection "
    "difference merge".split()) | frozenset(SHAPE_PARAMS)


def _offset_of(e: UnexpectedInput, text: str) -> int:
    token = getattr(e, "token", None)
    if token is not None and token.start_pos is not None:
        return token.start_pos
    pos = getattr(e, "pos_in_stream", None)
    return len(text) if pos is None else pos


def _top_level_words(text: str):
    """(offset, word) of every word outside comments, strings and brackets."""
    i, depth, n = 0, 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            i = n if j < 0 else j + 2
        elif c == '"':
            j = text.find('"', i + 1)
            i = n if j < 0 else j + 1
        elif c in "{(<[":
            depth += 1
            i += 1
        elif c in "})>]":
            depth = max(depth - 1, 0)
            i += 1
        elif c.isalpha() or c == "_":
            j = i
            while j < n and (text[j].isalnum() or text[j] == "_"):
                j += 1
            if depth == 0:
                yield i, text[i:j]
            i = j
        else:
            i += 1


def _blank_statement(text: str, offset: int) -> str | None:
    """`text` with the statement around `offset` replaced by spaces, or None if that would
    not make progress."""
    starts = [i for i, w in _top_level_words(text) if w in _STATEMENT_WORDS]
    start = max((i for i in starts if i <= offset), default=None)
    end = min((i for i in starts if i > offset), default=len(text))
    if start is None:
        start = 0
    if end <= start or not text[start:end].strip():
        return None
    blank = "".join(c if c == "\n" else " " for c in text[start:end])
    return text[:start] + blank + text[end:]


def tokens_of(text: str) -> list[str]:
    """The token texts of a scene, for tests that build token soup."""
    return [t.value for t in _lark().lex(text, dont_ignore=False)]


# --------------------------------------------------------------------------------- errors
def _error(text: str, filename: str, line: int, col: int, message: str) -> SceneError:
    return SceneError([Diagnostic(Pos(filename, line, col), message, source_line(text, line))])


def _describe_terminal(name: str) -> str:
    term = next((t for t in _lark().terminals if t.name == name), None)
    if name == "$END":
        return "end of file"
    if term is None:
        return name.lower()
    if term.pattern.type == "str":
        return f"'{term.pattern.value}'"
    return {"NAME": "a name", "NUMBER": "a number", "STRING": "a string",
            "BOOL": "on/off", "COLOR_KW": "a colour"}.get(name, _pattern_words(term))


def _pattern_words(term) -> str:
    raw = term.pattern.value
    if raw.startswith("(") and ")" in raw:
        words = raw[1:raw.index(")")].split("|")
        return " or ".join(f"'{w}'" for w in words)
    return term.name.lower()


_EXPR_START = {"NUMBER", "NAME", "LESSTHAN", "LPAR", "MINUS", "PLUS", "COLOR_KW", "BOOL",
               "COLOR", "COLOUR"}  # the last two: the optional word before a colour


def _keywords(expected) -> list[str]:
    words = []
    for name in expected:
        term = next((t for t in _lark().terminals if t.name == name), None)
        if term is None:
            continue
        if name in ("COLOR", "COLOUR") and "NUMBER" in expected:
            continue  # the word before a colour, where a value may start: not a parameter
        if term.pattern.type == "str" and term.pattern.value.isidentifier():
            words.append(term.pattern.value)
        elif term.pattern.type == "re" and name not in _EXPR_START and name != "STRING":
            desc = _pattern_words(term)
            words += [w.strip("'") for w in desc.split(" or ") if w.startswith("'")]
    return sorted(set(words))


def _context(state) -> str | None:
    """The block the parser is inside, e.g. 'sphere' or 'light spot', from the value stack."""
    if state is None:
        return None
    stack = list(state.value_stack)
    depth = 0  # braces closed since: a block that is complete but not yet reduced
    for i in range(len(stack) - 1, -1, -1):
        v = stack[i]
        if isinstance(v, Token) and v.type == "RBRACE":
            depth += 1
        elif isinstance(v, Token) and v.type == "LBRACE" and depth:
            depth -= 1
        elif isinstance(v, Token) and v.type == "LBRACE":
            words = []
            j = i - 1
            while j >= 0 and isinstance(stack[j], Token) and stack[j].type not in (
                    "LBRACE", "RBRACE", "EQUAL") and len(words) < 3:
                words.insert(0, stack[j].value)
                j -= 1
            return clip(" ".join(words)) if words else None
    return None


def _syntax_error(e: UnexpectedInput, text: str, filename: str) -> SceneError:
    line, col = getattr(e, "line", 1) or 1, getattr(e, "column", 1) or 1
    if isinstance(e, UnexpectedCharacters):
        ch = text[e.pos_in_stream] if e.pos_in_stream < len(text) else ""
        if ch == '"':
            return _error(text, filename, line, col, "unterminated string")
        if text.startswith("/*", e.pos_in_stream):
            return _error(text, filename, line, col, "unterminated comment '/*'")
        habit = _pov_character(text, e.pos_in_stream)
        if habit:
            return _error(text, filename, line, col, habit)
        return _error(text, filename, line, col, f"unexpected character {ch!r}")
    if isinstance(e, UnexpectedEOF):
        return _error(text, filename, line, col, "unexpected end of file")
    assert isinstance(e, UnexpectedToken)
    token, expected = e.token, _expected(e)
    if token.type == "$END":
        opened = _last_open_brace(e.state)
        where = text.count("\n") + 1, len(text.rsplit("\n", 1)[-1]) + 1
        if opened is not None:
            return _error(text, filename, where[0], where[1],
                          f"unexpected end of file: '{{' at line {opened.line}, column "
                          f"{opened.column} is never closed")
        return _error(text, filename, where[0], where[1],
                      f"unexpected end of file; expected {_expected_list(expected)}")
    # An unterminated /* comment lexes as '/' '*'.
    start = token.start_pos if token.start_pos is not None else 0
    if token.type == "SLASH" and text.startswith("/*", start):
        return _error(text, filename, token.line, token.column, "unterminated comment '/*'")
    if token.type == "STAR" and start > 0 and text[start - 1] == "/":
        return _error(text, filename, token.line, token.column - 1,
                      "unterminated comment '/*'")
    keywords = _keywords(expected)
    context = _context(e.state)
    previous = _previous_token(e.state)
    habit = _pov_habit(token, previous, context, expected)
    if habit:
        return _error(text, filename, token.line, token.column, habit)
    token = _as_keyword(token)
    if token.type == "NAME" and keywords and not expected & {"NAME"}:
        what = f"unknown parameter {quote(token.value)} in {context}" if context else \
            f"unknown statement {quote(token.value)}"
        return _error(text, filename, token.line, token.column,
                      what + _did_you_mean(token.value, keywords, context))
    if token.type == "RBRACE" and context is None:
        return _error(text, filename, token.line, token.column, "unmatched '}'")
    got = quote(token.value)
    if keywords and context and token.type in ("LESSTHAN", "NUMBER", "MINUS"):
        return _error(text, filename, token.line, token.column,
                      f"unexpected value {got} in {context}: parameters are named; expected "
                      + _expected_list(expected))
    if context is None and previous is not None and keywords:
        return _error(text, filename, token.line, token.column,
                      f"unexpected {got} after {quote(previous.value)}; expected "
                      + _expected_list(expected))
    if context is None and keywords:
        return _error(text, filename, token.line, token.column,
                      f"unexpected {got} at the top level; expected a statement: "
                      + ", ".join(keywords))
    where = f" in {context}" if context else ""
    return _error(text, filename, token.line, token.column,
                  f"unexpected {got}{where}; expected {_expected_list(expected)}")


def _as_keyword(token: Token) -> Token:
    """A NAME token that is a keyword somewhere in the language, as that keyword, so that
    'interior' at the top level reads as a misplaced keyword, not an unknown word."""
    if token.type != "NAME":
        return token
    try:
        found = list(_lark().lex(token.value))
    except UnexpectedInput:
        return token
    if len(found) == 1 and found[0].type != "NAME" and found[0].value == token.value:
        return Token.new_borrow_pos(found[0].type, token.value, token)
    return token


# ------------------------------------------------------------------ POV-Ray's habits
# What a POV-Ray user writes first, and what whitted writes instead: each is a targeted
# error at the word, showing the form to write.
_POV_WORDS = {
    "light_source": "POV-Ray's 'light_source' is 'light KIND { ... }' in whitted, KIND being "
                    "point, spot, parallel or area: for example "
                    "'light point { location <0, 5, -5> color rgb 1 }'",
    "texture": "whitted has no 'texture': write its pigment and finish in the object itself "
               "('pigment ... finish { ... }') or as 'material { pigment ... finish { ... } }'",
    "filter": "'filter' is part of a colour in whitted: write 'rgbf <r, g, b, f>', for "
              "example 'pigment rgbf <1, 1, 1, 0.5>'",
    "transmit": "'transmit' is part of a colour in whitted: write 'rgbt <r, g, b, t>', for "
                "example 'pigment rgbt <1, 1, 1, 0.5>'",
    "linear_sweep": "whitted's prism is POV-Ray's linear_sweep linear_spline, which it needs "
                    "no word for: 'prism { height1 0 height2 1 points { <x, z>, ... } }' "
                    "(conic_sweep for the conic one)",
    "linear_spline": "whitted's prism is POV-Ray's linear_sweep linear_spline, which it needs "
                     "no word for: 'prism { height1 0 height2 1 points { <x, z>, ... } }' "
                     "(conic_sweep for the conic one)",
    **{w: f"whitted's prism has straight edges only (POV-Ray's linear_spline): "
          f"'{w}' is not supported; give the outline as points" for w in
       ("quadratic_spline", "cubic_spline", "bezier_spline")},
    "global_settings": "POV-Ray's 'global_settings' is 'settings { ... }' in whitted "
                       "(max_trace_level, adc_bailout, ambient_light; also image, antialias "
                       "and background)",
}
_POV_TOP_LEVEL_WORDS = {
    "background": "whitted sets the background in settings: "
                  "'settings { background rgb <r, g, b> }'",
}
_POV_PATTERNS = {
    "checker": "whitted writes a checker's two pigments in braces: "
               "'checker { rgb 1, rgb 0 }' or 'checker { color Red, color Blue }'",
    "gradient": "whitted writes a gradient's direction and map in braces: "
                "'gradient { direction y color_map { [0 rgb 0] [1 rgb 1] } }'",
}


def _pov_habit(token: Token, previous, context, expected) -> str | None:
    """The message for a POV-Ray habit at `token`, if it is one."""
    word = token.value if token.type == "NAME" or token.value.isidentifier() else None
    if word in _POV_WORDS:
        return _POV_WORDS[word]
    if context is None and word in _POV_TOP_LEVEL_WORDS:
        return _POV_TOP_LEVEL_WORDS[word]
    if token.type == "LBRACE" and previous is not None and previous.type == "OBJECT":
        return ("POV-Ray's 'object { NAME ... }' is 'use NAME { ... }' in whitted; "
                "'object NAME = sphere { ... }' defines one")
    if (previous is not None and previous.type in ("CHECKER", "GRADIENT")
            and token.type != "LBRACE" and "LBRACE" in expected):
        return _POV_PATTERNS[previous.value]
    return None


def _pov_character(text: str, at: int) -> str | None:
    """The message for a POV-Ray directive (`#declare`, `#include`, ...) or a `;` at `at`."""
    if text[at] == ";":
        return "whitted uses no ';': remove it"
    if text[at] != "#":
        return None
    m = _DIRECTIVE.match(text, at)
    if m is None:
        return None
    directive, arg, equals, value = m.groups()
    if directive in ("declare", "local"):
        name = clip(arg) if arg.isidentifier() else "NAME"
        if equals and value in _OBJECT_WORDS:
            form = f"'object {name} = {value} {{ ... }}'"
        elif equals and value in ("texture", "material", "pigment", "finish"):
            form = f"'material {name} {{ pigment ... finish {{ ... }} }}'"
        else:
            form = f"'let {name} = ...'"
        return (f"whitted has no '#{directive}': write {form}, with no ';' "
                "(names are defined once, before they are used)")
    if directive == "include":
        if arg.strip('"').lower() == "colors.inc":
            return ("POV-Ray's named colours (colors.inc) are built in: remove this line and "
                    "write 'pigment Red' or 'pigment { color Red }'")
        path = clip(arg) if arg.startswith('"') else '"file.scene"'
        return (f"write 'include {path}' without '#'; whitted includes .scene files, not "
                "POV-Ray's .inc files")
    if directive == "version":
        return "whitted has no '#version': remove this line"
    return (f"'#{clip(directive)}' is a POV-Ray directive; whitted has none: 'let' names a "
            "value and 'include' reads another .scene file")


# `#word arg = value`: the directive, its argument (a name, a path), and what follows '='.
_DIRECTIVE = re.compile(r"#[ \t]*([A-Za-z_]\w*)[ \t]*([^\s;=]*)[ \t]*(=?)[ \t]*([A-Za-z_]\w*)?")
_OBJECT_WORDS = frozenset("group union intersection difference merge".split()) | frozenset(
    SHAPE_PARAMS)


def _expected(e: UnexpectedToken) -> set[str]:
    """The terminals the parser would accept where it stopped. lark's own list is the state's
    lexer's terminals when the lexer stops first (lacking the keywords that lexer reads as
    NAMEs, see _WholeWords), and in a state that LALR shares between contexts (after a value
    in a pigment, in a checker, in an object) it is the union of them all; so each candidate
    from the table is kept only if the parser, reducing as it would, then shifts it."""
    state = e.state
    try:
        states = state.parse_conf.states
        stack = list(state.state_stack)
        candidates = [n for n in states[stack[-1]] if n.isupper()]
    except (AttributeError, KeyError, IndexError, TypeError):
        return set(e.expected)
    out = {n for n in candidates if n == "$END" or _shifts(states, stack, n)}
    if "COLOR" in out:  # 'colour' is its synonym: not listed twice
        out.discard("COLOUR")
    return out or set(e.expected)


def _shifts(states, stack, terminal: str) -> bool:
    """Whether the LALR tables, from the state stack `stack`, shift `terminal` after the
    reductions it calls for: the table alone, no values built."""
    stack = list(stack)
    for _ in range(10_000):  # each reduction pops; a bound all the same
        action = states[stack[-1]].get(terminal)
        if action is None:
            return False
        kind, arg = action
        if kind is Shift:
            return True
        size = len(arg.expansion)
        if size:
            del stack[-size:]
        goto = states[stack[-1]].get(arg.origin.name) if stack else None
        if goto is None:
            return False
        stack.append(goto[1])
    return False


def _did_you_mean(word: str, candidates, context) -> str:
    close = difflib.get_close_matches(word, candidates, n=1, cutoff=0.6)
    if close:
        return f"; did you mean '{close[0]}'?"
    if context:
        return "; expected one of: " + ", ".join(candidates)
    return ""


def _previous_token(state):
    stack = list(state.value_stack) if state is not None else []
    return stack[-1] if stack and isinstance(stack[-1], Token) else None


def _expected_list(expected) -> str:
    if expected and expected <= _EXPR_START and {"NUMBER", "LESSTHAN"} <= expected:
        return "a value"
    if {"NUMBER", "LESSTHAN"} <= expected:  # a value, or a word such as 'checker' or '{'
        return "a value or " + _expected_list(expected - _EXPR_START)
    names = set()
    for n in expected:
        names.update(_describe_terminal(n).split(" or "))
    names = sorted(names)
    if len(names) > 8:
        names = names[:8] + ["..."]
    return names[0] if len(names) == 1 else "one of: " + ", ".join(names)


def _last_open_brace(state):
    if state is None:
        return None
    depth = 0
    for v in reversed(list(state.value_stack)):
        if isinstance(v, Token):
            if v.type == "RBRACE":
                depth += 1
            elif v.type == "LBRACE":
                if depth == 0:
                    return v
                depth -= 1
    return None


# ------------------------------------------------------------------------ tree -> syntax
def _first(children):
    """What a rule starts with: its first token or node (both know their position)."""
    for c in children:
        if c is not None:
            return c
    return None


@lru_cache(maxsize=1)
def _punctuation() -> frozenset[str]:
    """Terminals written as literal strings in the grammar (keywords and punctuation)."""
    return frozenset(t.name for t in _lark().terminals if t.pattern.type == "str")


_PARAM_RULES = frozenset(
    ("settings_item antialias_item camera_item light_item gradient_item image_map_item "
     "finish_item reflection_item interior_item flag").split()) | frozenset(
    kind + "_item" for kind in SHAPE_PARAMS)


def _shape(f, data, children, meta):
    """Call a rule's method with its first token or node (for its position) and its
    children less keywords and punctuation; parameter rules keep their leading keyword."""
    punct = _PUNCT or _punctuation()
    if data in _PARAM_RULES and children:
        kept = [children[0]] + [c for c in children[1:]
                                if not (isinstance(c, Token) and c.type in punct)]
    else:
        kept = [c for c in children if not (isinstance(c, Token) and c.type in punct)]
    return f(_first(children), kept)


_PUNCT: frozenset[str] = frozenset()


@v_args(wrapper=_shape)
class _ToSyntax(lark.Transformer):
    """Shape lark's parse into lang.syntax nodes. Expressions stay unevaluated."""

    def __init__(self):
        super().__init__()
        self.filename = "<string>"

    def _pos(self, first) -> Pos:
        if isinstance(first, Token):
            return Pos(self.filename, first.line, first.column)
        return first.pos if first is not None else Pos(self.filename, 0, 0)

    # rules that only pass a child through
    def _through(self, meta, children):
        return children[0]

    atom = unary = pigment_arg = object = _through

    def _tpos(self, token: Token) -> Pos:
        return Pos(self.filename, token.line, token.column)

    # statements
    def start(self, meta, children):
        return list(children)

    def include(self, meta, children):
        return Stmt("include", self._pos(meta), (children[0].value[1:-1],))

    def let(self, meta, children):
        name, expr = children
        return Stmt("let", self._pos(meta), (name.value, expr), self._tpos(name))

    def material_def(self, meta, children):
        name, rest = children[0], children[1:]
        items = [c for c in rest if isinstance(c, Block)]
        base = next((c for c in rest if isinstance(c, Token)), None)
        body = Block("material", self._pos(meta), items,
                     name=base.value if base is not None else None,
                     name_pos=self._tpos(base) if base is not None else None)
        return Stmt("material_def", self._pos(meta), (name.value, body), self._tpos(name))

    def object_def(self, meta, children):
        name, obj = children
        return Stmt("object_def", self._pos(meta), (name.value, obj), self._tpos(name))

    # blocks
    def _block(kind):
        def build(self, meta, children):
            return Block(kind, self._pos(meta), [c for c in children if c is not None])
        return build

    settings = _block("settings")
    antialias_block = _block("antialias")
    camera = _block("camera")
    finish = _block("finish")
    interior = _block("interior")
    material_inline = _block("material")
    gradient = _block("gradient")
    image_map = _block("image_map")
    for _kind in SHAPE_PARAMS:  # each primitive's rule and its items' rule
        vars()[_kind] = _block(_kind)
    del _block, _kind

    def light(self, meta, children):
        kind, *items = children
        return Block("light", self._pos(meta), items, name=kind.value)

    def material_ref(self, meta, children):
        name, *items = children
        return Block("material_ref", self._pos(meta), [i for i in items if i is not None],
                     name=name.value, name_pos=self._tpos(name))

    def pigment(self, meta, children):
        return Block("pigment", self._pos(meta), [children[0]])

    def pigment_braced(self, meta, children):  # POV-Ray's `pigment { ... }`
        return Block("pigment", self._pos(meta), [children[0]], name="{")

    def solid_pigment(self, meta, children):
        return Block("solid", self._pos(meta), [children[0]])

    def checker(self, meta, children):
        body = children[0]
        return Block("checker", self._pos(meta), [c for c in body if isinstance(c, Param)],
                     args=[c for c in body if isinstance(c, Block)])

    def checker_body(self, meta, children):
        return list(children)

    def reflection_block(self, meta, children):
        return Block("reflection", self._pos(meta), [c for c in children if isinstance(c, Param)],
                     args=[c for c in children if isinstance(c, Expr)])

    def map_entry(self, meta, children):
        return Param("entry", self._pos(meta), list(children))

    def csg(self, meta, children):
        op, *items = children
        return Block(op.value, self._pos(meta), items)

    def use(self, meta, children):
        name, *items = children
        return Block("use", self._pos(meta), [i for i in items if i is not None],
                     name=name.value, name_pos=self._tpos(name))

    def transform(self, meta, children):
        op, expr = children
        return Param(op.value, self._tpos(op), [expr])

    # parameters: the first child is the keyword token
    def _param(self, meta, children):
        keyword, *args = children
        if not isinstance(keyword, Token):  # a transform inside a pattern block
            return keyword
        values = []
        for a in args:
            if a is None or (isinstance(a, Token) and a.type in ("COMMA", "LBRACE", "RBRACE")):
                continue
            if isinstance(a, Token):  # on/off, a method or interpolation word, a string
                values.append(Expr(_token_kind(a), self._tpos(a), _token_value(a)))
            else:
                values.append(a)
        name = "color" if keyword.value == "colour" else keyword.value  # a light's colour
        return Param(name, self._tpos(keyword), values)

    settings_item = antialias_item = camera_item = light_item = gradient_item = _param
    image_map_item = finish_item = reflection_item = interior_item = flag = _param
    for _kind in SHAPE_PARAMS:
        vars()[_kind + "_item"] = _param
    del _kind

    # expressions
    def number(self, meta, children):
        return Expr("number", self._tpos(children[0]), children[0].value)

    def vector(self, meta, children):
        return Expr("vector", self._pos(meta), _exprs(children))

    def color(self, meta, children):
        kw, value = children
        return Expr("color", self._tpos(kw), (kw.value, value))

    def color_word(self, meta, children):  # meta: the word `color` or `colour`
        return Expr("color_word", self._tpos(meta), (meta.value, children[0]))

    def component(self, meta, children):
        value, name = children
        return Expr("component", self._tpos(name), (value, name.value))

    def call(self, meta, children):
        name, *args = children
        return Expr("call", self._tpos(name), (name.value, _exprs(args)))

    def ref(self, meta, children):
        return Expr("ref", self._tpos(children[0]), children[0].value)

    def boolean(self, meta, children):
        return Expr("bool", self._tpos(children[0]), children[0].value in ("true", "on"))

    def _binary(op):
        def build(self, meta, children):
            return Expr(op, self._pos(meta), (children[0], children[1]))
        return build

    add, sub, mul, div = _binary("add"), _binary("sub"), _binary("mul"), _binary("div")
    del _binary

    def neg(self, meta, children):
        return Expr("neg", self._pos(meta), (children[0],))


_TO_SYNTAX = _ToSyntax()


def _exprs(children) -> tuple:
    return tuple(c for c in children if c is not None and not isinstance(c, Token))


def _token_kind(token: Token) -> str:
    if token.type == "BOOL":
        return "bool"
    if token.type == "STRING":
        return "string"
    return "word"


def _token_value(token: Token):
    if token.type == "BOOL":
        return token.value in ("true", "on")
    if token.type == "STRING":
        return token.value[1:-1]
    return token.value
