"""What a POV-Ray user reaches for first: vector and colour components, named colours and
`color ...`, and the habits that get an error showing whitted's form instead."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

import lang
from lang import SceneError
from lang.colors import COLORS
from lang.ir import Color

COLORS_INC = Path("/usr/share/povray-3.7/include/colors.inc")


def scene(text):
    return lang.parse_text(text, "t.scene")


def error(text):
    """(line, col, message) of the one diagnostic that `text` gives."""
    with pytest.raises(SceneError) as info:
        scene(text)
    ds = info.value.diagnostics
    assert len(ds) == 1, [str(d) for d in ds]
    return ds[0].pos.line, ds[0].pos.col, ds[0].message


def whitted(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "lang.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=120, cwd=cwd)


def sphere_with(expr):
    """The radius and centre a sphere gets from expressions (a way to see a number)."""
    return scene(f"sphere {{ center <0, 0, 0> radius {expr} }}").objects[0].shape.radius


def pigment_of(text):
    return scene(text).objects[0].material.pigment.color


# ------------------------------------------------------------------ 1: components
def test_vector_components_of_names_and_bracketed_expressions():
    s = scene("let V = <1, 2, 3>\n"
              "sphere { center <V.z, V.y, V.x> radius (<1, 2, 3> * 2).y }")
    assert s.objects[0].shape.center == (3.0, 2.0, 1.0)
    assert s.objects[0].shape.radius == 4.0


def test_a_component_binds_tighter_than_any_operator():
    s = scene("let V = <2, 3, 4>\n"
              "sphere { center <-V.x, V.y * 2, 1 + V.z> radius 1 pigment rgb V.x / 4 }")
    assert s.objects[0].shape.center == (-2.0, 6.0, 5.0)
    assert s.objects[0].material.pigment.color == Color(0.5, 0.5, 0.5)


def test_colour_components_by_povrays_names():
    s = scene("let C = rgbft <0.1, 0.2, 0.3, 0.4, 0.5>\n"
              "sphere { center <C.red, C.green, C.blue> radius C.filter + C.transmit }")
    assert s.objects[0].shape.center == (0.1, 0.2, 0.3)
    assert s.objects[0].shape.radius == pytest.approx(0.9)


def test_x_y_z_name_a_colours_red_green_blue_as_in_povray():
    # POV-Ray 3.7 (parser_expressions.cpp, Parse_Num_Factor) picks a dot item by its index.
    s = scene("let C = rgb <0.25, 0.5, 0.75>\nsphere { center <C.x, C.y, C.z> radius 1 }")
    assert s.objects[0].shape.center == (0.25, 0.5, 0.75)


def test_components_of_a_colour_expression_and_a_named_colour():
    assert sphere_with("(rgb <1, 2, 3>).blue") == 3.0
    assert sphere_with("Coral.green") == 0.498039
    assert sphere_with("(color Red * 0.5).red") == 0.5


@pytest.mark.parametrize("source,line,col,message", [
    ("let V = <1, 2, 3>\nlet a = V.w",
     2, 11, "a vector has no component '.w'; its components are .x, .y, .z"),
    ("let a = 1\nlet b = a.x",
     2, 11, "'.x' takes a vector or a colour, got a number"),
    ("let a = <1, 2, 3>.red",
     1, 19, "a vector has no component '.red' (a colour's); its components are .x, .y, .z"),
    ("let a = <1, 2, 3>.X", 1, 19, "a vector has no component '.X'; did you mean '.x'?"),
    ("let a = <1, 2>.z", 1, 16, "'.z' needs 3 components, got a 2-vector"),
    ("let a = Red.gren", 1, 13, "a colour has no component '.gren'; did you mean '.green'?"),
    ("let a = Red.r", 1, 13, "a colour has no component '.r'; did you mean '.red'?"),
    ("let a = Red.alpha", 1, 13, "a colour has no component '.alpha'; its components are "
     ".red, .green, .blue, .filter, .transmit (or .x, .y, .z)"),
    ("let a = on.x", 1, 12, "'.x' takes a vector or a colour, got a boolean"),
])
def test_component_errors(source, line, col, message):
    assert error(source) == (line, col, message)


# ------------------------------------------------------------------ 2: named colours
def _colors_inc(text):
    """Every colour colors.inc declares, evaluated as POV-Ray does (red/green/blue that are
    not given are 0), read independently of lang/colors.py."""
    text = text[:text.index("// Color manipulation macros")]
    out = {}
    for name, expr in re.findall(r"#declare\s+(\w+)\s*=\s*([^;]*);", text):
        if name == "Colors_Inc_Temp":
            continue
        expr = expr.strip()
        if m := re.fullmatch(r"rgb\s*<([^>]*)>", expr):
            c = tuple(float(v) for v in m.group(1).split(",")) + (0.0, 0.0)
        elif m := re.fullmatch(r"rgb\s+([\d.]+)", expr):
            c = (float(m.group(1)),) * 3 + (0.0, 0.0)
        elif m := re.fullmatch(r"rgbf\s+([\d.]+)", expr):
            c = (float(m.group(1)),) * 4 + (0.0,)
        elif m := re.fullmatch(r"(\w+)\s*\*\s*([\d.]+)", expr):
            c = tuple(v * float(m.group(2)) for v in out[m.group(1)])
        elif m := re.fullmatch(r"color\s+(\w+)", expr):
            c = out[m.group(1)]
        else:
            parts = dict(re.findall(r"(red|green|blue)\s+([\d.]+)", expr))
            assert expr.startswith("color") and parts, expr
            c = tuple(float(parts.get(k, 0)) for k in ("red", "green", "blue")) + (0.0, 0.0)
        out[name] = c
    return out


@pytest.mark.skipif(not COLORS_INC.exists(), reason="POV-Ray 3.7's colors.inc is not installed")
def test_the_table_is_every_colour_of_colors_inc_with_its_values():
    expected = _colors_inc(COLORS_INC.read_text())
    assert list(COLORS) == list(expected)
    for name, values in COLORS.items():
        assert Color(*values) == Color(*expected[name]), name


def test_named_colours_are_facts_of_colors_inc():
    assert len(COLORS) == 130
    assert Color(*COLORS["Red"]) == Color(1.0, 0.0, 0.0)
    assert Color(*COLORS["MidnightBlue"]) == Color(0.184314, 0.184314, 0.309804)
    assert Color(*COLORS["Clear"]) == Color(1.0, 1.0, 1.0, 1.0, 0.0)  # rgbf 1
    assert Color(*COLORS["Gray50"]) == Color(0.5, 0.5, 0.5)  # White*0.50
    assert COLORS["Mica"] == COLORS["Black"]  # color Black
    assert Color(*COLORS["MediumSlateBlue"]) == Color(0.498039, 0.0, 1.0)  # green not given
    assert all(isinstance(v, float) for values in COLORS.values() for v in values)


def test_a_named_colour_is_a_colour_where_a_colour_is_expected():
    assert pigment_of("sphere { center 0 radius 1 pigment MidnightBlue }") == \
        Color(0.184314, 0.184314, 0.309804)
    s = scene("settings { background Gray20 ambient_light White }\n"
              "light point { location <0, 5, 0> color Orange }\n"
              "sphere { center 0 radius 1 pigment Clear interior { fade_color Coral } }")
    assert s.settings.background == Color(0.2, 0.2, 0.2)
    assert s.settings.ambient_light == (1.0, 1.0, 1.0)
    assert s.lights[0].color == (1.0, 0.5, 0.0)
    assert s.objects[0].material.pigment.color == Color(1.0, 1.0, 1.0, 1.0, 0.0)
    assert s.objects[0].material.interior.fade_color == (1.0, 0.498039, 0.0)


def test_named_colours_in_expressions():
    assert pigment_of("let C = Red * 0.5 + Blue\nsphere { center 0 radius 1 pigment C }") == \
        Color(0.5, 0.0, 1.0)


def test_the_scenes_own_name_wins():
    assert pigment_of("let Red = rgb <0.5, 0, 0>\nsphere { center 0 radius 1 pigment Red }") \
        == Color(0.5, 0.0, 0.0)
    assert error("material Red { }\nsphere { center 0 radius 1 pigment Red }") == \
        (2, 36, "'Red' is a material, not a value")


def test_a_near_miss_of_a_named_colour_is_suggested():
    assert error("sphere { center 0 radius 1 pigment MidnightBlu }") == \
        (1, 36, "undefined name 'MidnightBlu'; did you mean 'MidnightBlue'?")
    assert error("sphere { center 0 radius 1 pigment red }") == \
        (1, 36, "undefined name 'red'; did you mean 'Red'?")


def test_the_scenes_own_names_are_suggested_first():
    assert error("let Rd = 1\nsphere { center 0 radius Rdd }") == \
        (2, 26, "undefined name 'Rdd'; did you mean 'Rd'?")


@pytest.mark.parametrize("pigment", [
    "pigment { color Red }", "pigment { colour Red }", "pigment { color rgb <1, 0, 0> }",
    "pigment { rgb <1, 0, 0> }", "pigment { Red }", "pigment { color <1, 0, 0> }",
])
def test_povrays_pigment_block_holding_one_colour(pigment):
    assert pigment_of(f"sphere {{ center 0 radius 1 {pigment} }}") == Color(1.0, 0.0, 0.0)


def test_color_is_an_optional_word_before_any_colour():
    s = scene("let C = color Red\n"
              "settings { background color rgb <0, 0, 0.5> }\n"
              "light point { location <0, 5, 0> color color White }\n"
              "light point { location <0, 5, 0> colour rgb 0.5 }\n"
              "sphere { center 0 radius 1 pigment C }\n"
              "box { corner1 0 corner2 1 pigment checker { color Red, colour Blue } }\n"
              "plane { normal y pigment gradient { direction y\n"
              "  color_map { [0 color Black] [1 colour rgb 1] } } }\n"
              "sphere { center 0 radius 1 pigment { color 0.5 } }")
    assert s.settings.background == Color(0.0, 0.0, 0.5)
    assert s.lights[0].color == (1.0, 1.0, 1.0)
    assert s.lights[1].color == (0.5, 0.5, 0.5)
    assert s.objects[0].material.pigment.color == Color(1.0, 0.0, 0.0)
    checker = s.objects[1].material.pigment
    assert (checker.even.color, checker.odd.color) == (Color(1, 0, 0), Color(0, 0, 1))
    assert s.objects[2].material.pigment.color_map[1][1] == Color(1.0, 1.0, 1.0)
    assert s.objects[3].material.pigment.color == Color(0.5, 0.5, 0.5)


def test_a_pigment_block_may_hold_a_pattern():
    p = scene("sphere { center 0 radius 1 pigment { checker { Red, White } } }")\
        .objects[0].material.pigment
    assert (p.even.color, p.odd.color) == (Color(1, 0, 0), Color(1, 1, 1))


def test_five_components_are_rgbft_where_a_colour_is_expected():
    assert pigment_of("sphere { center 0 radius 1 pigment <1, 0.5, 0, 0.25, 0.75> }") == \
        Color(1.0, 0.5, 0.0, 0.25, 0.75)
    assert pigment_of("sphere { center 0 radius 1 pigment { color <1, 1, 1, 0, 0.5> } }") == \
        Color(1.0, 1.0, 1.0, 0.0, 0.5)


def test_four_components_must_say_filter_or_transmit():
    assert error("sphere { center 0 radius 1 pigment <1, 1, 1, 0.5> }") == (
        1, 36, "'pigment' expects a colour, got a 4-vector: write 'rgbf <r, g, b, f>' for "
        "filter or 'rgbt <r, g, b, t>' for transmit")
    assert error("let C = color <1, 1, 1, 0.5>") == (
        1, 9, "'color' expects a colour, got a 4-vector: write 'rgbf <r, g, b, f>' for "
        "filter or 'rgbt <r, g, b, t>' for transmit")


def test_color_before_something_that_is_not_a_colour():
    assert error("let C = color on") == (1, 9, "'color' expects a colour, got a boolean")


@pytest.mark.parametrize("name", ["color", "colour", "rgb", "on"])
def test_expression_keywords_cannot_be_names(name):
    assert error(f"let {name} = 1") == (1, 5, f"'{name}' is a keyword and cannot be a name")


# ------------------------------------------------------------------ 3: habits
@pytest.mark.parametrize("source,line,col,message", [
    ("light_source { <0, 5, 0> color rgb 1 }", 1, 1,
     "POV-Ray's 'light_source' is 'light KIND { ... }' in whitted, KIND being point, spot, "
     "parallel or area: for example 'light point { location <0, 5, -5> color rgb 1 }'"),
    ("sphere { center 0 radius 1 finish { phong_sise 20 } }", 1, 37,
     "unknown parameter 'phong_sise' in finish; did you mean 'phong_size'?"),
    ("sphere { center 0 radius 1 finish { phong 1 phong_sise 20 } }", 1, 45,
     "unknown parameter 'phong_sise' in finish; did you mean 'phong_size'?"),
    ("sphere { center 0 radius 1 interior { iorr 1.5 } }", 1, 39,
     "unknown parameter 'iorr' in interior; did you mean 'ior'?"),
    ("sphere { center 0 radius 1 pigment rgb 1 filter 0.5 }", 1, 42,
     "'filter' is part of a colour in whitted: write 'rgbf <r, g, b, f>', for example "
     "'pigment rgbf <1, 1, 1, 0.5>'"),
    ("sphere { center 0 radius 1 pigment { color rgb 1 transmit 0.5 } }", 1, 50,
     "'transmit' is part of a colour in whitted: write 'rgbt <r, g, b, t>', for example "
     "'pigment rgbt <1, 1, 1, 0.5>'"),
    ("sphere { center 0 radius 1 pigment color Red }", 1, 36,
     "write the colour directly, without 'color': for example 'pigment Red', or in braces "
     "as POV-Ray does: 'pigment { color Red }'"),
    ("sphere { center 0 radius 1 pigment color rgb <1, 0, 0> }", 1, 36,
     "write the colour directly, without 'color': for example 'pigment rgb ...'"),
    ("sphere { center 0 radius 1 texture { pigment rgb 1 } }", 1, 28,
     "whitted has no 'texture': write its pigment and finish in the object itself "
     "('pigment ... finish { ... }') or as 'material { pigment ... finish { ... } }'"),
    ("#declare R = 1;", 1, 1,
     "whitted has no '#declare': write 'let R = ...', with no ';' (names are defined once, "
     "before they are used)"),
    ("#declare Ball = sphere { center 0 radius 1 }", 1, 1,
     "whitted has no '#declare': write 'object Ball = sphere { ... }', with no ';' (names "
     "are defined once, before they are used)"),
    ("#declare Glass = texture { pigment rgbf 1 }", 1, 1,
     "whitted has no '#declare': write 'material Glass { pigment ... finish { ... } }', with "
     "no ';' (names are defined once, before they are used)"),
    ('#include "colors.inc"', 1, 1,
     "POV-Ray's named colours (colors.inc) are built in: remove this line and write "
     "'pigment Red' or 'pigment { color Red }'"),
    ('#include "parts.scene"', 1, 1,
     "write 'include \"parts.scene\"' without '#'; whitted includes .scene files, not "
     "POV-Ray's .inc files"),
    ("#version 3.7;", 1, 1, "whitted has no '#version': remove this line"),
    ("let R = 1;", 1, 10, "whitted uses no ';': remove it"),
    ("sphere { center 0; radius 1 }", 1, 18, "whitted uses no ';': remove it"),
    ("global_settings { max_trace_level 5 }", 1, 1,
     "POV-Ray's 'global_settings' is 'settings { ... }' in whitted (max_trace_level, "
     "adc_bailout, ambient_light; also image, antialias and background)"),
    ("background { color rgb 1 }", 1, 1,
     "whitted sets the background in settings: 'settings { background rgb <r, g, b> }'"),
    ("object pillar = cylinder { base 0 cap y radius 1 }\nobject { pillar }", 2, 8,
     "POV-Ray's 'object { NAME ... }' is 'use NAME { ... }' in whitted; "
     "'object NAME = sphere { ... }' defines one"),
    ("box { corner1 0 corner2 1 pigment { checker color Red, color Blue } }", 1, 45,
     "whitted writes a checker's two pigments in braces: 'checker { rgb 1, rgb 0 }' or "
     "'checker { color Red, color Blue }'"),
])
def test_povray_habits_point_at_the_fix(source, line, col, message):
    assert error(source) == (line, col, message)


def test_a_keyword_in_the_wrong_place_is_still_named_as_a_keyword():
    assert error("translate x")[2].startswith("unexpected 'translate' at the top level; "
                                              "expected a statement: box, camera,")


def test_a_missing_scene_file_is_named_without_a_position(tmp_path):
    r = whitted("check", "missing.scene", cwd=tmp_path)
    assert (r.returncode, r.stdout, r.stderr) == (1, "", "missing.scene: file not found\n")
    r = whitted("pov", "missing.scene", cwd=tmp_path)
    assert (r.returncode, r.stderr) == (1, "missing.scene: file not found\n")


def test_a_missing_include_is_reported_at_the_include(tmp_path):
    (tmp_path / "a.scene").write_text('sphere { center 0 radius 1 }\ninclude "nothere.scene"\n')
    r = whitted("check", "a.scene", cwd=tmp_path)
    assert (r.returncode, r.stderr) == (1, "a.scene:2:1: include file not found: "
                                        "'nothere.scene'\n  include \"nothere.scene\"\n  ^\n")


# ------------------------------------------------------------------ the translator
def test_the_translator_writes_named_colours_and_components_as_numbers(tmp_path):
    path = tmp_path / "habits.scene"
    path.write_text("let V = <1, 2, 3> * 0.5\n"
                    "camera { location <0, V.y, -6> look_at 0 }\n"
                    "light point { location <-6, 10, -8> colour White }\n"
                    "sphere { center <0, 1, 0> radius V.x pigment { color Red }\n"
                    "  finish { phong MidnightBlue.blue } }\n"
                    "sphere { center <2, 1, 0> radius 0.5 pigment <1, 1, 1, 0.2, 0.7> }\n")
    r = whitted("pov", path)
    assert r.returncode == 0, r.stderr
    assert "pigment { rgb <1, 0, 0> }" in r.stdout
    assert "phong 0.309804" in r.stdout
    assert "<0, 1, 0>, 0.5" in r.stdout
    assert "location <0, 1, -6>" in r.stdout
    assert "rgbft <1, 1, 1, 0.2, 0.7>" in r.stdout
