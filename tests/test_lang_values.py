"""What a valid scene means: expressions, defaults, names, materials, transforms, features."""

import math

import pytest

import lang
from lang import defaults
from lang.ir import Color, Csg, Rotate, Scale, Sphere, Translate
from lang.transform import compose


def scene(text):
    return lang.parse_text(text, "t.scene")


def let_value(expr):
    s = scene(f"let v = {expr}\nsphere {{ center v radius 1 }}")
    return s.objects[0].shape.center


@pytest.mark.parametrize("expr,expected", [
    ("1 + 2 * 3", (7.0,) * 3),
    ("(1 + 2) * 3", (9.0,) * 3),
    ("-2 * -3", (6.0,) * 3),
    ("10 / 4 - 1", (1.5,) * 3),
    ("<1, 2, 3> * 2 + 1", (3.0, 5.0, 7.0)),
    ("<1, 2, 3> * <2, 0, -1>", (2.0, 0.0, -3.0)),
    ("2 * x + y - z", (2.0, 1.0, -1.0)),
    ("sqrt(16) + abs(-1)", (5.0,) * 3),
    ("pow(2, 10)", (1024.0,) * 3),
    ("min(3, 1, 2) + max(1, 5)", (6.0,) * 3),
    ("<sin(pi / 2), cos(0), tan(0)>", (1.0, 1.0, 0.0)),
    ("radians(180)", (math.pi,) * 3),
    ("1.5e2", (150.0,) * 3),
    (".5", (0.5,) * 3),
])
def test_expressions(expr, expected):
    assert let_value(expr) == pytest.approx(expected)


def test_a_long_chain_evaluates_without_recursion():
    assert let_value(" + ".join(["1"] * 20000)) == (20000.0,) * 3


def _outcome(text):
    try:
        return lang.parse_text(text, "t.scene")
    except lang.SceneError as e:
        return [str(d) for d in e.diagnostics]


def test_recursive_evaluation_gives_the_walk_s_values_and_first_errors(monkeypatch):
    """Expressions are evaluated by recursion up to a depth, by an explicit walk past it,
    and vectors of numbers and names without either: all give the same values, and the same
    first error, on every scene in the repository and on expressions with errors at several
    places."""
    from pathlib import Path
    from lang import evaluate
    root = Path(__file__).parent.parent
    texts = [p.read_text() for d in ("examples", "goldens") for p in (root / d).glob("*.scene")]
    texts += [f"let v = {e}\nsphere {{ center v radius 1 }}" for e in (
        "1 + foo * bar", "sqrt(-1) + undefined", "<1, 2> + <1, 2, 3>", "rgb 1 * (2 + nope)",
        "min() + 1", "(1 / 0) + x", "<1, 2, 3>.w + 1", "pow(2, 2000) * 0", "2 * " * 60 + "1",
        "<1e999, nope>", "<x, nope>", "<nope, 1>", "<1, -pi, 2>", "<-x, 1>")]
    deep = [_outcome(t) for t in texts]
    monkeypatch.setattr(evaluate, "RECURSION_DEPTH", -1)  # the walk alone,
    monkeypatch.setattr(evaluate, "_plain", lambda e, lookup: None)  # for plain values too
    assert [_outcome(t) for t in texts] == deep
    assert sum(isinstance(o, list) for o in deep) >= 8  # (the errors were errors)


def test_colours():
    s = scene("let c = rgb <1, 0.5, 0> * 0.5\nsphere { center 0 radius 1 pigment c }\n"
              "sphere { center 0 radius 1 pigment rgbft <1, 1, 1, 0.25, 0.5> }\n"
              "sphere { center 0 radius 1 pigment rgbt 0.5 }")
    assert s.objects[0].material.pigment.color == Color(0.5, 0.25, 0.0)
    assert s.objects[1].material.pigment.color == Color(1, 1, 1, 0.25, 0.5)
    assert s.objects[2].material.pigment.color == Color(0.5, 0.5, 0.5, 0.0, 0.5)


def test_comments_are_ignored():
    s = scene("// one\nsphere { /* two\n three */ center 0 radius 1 } // four")
    assert isinstance(s.objects[0].shape, Sphere)


def test_defaults_are_pov_rays():
    s = scene("sphere { center 0 radius 1 finish { phong 1 } }")
    assert s.settings == defaults.SETTINGS
    assert s.settings.max_trace_level == 5 and s.settings.adc_bailout == 1 / 255
    f = s.objects[0].material.finish
    assert (f.ambient, f.diffuse, f.phong, f.phong_size, f.roughness) == ((0.1,) * 3, 0.6, 1, 40, 0.05)
    assert s.objects[0].material.pigment.color == Color(0, 0, 0)  # POV-Ray's default pigment
    assert s.camera.right is None and s.camera.direction == (0, 0, 1)


def test_material_overrides_and_named_bases():
    s = scene("""
        material glass { pigment rgbf <1, 1, 1, 0.9> finish { phong 1 } interior { ior 1.5 } }
        material tinted = glass { pigment rgbf <1, 0.5, 0.5, 0.9> }
        sphere { center 0 radius 1 material glass }
        sphere { center 0 radius 1 material glass { finish { phong 0.5 } } }
        sphere { center 0 radius 1 material tinted finish { diffuse 0.2 } }
    """)
    plain, modified, tinted = (o.material for o in s.objects)
    assert plain.name == "glass"
    assert modified.name is None and modified.finish.phong == 0.5
    assert modified.interior.ior == 1.5 and modified.pigment == plain.pigment
    assert tinted.name is None and tinted.finish.diffuse == 0.2 and tinted.finish.phong == 1
    assert tinted.pigment.color.g == 0.5
    assert [m.name for m in s.materials] == ["glass", "tinted"]


def test_reflection_forms():
    s = scene("""
        sphere { center 0 radius 1 finish { reflection 0.3 } }
        sphere { center 0 radius 1 finish { reflection { 1 fresnel } } }
        sphere { center 0 radius 1 finish { reflection { 0.04, 1 falloff 5 } } }
        sphere { center 0 radius 1 finish { metallic } }
    """)
    r = [o.material.finish.reflection for o in s.objects[:3]]
    assert (r[0].min, r[0].max, r[0].fresnel) == ((0.3,) * 3, (0.3,) * 3, False)
    assert (r[1].min, r[1].max, r[1].fresnel) == ((0.0,) * 3, (1.0,) * 3, True)
    assert (r[2].min, r[2].max, r[2].falloff) == ((0.04,) * 3, (1.0,) * 3, 5.0)
    assert s.objects[3].material.finish.metallic == 1.0


def test_named_objects_are_reused_with_their_own_transforms_and_materials():
    s = scene("""
        material gold { pigment rgb <1, 0.8, 0.2> }
        object pillar = sphere { center 0 radius 1 translate y }
        use pillar { translate <3, 0, 0> material gold }
        use pillar
    """)
    a, b = s.objects
    assert a.transforms == (Translate((0, 1, 0)), Translate((3, 0, 0)))
    assert a.material.name == "gold" and b.material is None
    assert a.name == b.name == "pillar"


def test_csg_children_without_material_inherit():
    s = scene("difference { box { corner1 -1 corner2 1 } sphere { center 0 radius 1.2 "
              "pigment rgb 1 } pigment rgb <1, 0, 0> }")
    csg = s.objects[0]
    assert isinstance(csg.shape, Csg) and csg.shape.op == "difference"
    assert csg.shape.children[0].material is None
    assert csg.shape.children[1].material.pigment.color == Color(1, 1, 1)


def test_transforms_compose_in_the_order_written():
    s = scene("sphere { center 0 radius 1 scale 2 rotate <0, 90, 0> translate x }")
    ts = s.objects[0].transforms
    assert ts == (Scale((2, 2, 2)), Rotate((0, 90, 0)), Translate((1, 0, 0)))
    m = compose(ts)
    p = [sum(m[i][k] * v for k, v in enumerate((1, 0, 0, 1))) for i in range(3)]
    assert p == pytest.approx([1, 0, -2])  # POV-Ray: scale 2 rotate 90*y translate x maps x to <1,0,-2>


def test_rotation_order_is_x_then_y_then_z():
    m = compose(scene("sphere { center 0 radius 1 rotate <90, 90, 0> }").objects[0].transforms)
    p = [sum(m[i][k] * v for k, v in enumerate((0, 1, 0, 0))) for i in range(3)]
    assert p == pytest.approx([1, 0, 0])  # POV-Ray: vrotate(y, <90, 90, 0>) = x


def test_normals_are_normalized_and_box_corners_ordered():
    s = scene("camera { location <0, 5, -5> look_at 0 }\n"
              "plane { normal <0, 2, 0> offset 1 }\nbox { corner1 <1, 1, 1> corner2 <-1, 0, 2> }")
    assert s.objects[0].shape.normal == (0, 1, 0) and s.objects[0].shape.offset == 1
    assert s.objects[1].shape.corner1 == (-1, 0, 1) and s.objects[1].shape.corner2 == (1, 1, 2)


def test_antialias_forms():
    def aa(text):
        return scene(f"settings {{ antialias {text} }}").settings.antialias
    assert aa("3").method == "grid" and aa("3").samples == 3
    assert aa("1").method == "none" and aa("off").method == "none"
    a = aa("{ method adaptive threshold 0.1 depth 4 }")
    assert (a.method, a.threshold, a.depth) == ("adaptive", 0.1, 4)
    assert aa("{ method pov samples 2 }").samples == 2


def test_features_name_what_the_scene_uses():
    s = scene("""
        sphere { center 0 radius 1 pigment rgbf <1, 1, 1, 1> interior { ior 1.5 } }
        plane { normal y pigment checker { rgb 0, rgb 1 } finish { reflection 0.5 } }
        light area { location <0, 5, 0> axis1 x axis2 z samples 3 3 }
    """)
    assert s.features == {"sphere", "plane", "transparency", "refraction", "checker",
                          "reflection", "light_area"}
    assert scene("sphere { center 0 radius 1 }").features == {"sphere"}


def test_keywords_are_usable_as_names_where_no_keyword_fits():
    s = scene("let radius = 2\nsphere { center 0 radius radius }")
    assert s.objects[0].shape.radius == 2


def test_patterns_take_transforms():
    s = scene("sphere { center 0 radius 1 pigment gradient { direction y scale 2 rotate x } }\n"
              "sphere { center 0 radius 1 pigment checker { rgb 0, rgb 1 translate y } }")
    assert s.objects[0].material.pigment.transforms == (Scale((2, 2, 2)), Rotate((1, 0, 0)))
    assert s.objects[1].material.pigment.transforms == (Translate((0, 1, 0)),)


def test_top_level_planes_turn_to_face_the_camera():
    # POV-Ray counts a camera behind a plane as inside it, and then zeroes Fresnel on inner
    # surfaces (docs/pov-semantics.md 4.6); the same surface facing the camera avoids that.
    s = scene("camera { location <0, 1, -5> look_at <0, 1, 0> }\n"
              "plane { normal z offset 3 }\n"                      # a backdrop, camera behind
              "plane { normal y offset 0 }\n"                      # a floor, camera above
              "plane { normal z offset 3 interior { ior 1.5 } pigment rgbf 1 }\n"  # not inert
              "union { plane { normal z offset 3 } sphere { center 0 radius 1 } }")
    backdrop, floor, glass, csg = s.objects
    assert (backdrop.shape.normal, backdrop.shape.offset) == ((-0.0, -0.0, -1.0), -3.0)
    assert (floor.shape.normal, floor.shape.offset) == ((0.0, 1.0, 0.0), 0.0)
    assert glass.shape.normal == (0.0, 0.0, 1.0)          # its inside matters: kept
    assert csg.shape.children[0].shape.normal == (0.0, 0.0, 1.0)  # CSG operands are kept
