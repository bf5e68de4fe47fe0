"""Malformed scenes: each gives one exact message at an exact line and column."""

import pytest

import lang
from lang import SceneError

NESTED = "let a = " + "(" * 200 + "1" + ")" * 200

CASES = [
    ('sphere { center <0,0,0> raduis 1 }',
     1, 25, "unknown parameter 'raduis' in sphere; did you mean 'radius'?"),
    ('sphere { center <0,0,0> }',
     1, 1, "sphere is missing 'radius'"),
    ('sphere { center <0,0,0> radius -1 }',
     1, 32, "'radius' must be > 0, got -1"),
    ('sphere { center <0,0,0> radius 1 radius 2 }',
     1, 34, "'radius' given twice in sphere (first at line 1, column 25)"),
    ('sphere { center <0,0,0> radius <1,2,3> }',
     1, 32, "'radius' expects a number, got a vector"),
    ('sphre { center 0 radius 1 }',
     1, 1, "unknown statement 'sphre'; did you mean 'sphere'?"),
    ('sphere { center <0,0,0> radius 1',
     1, 33, "unexpected end of file: '{' at line 1, column 8 is never closed"),
    ('sphere { center <0,0,0> radius 1 } }',
     1, 36, "unmatched '}'"),
    ('let R = 1\nsphere { center <0,0,0> radius Rr }',
     2, 32, "undefined name 'Rr'; did you mean 'R'?"),
    ('let R = 1\nlet R = 2',
     2, 5, "'R' is already defined (at line 1, column 5)"),
    ('let x = 3',
     1, 5, "'x' is built in and cannot be redefined"),
    ('sphere { center 0 radius 1 material glas }',
     1, 37, "material 'glas' is not defined; no materials are defined"),
    ('material glass { }\nmaterial mirror { }\nsphere { center 0 radius 1 material mirorr }',
     3, 37, "material 'mirorr' is not defined; did you mean 'mirror'?"),
    ('use pilar',
     1, 5, "object 'pilar' is not defined; no objects are defined"),
    ('plane { normal <0,0,0> }',
     1, 16, "'normal' must not be a zero vector"),
    ('cylinder { base <0,1,0> cap <0,1,0> radius 1 }',
     1, 25, "cylinder axis has zero length: 'base' equals 'cap'"),
    ('camera { location <0,1,0> look_at <0,1,0> }',
     1, 27, "'look_at' equals 'location': the camera has no view direction"),
    ('settings { image 0 240 }',
     1, 18, "'image' must be >= 1, got 0"),
    ('triangle { corners <0,0,0>, <1,1,1>, <2,2,2> }',
     1, 12, 'degenerate triangle: its corners are collinear'),
    ('sphere { center 0 radius 1e999 }',
     1, 26, 'number out of range: 1e999'),
    ('let a = sqrt(-1)',
     1, 9, 'sqrt of a negative number (-1)'),
    ('let a = 1/0',
     1, 9, 'division by zero'),
    ('sphere { center 0 radius 1 interior { ior 0 } }',
     1, 43, "'ior' must be > 0, got 0"),
    ('sphere { center 0 radius 1 interior { ior -1.5 } }',
     1, 43, "'ior' must be > 0, got -1.5"),
    ('include "missing.scene"',
     1, 1, "include file not found: 'missing.scene'"),
    ('let a = <1,2,3> + rgb 1',
     1, 9, "cannot apply '+' to a vector and a colour"),
    ('let a = sqr(2)',
     1, 9, "unknown function 'sqr'; did you mean 'sqrt'?"),
    ('sphere { center 0 radius 1 pigment rgbf <1,1,1> }',
     1, 36, "'rgbf' needs 4 components, got 3"),
    ('light point { color rgb 1 }',
     1, 1, "light point is missing 'location'"),
    ('light point { location 0 radius 10 }',
     1, 26, "'radius' does not apply to a point light (only to spot lights)"),
    ('light spot { location 0 }',
     1, 1, "light spot is missing 'point_at'"),
    ('settings { max_trace_level 0 }',
     1, 28, "'max_trace_level' must be >= 1, got 0"),
    ('settings { max_trace_level 2.5 }',
     1, 28, "'max_trace_level' expects a whole number, got 2.5"),
    ('box { corner1 <0,0,0> corner2 <1,0,1> }',
     1, 23, 'box has zero size along y'),
    ('disc { center 0 normal y radius 1 hole_radius 2 }',
     1, 35, "'hole_radius' (2) must be smaller than 'radius' (1)"),
    ('sphere { center 0 radius 1 scale <1,0,1> }',
     1, 34, "'scale' has a zero component: the object would be flattened"),
    ('let s = "abc',
     1, 9, 'unterminated string'),
    ('/* never closed\nsphere { center 0 radius 1 }',
     1, 1, "unterminated comment '/*'"),
    ('sphere { center 0 radius 1 } $',
     1, 30, "unexpected character '$'"),
    ('let a = 1 +',
     1, 12, 'unexpected end of file; expected a value'),
    ('sphere { center 0 radius 1 finish { phong 1 phong 2 } }',
     1, 45, "'phong' given twice in finish (first at line 1, column 37)"),
    ('sphere { center 0 radius 1 finish { metallic 2 } }',
     1, 46, "'metallic' must be <= 1, got 2"),
    ('mesh { vertices { <0,0,0>, <1,0,0>, <0,1,0> } faces { <0,1,3> } }',
     1, 55, 'face index 3 is out of range: the mesh has 3 vertices'),
    ('difference { box { corner1 0 corner2 1 } triangle { corners <0,0,0>, <1,0,0>, <0,1,0> } }',
     1, 42, 'a triangle has no inside, so it cannot be part of difference'),
    ('union { }',
     1, 1, 'union has no objects'),
    ('material glass { }\nlet a = glass',
     2, 9, "'glass' is a material, not a value"),
    ('let glass = 1\nsphere { center 0 radius 1 material glass }',
     2, 37, "'glass' is a value, not a material"),
    ('settings { antialias { method adaptive samples 3 } }',
     1, 40, "'samples' does not apply to antialias method adaptive"),
    ('camera { location 0 look_at z angle 180 }',
     1, 37, "'angle' must be < 180, got 180"),
    ('sphere { center 0 radius 1 pigment gradient { color_map { [0 rgb 0] } } }',
     1, 36, "gradient is missing 'direction'"),
    ('sphere { center 0 radius 1 pigment image_map { file "nope.png" } }',
     1, 53, "image file not found: 'nope.png'"),
    ('settings { } settings { }',
     1, 14, 'settings given twice; first at line 1, column 1'),
    ('sphere { center <1, 2> radius 1 }',
     1, 17, "'center' expects a vector, got a 2-vector"),
    ('sphere { center 0 radius true }',
     1, 26, "'radius' expects a number, got a boolean"),
    ('let a = rgbf <1,2,3>',
     1, 9, "'rgbf' needs 4 components, got 3"),
    ('interior { ior 0 }',
     1, 1, "unexpected 'interior' at the top level; expected a statement: box, camera, cone, cylinder, difference, disc, group, include, intersection, let, light, material, merge, mesh, object, plane, prism, settings, smooth_triangle, sphere, torus, triangle, union, use"),
    (NESTED,
     1, 109, 'nesting deeper than 100 levels'),
    ('sphere { center 0 radius 1 translate }',
     1, 38, "unexpected '}' in sphere; expected a value"),
    ('light spot { location 0 point_at 1 radius 50 }',
     1, 36, "spot 'falloff' (45) must be >= 'radius' (50)"),
    ('settings { image 640 480 width 10 }',
     1, 26, "give the size either as 'image W H' or as 'width'/'height', not both"),
    ('light area { location 0 axis1 x axis2 z samples 0 3 }',
     1, 49, "'samples' must be >= 1, got 0"),
    ('sphere { center 0 radius 1 matrix <1,0,0, 0,1,0, 0,0,0, 0,0,0> }',
     1, 35, "'matrix' is singular: it cannot be inverted"),
    ('smooth_triangle { corners <0,0,0>, <1,0,0>, <0,1,0> normals y, 0, z }',
     1, 64, "'normals' must not be a zero vector"),
    ('sphere { center 0 radius 1 material { pigment rgb 1 pigment rgb 0 } }',
     1, 53, "'pigment' given twice in material (first at line 1, column 39)"),
    ('cone { base 0 base_radius 0 cap y cap_radius 0 }',
     1, 35, 'cone has both radii zero'),
    ('torus { major 1 minor -0.25 }',
     1, 23, "'minor' must be > 0, got -0.25"),
    ('let a = pow(-8, 0.5)',
     1, 9, 'pow(-8, 0.5) is not a real number'),
    ('sphere { center 0 radius 1 pigment rgbt <1,1,1,2> }',
     1, 36, 'colour transmit must be in [0, 1], got 2'),
    ('object a = sphere { center 0 radius 1 }\nobject a = sphere { center 0 radius 2 }',
     2, 8, "'a' is already defined (at line 1, column 8)"),
    ('let a = 1e308 * 10',
     1, 9, 'result is not a finite number'),
    ('let a = min(1)',
     1, 9, "'min' takes two or more arguments, got 1"),
]


@pytest.mark.parametrize("source,line,col,message", CASES)
def test_malformed_input_gives_exact_error(source, line, col, message):
    with pytest.raises(SceneError) as info:
        lang.parse_text(source, "t.scene")
    diagnostics = info.value.diagnostics
    assert [(d.pos.file, d.pos.line, d.pos.col, d.message) for d in diagnostics] == [
        ("t.scene", line, col, message)]


def test_report_shows_the_line_with_a_caret():
    source = "let R = 1\nsphere { center <-0.9, R, 0.8>   raduis R }\n"
    with pytest.raises(SceneError) as info:
        lang.parse_text(source, "classic.scene")
    assert str(info.value) == (
        "classic.scene:2:34: unknown parameter 'raduis' in sphere; did you mean 'radius'?\n"
        "  sphere { center <-0.9, R, 0.8>   raduis R }\n"
        "                                   ^")


def test_several_errors_are_reported_together():
    source = ("sphere { center 0 radius -1 }\n"
              "box { corner1 0 corner2 <1, 0, 1> }\n"
              "sphere { center 0 radius 1 material nothing }\n"
              "light point { location 0 radius 3 }\n")
    with pytest.raises(SceneError) as info:
        lang.parse_text(source, "t.scene")
    assert [(d.pos.line, d.message) for d in info.value.diagnostics] == [
        (1, "'radius' must be > 0, got -1"),
        (2, "box has zero size along y"),
        (3, "material 'nothing' is not defined; no materials are defined"),
        (4, "'radius' does not apply to a point light (only to spot lights)"),
    ]


def test_a_failed_definition_is_reported_once_not_at_every_use():
    source = "let R = sqrt(-2)\nsphere { center 0 radius R }\nsphere { center 1 radius R }\n"
    with pytest.raises(SceneError) as info:
        lang.parse_text(source, "t.scene")
    assert [d.message for d in info.value.diagnostics] == ["sqrt of a negative number (-2)"]


def test_include_is_resolved_relative_to_the_including_file(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "lights.scene").write_text(
        'light point { location <0, 5, 0> }\nmaterial red { pigment rgb <1, 0, 0> }\n')
    (tmp_path / "main.scene").write_text(
        'include "lib/lights.scene"\nsphere { center 0 radius 1 material red }\n')
    scene = lang.parse_file(tmp_path / "main.scene")
    assert len(scene.lights) == 1
    assert scene.objects[0].material.name == "red"


def test_errors_in_an_included_file_name_that_file(tmp_path):
    (tmp_path / "bad.scene").write_text("sphere { center 0 radius 0 }\n")
    (tmp_path / "main.scene").write_text('include "bad.scene"\n')
    with pytest.raises(SceneError) as info:
        lang.parse_file(tmp_path / "main.scene")
    d = info.value.first
    assert (d.pos.file, d.pos.line, d.pos.col) == (str(tmp_path / "bad.scene"), 1, 26)
    assert d.source_line == "sphere { center 0 radius 0 }"


def test_include_cycle_is_reported(tmp_path):
    (tmp_path / "a.scene").write_text('include "b.scene"\n')
    (tmp_path / "b.scene").write_text('include "a.scene"\n')
    with pytest.raises(SceneError) as info:
        lang.parse_file(tmp_path / "a.scene")
    d = info.value.first
    assert d.message == "include cycle: a.scene -> b.scene -> a.scene"
    assert (d.pos.file, d.pos.line, d.pos.col) == (str(tmp_path / "b.scene"), 1, 1)


def test_self_include_is_a_cycle(tmp_path):
    (tmp_path / "a.scene").write_text('include "a.scene"\n')
    with pytest.raises(SceneError) as info:
        lang.parse_file(tmp_path / "a.scene")
    assert info.value.first.message == "include cycle: a.scene -> a.scene"


def test_missing_file_is_a_scene_error(tmp_path):
    with pytest.raises(SceneError) as info:
        lang.parse_file(tmp_path / "nope.scene")
    assert info.value.first.message == "file not found"


def test_independent_syntax_errors_are_reported_together():
    source = ("let R = 1\n"
              "sphere { center 0 raduis 1 }\n"
              "box { corner1 0 corner2 <1 1 1> }\n"
              "sphere { center 0 radius R }\n"
              "camera { location <0, 0, -5> look_at 0 angle }\n")
    with pytest.raises(SceneError) as info:
        lang.parse_text(source, "t.scene")
    assert [(d.pos.line, d.pos.col, d.message) for d in info.value.diagnostics] == [
        (2, 19, "unknown parameter 'raduis' in sphere; did you mean 'radius'?"),
        (3, 28, "unexpected '1' in box; expected ','"),
        (5, 46, "unexpected '}' in camera; expected a value"),
    ]


@pytest.mark.parametrize("source,message", [
    ("sphere { <0, 0, 0>, 1 }", "unexpected value '<' in sphere: parameters are named; "
     "expected one of: 'center', 'finish', 'interior', 'inverse', 'material', 'matrix', "
     "'no_shadow', 'pigment', ..."),
    ("light { location 0 }",
     "unexpected '{' after 'light'; expected one of: 'area', 'parallel', 'point', 'spot'"),
    ("sphere { radius = 1 }", "unexpected '=' in sphere; expected a value"),
    ("sphere { center 0 radius 1 pigment color rgb 1 }",
     "write the colour directly, without 'color': for example 'pigment rgb ...'"),
])
def test_common_mistakes_get_friendly_messages(source, message):
    with pytest.raises(SceneError) as info:
        lang.parse_text(source, "t.scene")
    assert info.value.first.message == message
