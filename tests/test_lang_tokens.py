"""The numpy tokenizer (lang/tokens.py `_fast`) splits every text as the regular expression
does (`_regex`, the grammar's terminals), or leaves it to it."""

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from conftest import load_bench
from lang import tokens

ROOT = Path(__file__).parent.parent
SCENES = sorted(p for d in ("examples", "goldens", "tests", "docs", "bench")
                for p in (ROOT / d).rglob("*.scene"))


def split_alike(text: str) -> bool:
    """Whether _fast gives _regex's tokens; False where it gives up (None)."""
    fast, slow = tokens._fast(text), tokens._regex(text)
    if fast is None:
        return False
    assert None not in slow[0], "the fast split took a character no terminal matches"
    assert fast[0] == slow[0] and fast[1] == slow[1]
    assert list(fast[2]) == list(slow[2]) and fast[3] == slow[3]
    return True


@pytest.mark.parametrize("path", SCENES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_scene_in_the_repository_splits_alike(path):
    assert split_alike(path.read_text(encoding="utf-8"))


# Numbers and words that touch, exponents that run on through a sign, dots, comments and
# strings that hide what looks like other tokens.
EDGES = ["", " ", "\n\n", "1e-5", "1E+7.5", "1e-05abc", "5eabc", "5e3abc", "9e9e9", "1e-5e-3",
         "1e-5.3e-2.1", "1e+", "1e+x", "e-5", "sphere-5", "ae-5", "x.e-5", "a.be-3",
         "1.2.3", "1..2", "..5", "2.", ".5", ".5e3", "1.e5", ". .", ".", "v.x", "x.5e-3",
         "_a1.2", "1.5.x", "<1,-2.5e-3,.7>", "/* a \" b */ x", "// c\n1", "//", "/**/",
         '"a//b" / 2', '"" ""', "/*unterminated", "a/b", "a / * b", "3 /* */ 4 // z",
         "x\"y\"", "rgb<1,2,3>.x*2", "sphere{center<0,0,0>radius 1}",
         "union { union { (((1))) } }", "<<<", "}}} {"]
EDGES += ["// caf\u00e9 \u00a9 2026\nsphere { center 0 radius 1 }", '/* \u00e9 */ "\u00e9\u4e2d" 1',
          "include \"mod\u00e8le.scene\" // \U0001F600\n<1, 2e-3>"]
GIVES_UP = ['a "b', '"', "a\vb", "x # y", "caf\u00e9", "\u00e9 // not ascii", "a\0b", "@",
            "a\u00a0b", "1 \ud800 2"]


@pytest.mark.parametrize("text", EDGES)
def test_edge_texts_split_alike(text):
    assert split_alike(text)


@pytest.mark.parametrize("text", GIVES_UP)
def test_texts_the_fast_split_leaves_to_the_regular_expression(text):
    assert not split_alike(text)


def test_an_unknown_character_inside_a_comment_or_string_is_no_reason_to_give_up():
    assert split_alike("// sizes: 1 @ 2\n/* # */ include \"a:b\" 1")


@settings(max_examples=500, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(alphabet="0123456789eE.+-/*\"xa_ {}<>\n,#\t", max_size=30))
def test_character_soup_splits_alike(text):
    split_alike(text)


def test_fuzzed_inputs_split_alike():
    fuzz = load_bench("fuzz")
    fast = 0
    for i in range(300):
        _, data = fuzz.make_input(1, i)
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            continue
        fast += split_alike(text)
    assert fast > 50  # (most fuzzed scenes are ASCII: the fast split was exercised)


def test_values_are_split_at_once_unless_two_touch(monkeypatch):
    """Words and numbers set apart are split from the blanked text at once (`_split_values`);
    where two touch (`2x`, the pieces of a run), or the text is not ASCII, they are cut out
    one by one. Both ways give the regular expression's tokens."""
    used = []
    real = tokens._split_values
    monkeypatch.setattr(tokens, "_split_values",
                        lambda *a: used.append(real(*a) is not None) or real(*a))
    for text in ('sphere { center <1.5, 0, -2e-3> radius .25 } // x\n"a b" v.x',
                 "2x + 1e-5e", "// é\n<1, 2>"):
        assert split_alike(text)
    assert used == [True, False, False]


def test_one_exponent_among_many_objects_splits_alike():
    """A number with an exponent is read piece by piece; the rest of a large text is not
    marked character by character for it (it cost 1.3 s in 100,000 objects)."""
    lines = [f"sphere {{ center <{i}, 0, 1> radius 0.5 }}" for i in range(3000)]
    lines[1500] = "sphere { center <1.668e-05, 0, 1> radius 0.5 }"
    assert split_alike("\n".join(lines))
