"""The scene text split into tokens for lang.descent: (kinds, values, starts).

A token's kind is "n" (a number), "w" (a word), "s" (a string) or the punctuation itself
("{", "<", ".", "/", ...); None for a character the language does not have (the fast
parser then leaves the file to lark). Comments are dropped. `starts` holds each token's
offset in the text.

One regular expression (`_TOKEN`, the grammar's terminals in the order lark's lexer tries
them) defines the split. Python's `re` costs about 0.45 microseconds a token, over a second
for a file of 100,000 spheres, so the text is split with numpy instead (`_fast`): the
characters (one code point a slot) are classed at once, and runs of word and number
characters that are a word or a plain number are tokens as they stand. The rest (exponents,
`v.x`, `1.2.3`) and the comments and strings go through the regular expression, piece by
piece. Both give the same tokens (tests/test_lang_tokens.py compares them).
"""

from __future__ import annotations

import re
from array import array
from itertools import accumulate, repeat
from operator import add, itemgetter, sub

import numpy as np

# The grammar's terminals, in the order lark's lexer tries them (comments before '/', a
# number before '.'), each after the whitespace before it; the last alternative is a
# character no terminal matches. One findall splits the whole text (in C: a loop over
# matches in Python cost more than the parsing).
_TOKEN = re.compile(r"""([ \t\f\r\n]*)(
    //[^\n]*|/\*[\s\S]*?\*/
  | (?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?
  | [A-Za-z_][A-Za-z0-9_]*
  | "[^"\n]*"
  | [{}<>()\[\],=+\-*/.]
  | \Z
  | [\s\S]
)""", re.X)
# A token's kind from its first character: n number, w word, s string, or the punctuation
# itself; '.', '/' and '"' need more (a number, a comment, a string or a lone quote).
_KIND = {**{c: "n" for c in "0123456789"},
         **{c: "w" for c in "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_"},
         **{c: c for c in "{}<>()[],=+-*"}}


_BRACES = {"{": 1, "}": -1}
_BRACKETS = {"(": 1, "<": 1, "[": 1, ")": -1, ">": -1, "]": -1}


def tokens(text: str) -> tuple[list, list[str], array, int]:
    """(kinds, values, starts, depth) of the text's tokens, comments left out; depth is the
    deepest nesting of braces, or of brackets (`(`, `<` and `[`)."""
    fast = _fast(text)
    return fast if fast is not None else _regex(text)


def _regex(text: str):
    pieces = _TOKEN.findall(text)
    while pieces and not pieces[-1][1]:
        pieces.pop()  # the end of the text
    spaces, values = (list(x) for x in zip(*pieces)) if pieces else ([], [])
    del pieces
    ends = list(accumulate(map(add, map(len, spaces), map(len, values))))
    del spaces
    kinds = list(map(_KIND.get, map(itemgetter(0), values)))
    comments = False
    for i, kind in enumerate(kinds):
        if kind is None:
            v = values[i]
            if v[0] == ".":
                kinds[i] = "n" if len(v) > 1 else "."
            elif v[0] == '"' and len(v) > 1:
                kinds[i] = "s"
            elif v[0] == "/":
                comments |= len(v) > 1
                kinds[i] = "comment" if len(v) > 1 else "/"
            else:
                break  # a character the language does not have (its kind stays None)
    if comments:
        keep = [i for i, kind in enumerate(kinds) if kind != "comment"]
        kinds, values, ends = ([x[i] for i in keep] for x in (kinds, values, ends))
    depth = max(max(accumulate(map(d.get, kinds, repeat(0))), default=0)
                for d in (_BRACES, _BRACKETS))
    return kinds, values, array("q", map(sub, ends, map(len, values))), depth


# ---------------------------------------------------------------------------------- numpy
# Character classes (anything not listed, a vertical tab say, is _OTHER: _TOKEN's last
# alternative, a character no terminal matches).
_OTHER, _SPACE, _LETTER, _DIGIT, _DOT, _PUNCT, _SLASH, _QUOTE = range(8)
_CLASS = np.zeros(256, np.uint8)
for _chars, _cls in ((" \t\f\r\n", _SPACE), ("0123456789", _DIGIT), (".", _DOT),
                     ("{}<>()[],=+-*", _PUNCT), ("/", _SLASH), ('"', _QUOTE),
                     ("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_", _LETTER)):
    _CLASS[np.frombuffer(_chars.encode(), np.uint8)] = _cls
# Token codes: a punctuation character's own byte; these for the rest.
_C_WORD, _C_NUMBER, _C_STRING = 1, 2, 3
_KIND_OF_CODE = [None] * 256
_KIND_OF_CODE[_C_WORD], _KIND_OF_CODE[_C_NUMBER], _KIND_OF_CODE[_C_STRING] = "w", "n", "s"
for _c in "{}<>()[],=+-*/.":
    _KIND_OF_CODE[ord(_c)] = _c
# How a token's code changes the nesting of braces, and of brackets.
_STEPS = [np.zeros(256, np.int8) for _ in range(2)]
for _steps, _depth in zip(_STEPS, (_BRACES, _BRACKETS)):
    for _c, _step in _depth.items():
        _steps[ord(_c)] = _step
# What `_TOKEN` may split a run of word and number characters into (no spaces inside).
_PIECE = re.compile(r"(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[A-Za-z_][A-Za-z0-9_]*|[+\-.]")
_PIECE_TOKENS = 1 << 16  # tokens made into lists at a time
# Comments and strings, found left to right as the tokens would find them: neither can
# start inside a number or a word, and each hides whatever it holds.
_SPAN = re.compile(r'//[^\n]*|/\*[\s\S]*?\*/|"[^"\n]*"')


def _code_points(text: str) -> np.ndarray | None:
    """The text's code points, one a slot, so that offsets are the text's (uint8 where it is
    ASCII); None for a lone surrogate (not from a file: those are UTF-8)."""
    if text.isascii():
        return np.frombuffer(text.encode("ascii"), np.uint8)
    try:
        return np.frombuffer(text.encode("utf-32-le"), np.uint32)
    except UnicodeEncodeError:
        return None


def positions(text: str, starts: array) -> tuple[array, array]:
    """The line and column (from 1) of each offset in `starts` and of the end of the text,
    at once: 32-bit arrays, not lists, whose int objects would cost 28 bytes a token more."""
    chars = _code_points(text)
    line_end = np.flatnonzero(chars == 10) if chars is not None else \
        np.array([k for k, c in enumerate(text) if c == "\n"], np.int64)
    at = np.append(np.frombuffer(starts, np.int64), len(text))
    line = np.searchsorted(line_end, at, side="left")  # newlines before each offset
    col = at - np.concatenate(([-1], line_end))[line]
    return (array("i", (line + 1).astype(np.int32).tobytes()),
            array("i", col.astype(np.int32).tobytes()))


def _piece_code(piece: str) -> int:
    """The token code of one of _PIECE's matches."""
    if piece[0] in "0123456789" or (piece[0] == "." and len(piece) > 1):
        return _C_NUMBER
    return ord(piece) if piece in "+-." else _C_WORD


def _within(at: np.ndarray, a: list, b: list) -> np.ndarray:
    """Which offsets `at` lie in one of the spans [a[i], b[i]) (sorted, not overlapping)."""
    a, b = np.array(a, np.int64), np.array(b, np.int64)
    i = np.searchsorted(a, at, side="right") - 1
    return (i >= 0) & (at < b[np.maximum(i, 0)])


def _fast(text: str):
    """tokens() with numpy, or None where the regular expression must decide (a text that
    holds a character no terminal matches, outside its comments and strings: a character
    past ASCII is one)."""
    chars = _code_points(text)
    if chars is None:
        return None
    # (anything past ASCII is _OTHER)
    cls = _CLASS[chars] if chars.dtype == np.uint8 else \
        np.where(chars < 128, _CLASS[np.minimum(chars, 127)], _OTHER).astype(np.uint8)
    n = len(cls)
    extra_s, extra_e, extra_c = [], [], []  # tokens found piece by piece
    if "/" in text or '"' in text:
        for m in _SPAN.finditer(text):
            a, b = m.span()
            cls[a:b] = _SPACE  # hidden: a comment is dropped, a string is one token
            if text[a] == '"':
                extra_s.append(a), extra_e.append(b), extra_c.append(_C_STRING)
        if (cls == _QUOTE).any():
            return None  # a lone quote: _TOKEN's last alternative
        cls[cls == _SLASH] = _PUNCT  # a '/' that starts no comment divides
    if not cls.all():
        return None  # a character no terminal matches
    # Runs of letters, digits and dots: a word, a plain number or a lone '.' as they stand.
    run = (cls >= _LETTER) & (cls <= _DOT)
    edge = np.diff(run.view(np.int8), prepend=np.int8(0), append=np.int8(0))
    rs, re_ = np.flatnonzero(edge == 1), np.flatnonzero(edge == -1)
    # (Dots and letters lie in runs only: a sum from one run's start to the next is its own.)
    n_dots = np.add.reduceat((cls == _DOT).view(np.uint8), rs, dtype=np.int32) if len(rs) \
        else rs
    n_letters = np.add.reduceat((cls == _LETTER).view(np.uint8), rs, dtype=np.int32) \
        if len(rs) else rs
    first = cls[rs]
    word = (first == _LETTER) & (n_dots == 0)
    lone_dot = (re_ - rs == 1) & (first == _DOT)
    number = (n_letters == 0) & (n_dots <= 1) & ~lone_dot
    codes = np.where(word, _C_WORD, np.where(number, _C_NUMBER, ord(".")))
    simple = word | number | lone_dot
    punct = np.flatnonzero(cls == _PUNCT)
    if not simple.all():
        # The rest, piece by piece: where one ends in an exponent's 'e' before a sign and a
        # digit, the number goes on through them, so the piece does too.
        # (A scene's few such pieces are looked up, not the text marked character by
        # character: one exponent in 100,000 objects cost 1.3 s that way.)
        piece_a, piece_b = [], []  # the pieces' spans, in order, not overlapping
        end = 0
        for a, b in zip(rs[~simple].tolist(), re_[~simple].tolist()):
            if a < end:
                continue  # already inside the piece before
            while (text[b - 1] in "eE" and b + 1 < n and text[b] in "+-"
                   and text[b + 1] in "0123456789"):
                b = int(re_[np.searchsorted(rs, b + 1)])  # (a digit starts a run there)
            p = a
            while p < b:
                q = _PIECE.match(text, p).end()
                extra_s.append(p), extra_e.append(q)
                extra_c.append(_piece_code(text[p:q]))
                p = q
            if p != b:
                return None  # (cannot happen: the regular expression decides)
            piece_a.append(a), piece_b.append(b)
            end = b
        keep = simple & ~_within(rs, piece_a, piece_b)
        rs, re_, codes = rs[keep], re_[keep], codes[keep]
        punct = punct[~_within(punct, piece_a, piece_b)]
    starts = np.concatenate((rs, punct, np.array(extra_s, np.int64)))
    order = np.argsort(starts, kind="stable")
    starts = starts[order]
    ends = np.concatenate((re_, punct + 1, np.array(extra_e, np.int64)))[order]
    kinds = np.concatenate((codes, chars[punct],
                            np.array(extra_c, np.int64)))[order].astype(np.uint8)
    del order, rs, re_, punct, codes
    depth = max(int(np.cumsum(steps[kinds], dtype=np.int64).max(initial=0))
                for steps in _STEPS)
    split = _split_values(text, chars, kinds, starts, ends)
    if split is not None:
        return (*split, array("q", starts.tobytes()), depth)
    # The lists in pieces (whole, their Python ints would cost 200 MB for 100,000 spheres at
    # the peak). A punctuation token's value is its kind; words, numbers and strings are cut
    # out, each word once (a scene repeats its few words: 33 MB less there).
    kinds_list, values, words = [], [], {}
    for at in range(0, len(kinds), _PIECE_TOKENS):
        k = kinds[at:at + _PIECE_TOKENS]
        s, e = starts[at:at + _PIECE_TOKENS], ends[at:at + _PIECE_TOKENS]
        kinds_piece = list(map(_KIND_OF_CODE.__getitem__, k.tolist()))
        v = np.array(kinds_piece, dtype=object)
        cut = np.flatnonzero(k == _C_WORD)
        cut_words = list(map(text.__getitem__, map(slice, s[cut].tolist(), e[cut].tolist())))
        v[cut] = list(map(words.setdefault, cut_words, cut_words))
        cut = np.flatnonzero((k == _C_NUMBER) | (k == _C_STRING))
        v[cut] = list(map(text.__getitem__, map(slice, s[cut].tolist(), e[cut].tolist())))
        kinds_list += kinds_piece
        values += v.tolist()
    return kinds_list, values, array("q", starts.tobytes()), depth


_KINDS = np.array(_KIND_OF_CODE, dtype=object)  # token code -> kind (a one-character str)


def _split_values(text, chars, kinds, starts, ends):
    """(kinds, values) as `_fast` makes them, for an ASCII text whose words and numbers are
    each set apart from the next one: the text with every other character blanked out is
    split by str.split, not sliced token by token (a third of the time), a piece of
    _PIECE_TOKENS tokens at a time (for the peak memory); None where two of them touch
    (`2x`: the pieces of a run) or the text is not ASCII."""
    if chars.dtype != np.uint8:
        return None
    is_cut = (kinds == _C_WORD) | (kinds == _C_NUMBER)
    cut = np.flatnonzero(is_cut)
    if len(cut) > 1 and np.any(ends[cut[:-1]] >= starts[cut[1:]]):
        return None
    kinds_list, values_list = [], []
    words = {}  # each word once (a scene repeats its few words: 33 MB less for 100,000 spheres)
    for at in range(0, len(kinds), _PIECE_TOKENS):
        k = kinds[at:at + _PIECE_TOKENS]
        s, e = starts[at:at + _PIECE_TOKENS], ends[at:at + _PIECE_TOKENS]
        values = _KINDS[k]
        kinds_list += values.tolist()
        cut = np.flatnonzero(is_cut[at:at + _PIECE_TOKENS])
        if len(cut):
            lo = int(s[cut[0]])
            edge = np.zeros(int(e[cut[-1]]) - lo + 1, np.int8)
            edge[s[cut] - lo] = 1
            edge[e[cut] - lo] -= 1
            kept = np.where(np.cumsum(edge[:-1], dtype=np.int8) > 0,
                            chars[lo:lo + len(edge) - 1], np.uint8(32))
            parts = np.array(kept.tobytes().decode("ascii").split(), dtype=object)
            if len(parts) != len(cut):
                return None  # (cannot happen: every such token is letters, digits and dots)
            is_word = k[cut] == _C_WORD
            ws = parts[is_word].tolist()
            parts[is_word] = list(map(words.setdefault, ws, ws))
            values[cut] = parts
        strings = np.flatnonzero(k == _C_STRING)
        if len(strings):  # (which may hold blanks: cut out one by one)
            values[strings] = [text[a:b] for a, b in zip(s[strings].tolist(),
                                                         e[strings].tolist())]
        values_list += values.tolist()
    return kinds_list, values_list
