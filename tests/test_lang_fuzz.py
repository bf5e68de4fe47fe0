"""Hypothesis: nothing but SceneError ever comes out of the parser, and nothing hangs."""

from pathlib import Path

from hypothesis import HealthCheck, given, settings, strategies as st

import lang
from lang import SceneError
from lang._parser import tokens_of

ROOT = Path(__file__).parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.scene")) + sorted((ROOT / "goldens").glob("*.scene"))
SAMPLE = "\n".join(p.read_text() for p in EXAMPLES) or (
    "sphere { center <0, 1, 0> radius 1 material { pigment rgb 1 } }")
TOKENS = sorted(set(tokens_of(SAMPLE))) + ["{", "}", "(", ")", "<", ">", "[", "]", ",", "=",
                                           '"', "/*", "*/", "//", "\n", "1e999", "-", "let"]

# A parse of a few hundred characters taking seconds would be a hang, not slowness.
FUZZ = settings(max_examples=150, deadline=5000,
                suppress_health_check=[HealthCheck.too_slow])


def parse_quietly(text: str) -> None:
    try:
        lang.parse_text(text, "fuzz.scene")
    except SceneError as e:
        assert e.diagnostics and all(d.message for d in e.diagnostics)
        str(e)


@FUZZ
@given(st.binary(max_size=400))
def test_random_bytes(data):
    parse_quietly(data.decode("utf-8", errors="replace"))


@FUZZ
@given(st.lists(st.sampled_from(TOKENS), max_size=80))
def test_token_soup(tokens):
    parse_quietly(" ".join(tokens))


@FUZZ
@given(st.integers(0, max(len(SAMPLE) - 1, 0)), st.integers(0, 40), st.text(max_size=6))
def test_mutated_examples(start, length, insert):
    parse_quietly(SAMPLE[:start] + insert + SAMPLE[start + length:])


def test_ten_thousand_nested_braces_and_parentheses():
    well_formed = ["let a = " + "(" * 10000 + "1" + ")" * 10000,
                   "union { " * 10000 + "}" * 10000,
                   "let a = " + "<" * 10000 + "1, 2" + ">, 3" * 10000]
    for text in well_formed:
        try:
            lang.parse_text(text, "deep.scene")
        except SceneError as e:
            assert e.first.message == "nesting deeper than 100 levels"
        else:
            raise AssertionError("deep nesting was accepted")
    for text in ("sphere " + "{" * 10000, "{" * 10000, "(" * 10000):
        try:
            lang.parse_text(text, "deep.scene")
        except SceneError:
            pass
        else:
            raise AssertionError("unbalanced input was accepted")
