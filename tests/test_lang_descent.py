"""The recursive-descent fast path (lang/descent.py) reads exactly the language lark reads:
on every text it either builds the very tree lark builds (positions included) or gives up,
and it gives up only where lark reports an error, so that the error is lark's."""

import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from lang import descent
from lang._parser import MAX_NESTING, parse_syntax, tokens_of
from lang.errors import SceneError

ROOT = Path(__file__).parent.parent
SCENES = sorted(p for d in ("examples", "goldens", "tests", "docs")
                for p in (ROOT / d).rglob("*.scene"))


def lark_tree(text: str):
    """lark's tree, or "error"."""
    saved = descent.parse

    def give_up(*args):
        raise descent.Fallback

    descent.parse = give_up
    try:
        return parse_syntax(text, "t.scene")
    except SceneError:
        return "error"
    finally:
        descent.parse = saved


def descent_tree(text: str):
    try:
        return descent.parse(text, "t.scene", MAX_NESTING)
    except descent.Fallback:
        return None


def agree(text: str, must_read: bool = False) -> None:
    ours, theirs = descent_tree(text), lark_tree(text)
    if ours is None:
        assert theirs == "error" or not must_read, "lark reads what the fast path gave up on"
        return
    assert theirs != "error", "the fast path read a text lark rejects"
    assert ours == theirs


@pytest.mark.parametrize("path", SCENES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_scene_in_the_repository_reads_the_same(path):
    agree(path.read_text(encoding="utf-8"), must_read=True)


# Where a word is a keyword in one place and a name in another, and where LALR's shift
# decides: each line is read by both parsers and compared (valid or not).
TRICKY = [
    # vectors of names and words, and what follows a vector (read without the descent)
    "let R = 1\nlet lift = y\nsphere { center <0, R, -R> radius R translate <1, 2, 3> + lift }",
    "let a = <-x, on, -off>", "let a = <1, rgb, 2>", "let a = <a, color>", "let a = <1, -rgb 2>",
    "let a = <1, 2, 3> + lift * 2 - <1, 1, 1>.x", "let a = <1, 2, 3>.x + 1 * <a, b>.y / c",
    "let a = <a, b>.y * c + d", "let a = <a(1), b>", "let a = <a.x, b>", "let a = <1, 2> 3",
    "let a = <pi, x, radius>", "let a = <1, 2, 3> . x", "let a = <--1, 2>", "let a = <-, 1>",
    "let radius = 1\nsphere { radius radius }",
    "let scale = 2\nsphere { radius scale scale scale }",
    "sphere { radius r (2) }",
    "settings { image 2 (3) }",
    "settings { image a (3) }",
    "settings { image 320 -240 }",
    "settings { image 320 - 240 100 }",
    "settings { image w .5 }",
    "settings { image 1.x }",
    "settings { image 1.5.x 2 }",
    "settings { image V.on 1e5 }",
    "settings { image 2ex 3 }",
    "settings { image 1.e5 2E-3 }",
    "light area { samples 4 jitter }",
    "light area { samples 4 4 jitter on shadowless off colour color rgb 1 }",
    "light points { }",
    "camera { perspective orthographic angle -+-40 }",
    "sphere { material { finish { metallic phong 1 } } }",
    "sphere { material { finish { metallic color x } } }",
    "sphere { material { finish { metallic -1 } } }",
    "sphere { material { finish { metallic } } }",
    "sphere { finish { reflection { 0, 1 fresnel falloff 2 } conserve_energy } }",
    "sphere { finish { reflection { 0 fresnel on } } }",
    "sphere { pigment checker { rgb 1, pigment checker { rgb 0, rgb 1 } scale 2 } }",
    "sphere { pigment checker { scale 2 } }",
    "sphere { pigment checker { checker, rgb 1 } }",
    "sphere { pigment checker { pigment { rgb 1 }, rgb 1 } }",
    "sphere { pigment { checker { } } }",
    "sphere { pigment { color Red } }",
    "sphere { pigment color colour rgb <1, 0, 0>.x }",
    "sphere { pigment (rgb V).red * 2 / 3 - -1 + +1 }",
    "sphere { pigment gradient { direction y color_map { [0 rgb 0] [0.5 -1] [1 rgb 1] } } }",
    'sphere { pigment image_map { file "a.png" interpolate bilinear once translate x } }',
    'sphere { pigment image_map { file "a.png" once on interpolate nearest } }',
    "sphere { pigment image_map { interpolate cubic } }",
    "settings { antialias { method adaptive threshold 0.1 depth 3 samples 2 } }",
    "settings { antialias { method gridx } }",
    "settings { antialias 3 }",
    "object a = union { sphere { } use b { translate x inverse no_shadow on } }\nuse a",
    "object a = use b",
    "material m = n { pigment rgb 1 finish { } interior { ior 1.5 } }",
    "material m { }\nsphere { material m { pigment rgb 1 } material m material { } }",
    "mesh { vertices { <0, 0, 0>, <1, 0, 0>, <0, 1, 0> } faces { <0, 1, 2> } normals { } }",
    "mesh { vertices { <0, 0, 0>, } }",
    'mesh { file "bunny.obj" flat }',
    "triangle { corners <0,0,0>, <1,0,0>, <0,1,0> }",
    "smooth_triangle { corners a, b, c normals a, b, c }",
    "sphere { center <1> }",
    "sphere { center <1, 2 3> }",
    "sphere { center f(1, 2) radius g() }",
    "include \"a.scene\" include 'b'",
    "let x = 1 let y = x.x.y",
    "let on = 1",
    "sphere { }}",
    "sphere { // comment }\n}",
    "sphere { /* comment } */ }",
    "sphere { /* unterminated }",
    "sphere { radius 1 ; }",
    "#declare a = 1",
    "sphere\t{\r\n radius\f1 }",
    "sphere { radius 1\v}",
    "group { } union { } intersection { } difference { } merge { }",
    "group { settings { } }",
    "cylinder { open open on radius 1 }",
]


@pytest.mark.parametrize("text", TRICKY)
def test_tricky_texts_read_the_same(text):
    agree(text)


def test_a_generated_scene_of_every_kind_reads_the_same():
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        from bench_parse import generate
    finally:
        sys.path.remove(str(ROOT / "bench"))
    agree(generate(3000), must_read=True)


def test_fuzzed_scenes_read_the_same():
    """Scenes from the fuzzer's grammar and mutation generators (bench/fuzz.py): most are
    valid, the rest wrong in many ways."""
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        import fuzz
    finally:
        sys.path.remove(str(ROOT / "bench"))
    read = 0
    for i in range(400):
        _, data = fuzz.make_input(0, i)
        try:
            text = data.decode("utf-8").removeprefix("\ufeff")
        except UnicodeDecodeError:
            continue
        agree(text)
        read += descent_tree(text) is not None
    assert read > 50  # the generators make valid scenes: the fast path was exercised


def test_nesting_past_the_limit_is_lark_s_error():
    deep = "union { " * (MAX_NESTING + 1) + "}" * (MAX_NESTING + 1)
    assert descent_tree(deep) is None
    ok = "union { " * MAX_NESTING + "}" * MAX_NESTING
    agree(ok, must_read=True)
    vector = "let a = " + "(" * (MAX_NESTING + 1) + "1" + ")" * (MAX_NESTING + 1)
    assert descent_tree(vector) is None and lark_tree(vector) == "error"


SAMPLE = "\n".join(p.read_text() for p in SCENES[:20])
TOKENS = sorted(set(tokens_of(SAMPLE))) + ["{", "}", "(", ")", "<", ">", "[", "]", ",", "=",
                                           "1", "x", "on", "rgb", "color", "-", "+", "."]


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from(TOKENS), max_size=40))
def test_token_soup_reads_the_same(tokens):
    agree(" ".join(tokens))


def test_the_fast_path_knows_every_keyword_of_the_grammar():
    from lang._parser import _lark
    words = {t.pattern.value for t in _lark().terminals
             if t.pattern.type == "str" and t.pattern.value.isidentifier()}
    assert words <= descent.KEYWORDS


# The main file is built as it streams from the fast path; where the stream stops the file is
# parsed whole and built again, so what a person sees is what a whole parse gives.
def _whole(text: str):
    from lang.build import _Builder
    try:
        return _Builder("t.scene").build(text)
    except SceneError as e:
        return str(e)


def _streamed(text: str):
    from lang.build import build_scene
    try:
        return build_scene(text, "t.scene")
    except SceneError as e:
        return str(e)


@pytest.mark.parametrize("path", [p for p in SCENES if "examples" in p.parts][:8],
                         ids=lambda p: p.name)
def test_a_streamed_build_gives_the_whole_parse_s_scene(path):
    from lang.build import _Builder, build_scene
    text = path.read_text(encoding="utf-8")
    assert build_scene(text, str(path)) == _Builder(str(path)).build(text)


def test_only_the_syntax_error_is_reported_after_errors_of_meaning():
    from lang.build import MAX_ERRORS
    sphere = "sphere { center <0, 0, 0> radius nope }\n"
    for count in (1, MAX_ERRORS + 5):  # below the cap, and past it (the build stops early)
        text = sphere * count + "sphere { radius 1 ; }\n"
        out = _streamed(text)
        assert out == _whole(text)
        assert "';'" in out and "nope" not in out
    text = sphere * 3  # no syntax error: the errors of meaning, as before
    assert _streamed(text) == _whole(text) and "nope" in _streamed(text)
