"""The POV-Ray translation (lang.pov), the POV-Ray runner (renderer.povray) and their CLI.

Scenes are built as IR directly, so these tests pin the translation, not the parser; a few
go through `.scene` text and the CLI. Renders through POV-Ray are tiny (at most 80x60).
"""

from __future__ import annotations

import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lang import defaults as D
from lang.errors import SceneError
from lang.ir import (Antialias, Box, Camera, Checker, Color, Cone, Csg, Cylinder, Disc,
                     Gradient, ImageMap, Interior, Light, Material, Matrix, Mesh, Object, Plane,
                     Pos, Reflection, Rotate, Scale, Scene, SmoothTriangle, Solid, Sphere, Torus,
                     Translate, Triangle)
from lang.pov import num, orient_top_level, to_pov
from renderer.povray import (PovrayError, PovrayNotFoundError, PovrayTimeoutError, aa_plan,
                         box_downsample, povray_image, render_with_povray, run_povray)

needs_povray = pytest.mark.skipif(shutil.which("povray") is None, reason="povray not installed")

LINEAR_TOLERANCE = 1e-3  # closed-form checks: 16-bit linear PNG plus float32 colour maths
AT = Pos("test.scene", 7, 3)


# ----------------------------------------------------------------------------- builders
def light(kind="point", **kw) -> Light:
    return Light(kind=kind, **{**D.LIGHT, **kw})


def material(pigment=None, name=None, interior=D.INTERIOR, **finish) -> Material:
    return Material(pigment or Solid(Color(0.8, 0.4, 0.2)), replace(D.FINISH, **finish),
                    interior, name=name)


def camera(**kw) -> Camera:
    return Camera(**{**D.CAMERA, **kw})


def scene(objects, lights=(), cam=None, width=80, height=60, materials=(), **settings) -> Scene:
    st = replace(D.SETTINGS, width=width, height=height, **settings)
    return Scene(st, cam or camera(location=(0.0, 1.0, -6.0), look_at=(0.0, 0.0, 0.0)),
                 tuple(lights), tuple(objects), materials=tuple(materials), file="test.scene")


GLASS = Material(Solid(Color(1.0, 1.0, 1.0, 0.9, 0.05)),
                 replace(D.FINISH, ambient=(0.0, 0.0, 0.0), diffuse=0.0, phong=1.0,
                         phong_size=120.0, reflection=Reflection((0, 0, 0), (1, 1, 1), 1.0, True),
                         conserve_energy=True),
                 Interior(1.5, 2.0, 2.0, (0.5, 0.8, 1.0)), name="glass")


def everything(image_file: str) -> Scene:
    """A scene using every construct the IR has (that POV-Ray can express exactly)."""
    checker = Checker(Solid(Color(1, 0, 0)),
                      Gradient((0.0, 1.0, 0.0), ((0.0, Color(0, 0, 0)),
                                                 (0.5, Color(1, 1, 1, 0, 0.5)),
                                                 (1.0, Color(0, 0, 1)))),
                      (Scale((2.0, 2.0, 2.0)),))
    pillar = Object(Cylinder((0, 0, 0), (0, 1, 0), 0.2), material(phong=0.5), name="pillar")
    objects = (
        Object(Plane((0.0, 1.0, 0.0), -1.0), material(checker)),
        Object(Plane((0.0, 0.0, 1.0), 10.0),
               material(ImageMap(image_file, "bilinear", True, (Scale((4.0, 4.0, 1.0)),)))),
        Object(Sphere((0, 0, 0), 1.0), GLASS, (Translate((0.5, 0.0, 0.0)),)),
        Object(Box((-1, -1, -1), (1, 1, 1)), material(Checker(Solid(Color(1, 1, 1)),
                                                              Solid(Color(0, 0, 0)))),
               (Rotate((10.0, 20.0, 30.0)), Scale((0.5, 0.5, 0.5)), Translate((-2, 0, 1)))),
        Object(Cylinder((0, 0, 0), (0, 1, 0), 0.3, True),
               material(metallic=1.0, specular=0.5, roughness=0.01, phong=0.3),
               (Matrix((1, 0, 0, 0, 1, 0, 0, 0, 1, 2, 0, 0)),)),
        Object(Cone((0, 0, 0), 0.5, (0, 1, 0), 0.1, True), material(emission=(0.2, 0.2, 0.2),
                                                                   brilliance=2.0)),
        Object(Disc((0, 2, 0), (0, 0, -1), 0.5, 0.2), material()),
        Object(Torus(1.0, 0.2), None, (Translate((0, 1, 3)),)),
        Object(Triangle((0, 0, 0), (1, 0, 0), (0, 1, 0)), material(), no_shadow=True),
        Object(SmoothTriangle((0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, -1), (0, 0, -1),
                              (0, 0.6, -0.8)), material()),
        Object(Mesh(((0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0)), ((0, 1, 2), (1, 3, 2)),
                    ((0, 0, -1),) * 4), material()),
        Object(Mesh(((0, 0, 0), (1, 0, 0), (0, 1, 0)), ((0, 1, 2),)), material(),
               (Translate((0, 0, 2)),)),
        Object(Csg("difference", (Object(Sphere((0, 0, 0), 1.0)),
                                  Object(Box((0, 0, 0), (2, 2, 2)), material(phong=1.0)))),
               GLASS, (Translate((3, 0, 0)),)),
        Object(Csg("group", (Object(Sphere((0, 0, 0), 0.2)), Object(Sphere((1, 0, 0), 0.2)))),
               None, (Translate((0, 3, 0)),)),
        Object(Csg("intersection", (Object(Sphere((0, 0, 0), 1.0)),
                                    Object(Sphere((0.5, 0, 0), 1.0), inverse=True))),
               material()),
        Object(Csg("merge", (Object(Sphere((0, 0, 0), 1.0)), Object(Sphere((0.5, 0, 0), 1.0)))),
               GLASS, (Translate((0, 0, 4)),)),
        Object(Csg("union", (Object(Sphere((0, 0, 0), 1.0)), Object(Box((0, 0, 0), (1, 1, 1))))),
               material(reflection=Reflection((0.1, 0.1, 0.1), (0.8, 0.8, 0.8), 5.0, False)),
               no_shadow=True),
        replace(pillar, transforms=(Translate((-3, 0, 2)),)),
        replace(pillar, transforms=(Translate((3, 0, 2)), Rotate((0, 45, 0)))),
    )
    lights = (light(location=(-5, 5, -5), fade_distance=5.0, fade_power=2.0),
              light("spot", location=(0, 5, -5), point_at=(0, 0, 0), radius=10.0,
                    falloff=20.0, tightness=5.0),
              light("parallel", location=(5, 5, -5), point_at=(0, 0, 0), color=(0.5, 0.5, 0.5)),
              light("area", location=(0, 8, 0), axis1=(2, 0, 0), axis2=(0, 0, 2), size1=3,
                    size2=3),
              light(location=(0, 1, -8), shadowless=True, color=(0.2, 0.2, 0.2)))
    cam = camera(location=(0.0, 1.0, -6.0), look_at=(0.0, 0.0, 0.0), angle=60.0,
                 sky=(0.1, 1.0, 0.0))
    return scene(objects, lights, cam, materials=(GLASS,), background=Color(0.1, 0.2, 0.3),
                 max_trace_level=7, adc_bailout=0.01, ambient_light=(0.9, 1.0, 1.1))


@pytest.fixture
def image_file(tmp_path):
    from renderer.image import Image
    a = (np.indices((8, 8)).sum(0) % 2).astype(np.float32)
    path = tmp_path / "tex.png"
    Image(np.dstack([a, a * 0.5, 1 - a]), np.ones((8, 8)), np.zeros((8, 8))).save(path)
    return str(path)


# ---------------------------------------------------------------------------- translation
def test_same_ir_gives_the_same_bytes(image_file):
    text1, _ = to_pov(everything(image_file))
    text2, _ = to_pov(everything(image_file))  # an equal IR built afresh
    assert text1 == text2
    assert text1.encode() == to_pov(everything(image_file))[0].encode()


def test_every_construct_is_written(image_file):
    text, warnings = to_pov(everything(image_file))
    assert warnings == []
    assert text.startswith("#version 3.7;\n")
    for snippet in ["assumed_gamma 1.0", "max_trace_level 7", "adc_bailout 0.01",
                    "ambient_light rgb <0.9, 1, 1.1>", "background { rgb <0.1, 0.2, 0.3> }",
                    "perspective", "right <1.3333333333333333, 0, 0>", "angle 60",
                    "sky <0.1, 1, 0>", "look_at <0, 0, 0>",
                    "fade_distance 5 fade_power 2", "spotlight", "radius 10", "falloff 20",
                    "tightness 5", "parallel", "area_light <2, 0, 0>, <0, 0, 2>, 3, 3",
                    "adaptive 100", "shadowless",
                    "plane {", "sphere {", "box {", "cylinder {", "open", "cone {", "disc {",
                    "<0, 2, 0>, <0, 0, -1>, 0.5, 0.2", "torus {", "triangle {",
                    "smooth_triangle {", "mesh2 {", "vertex_vectors", "normal_vectors",
                    "face_indices", "difference {", "intersection {", "merge {", "union {",
                    "inverse", "no_shadow", "rotate <10, 20, 30>", "scale <0.5, 0.5, 0.5>",
                    "translate <-2, 0, 1>", "matrix <1, 0, 0, 0, 1, 0, 0, 0, 1, 2, 0, 0>",
                    "checker  // even cells first", "checker rgb <1, 1, 1>, rgb <0, 0, 0>",
                    "gradient <0, 1, 0>", "[0.5 rgbt <1, 1, 1, 0.5>]", "image_map {",
                    f'png "{image_file}"', "interpolate 2", "once", "map_type 0",
                    "rgbft <1, 1, 1, 0.9, 0.05>", "fresnel on", "conserve_energy\n",
                    "reflection { rgb <0.1, 0.1, 0.1>, rgb <0.8, 0.8, 0.8> fresnel off "
                    "falloff 5", "metallic 1", "emission rgb <0.2, 0.2, 0.2>", "brilliance 2",
                    "ior 1.5  fade_distance 2  fade_power 2  fade_color rgb <0.5, 0.8, 1>",
                    "#declare Tex_glass = texture", "#declare Int_glass = interior",
                    "texture { Tex_glass }", "#declare Default_texture = texture",
                    "texture { Default_texture }", "#declare Obj_pillar = cylinder",
                    "object { Obj_pillar", "// group: a union"]:
        assert snippet in text, snippet
    assert text.count("object { Obj_pillar") == 2


def test_camera_right_follows_the_image_aspect():
    s = scene([Object(Sphere((0, 0, 0), 1.0))], width=60, height=40)
    assert "right <1.5, 0, 0>  // x * width/height" in to_pov(s)[0]
    assert "right <2, 0, 0>" in to_pov(s, width=80, height=40)[0]
    given = replace(s, camera=replace(s.camera, right=(-1.0, 0.0, 0.0), kind="orthographic"))
    text = to_pov(given)[0]
    assert "right <-1, 0, 0>\n" in text and "orthographic" in text


def test_every_finish_value_is_explicit():
    text, _ = to_pov(scene([Object(Sphere((0, 0, 0), 1.0))]))
    finish = text[text.index("#declare Default_texture"):text.index("#declare Default_interior")]
    for value in ["pigment { rgb <0, 0, 0> }", "ambient rgb <0.1, 0.1, 0.1>",
                  "emission rgb <0, 0, 0>", "diffuse 0.6", "brilliance 1", "phong 0",
                  "phong_size 40", "specular 0", "roughness 0.05", "metallic 0",
                  "reflection { rgb <0, 0, 0>, rgb <0, 0, 0> fresnel off falloff 1 "
                  "exponent 1 metallic 0 }", "// conserve_energy off"]:
        assert value in finish, value
    assert "ior 1  fade_distance 0  fade_power 0  fade_color rgb <0, 0, 0>" in text


def test_numbers_round_trip_exactly():
    for x in [0.1, 1 / 3, 1e-5, -2.5e20, 123456789.123, 5e-324, 0.0, -0.0, 2.0]:
        assert float(num(x)) == x
    assert num(2.0) == "2" and num(-0.0) == "0"


def test_material_is_written_before_the_transforms():
    """The IR moves patterns with the object, so the texture precedes the transforms."""
    s = scene([Object(Sphere((0, 0, 0), 1.0), material(), (Translate((1, 0, 0)),))])
    text = to_pov(s)[0]
    assert text.index("texture {", text.index("sphere {")) < text.index("translate <1, 0, 0>")


def test_inherited_materials_are_not_repeated():
    child = Object(Sphere((0, 0, 0), 1.0))
    s = scene([Object(Csg("union", (child, replace(child, transforms=(Translate((1, 0, 0)),)))),
                      material(name=None))])
    text = to_pov(s)[0]
    union = text[text.index("union {"):]
    assert union.count("texture {") == 1  # on the union only: the children inherit it
    assert "Default_texture" not in text


# ------------------------------------------------------------------------ plane orientation
def test_planes_are_written_as_given_by_default():
    """Our renderer reproduces POV-Ray's camera-behind-a-plane Fresnel quirk, so the plane
    must keep its side in POV-Ray too."""
    below = camera(location=(0.0, -2.0, -5.0), look_at=(0.0, 0.0, 0.0))
    floor = Object(Plane((0.0, 1.0, 0.0), 0.5), None, inverse=True)
    text = to_pov(scene([floor], cam=below))[0]
    assert "<0, 1, 0>, 0.5" in text and "inverse" in text


def test_top_level_planes_face_the_camera_on_request():
    below = camera(location=(0.0, -2.0, -5.0), look_at=(0.0, 0.0, 0.0))
    floor = Object(Plane((0.0, 1.0, 0.0), 0.5), None)
    text = to_pov(scene([floor], cam=below), orient_planes=True)[0]
    assert "<0, -1, 0>, -0.5" in text
    # Already facing it: unchanged.
    above = camera(location=(0.0, 3.0, -5.0), look_at=(0.0, 0.0, 0.0))
    assert "<0, 1, 0>, 0.5" in to_pov(scene([floor], cam=above), orient_planes=True)[0]
    # inverse puts the camera above inside; dropping it is the same surface, camera outside
    kept = orient_top_level(replace(floor, inverse=True), (0.0, 3.0, -5.0))
    assert kept.shape == Plane((0.0, 1.0, 0.0), 0.5) and not kept.inverse


def test_plane_orientation_uses_the_object_transforms():
    # Normal +y, moved up by 3: the camera at y = 1 is below it, so inside.
    plane = Object(Plane((0.0, 1.0, 0.0), 0.0), None, (Translate((0, 3, 0)),))
    assert orient_top_level(plane, (0.0, 1.0, -6.0)).shape.normal == (-0.0, -1.0, -0.0)
    disc = Object(Disc((0, 0, 0), (0, 0, 1), 1.0), None)
    assert orient_top_level(disc, (0.0, 0.0, -6.0)).shape.normal == (-0.0, -0.0, -1.0)


def test_planes_in_csg_and_refracting_planes_keep_their_side():
    plane = Object(Plane((0.0, 1.0, 0.0), 2.0))
    csg = Object(Csg("intersection", (plane, Object(Sphere((0, 0, 0), 3.0)))), material())
    text = to_pov(scene([csg]), orient_planes=True)[0]
    assert "<0, 1, 0>, 2" in text
    water = replace(plane, material=material(Solid(Color(1, 1, 1, 0, 0.9)),
                                             interior=replace(D.INTERIOR, ior=1.33)))
    assert orient_top_level(water, (0.0, 1.0, -6.0)) is water


# ---------------------------------------------------------------------- inexact constructs
def test_shadowless_spot_is_an_error_or_a_warning():
    s = scene([Object(Sphere((0, 0, 0), 1.0))], [light("spot", shadowless=True, pos=AT)])
    with pytest.raises(SceneError) as e:
        to_pov(s)
    assert str(e.value).startswith("test.scene:7:3: a shadowless spot light cannot be written")
    text, warnings = to_pov(s, approximate=True)
    assert [w.pos for w in warnings] == [AT] and "spotlight" in text
    assert "shadowless" not in text.split("light_source")[1]


def test_area_jitter_is_an_error_or_a_warning():
    s = scene([Object(Sphere((0, 0, 0), 1.0))],
              [light("area", size1=2, size2=2, jitter=True, pos=AT)])
    with pytest.raises(SceneError, match="area light jitter"):
        to_pov(s)
    text, warnings = to_pov(s, approximate=True)
    assert len(warnings) == 1 and "\n  jitter\n" in text


QUAD_OBJ = """# a unit square in z = 0 as one quad, normals per corner of their own
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vn 0 0 1
vn 0 0.6 0.8
f 1//1 2//2 3//1 4//2
"""


def test_a_mesh_file_is_written_as_mesh2(tmp_path):
    path = tmp_path / "quad.obj"
    path.write_text(QUAD_OBJ)
    text, warnings = to_pov(scene([Object(Mesh(file=str(path), pos=AT), material())]))
    assert warnings == [] and "mesh2 {" in text
    body = text[text.index("mesh2 {"):]
    assert "vertex_vectors {\n" in body and "  4,\n" in body
    assert "face_indices {\n" in body and "<0, 1, 2>" in body and "<0, 2, 3>" in body
    # the file's normals have indices of their own: written as normal_indices
    assert "normal_vectors {" in body and "normal_indices {" in body
    assert "<0, 1, 0>" in body[body.index("normal_indices"):]
    flat, _ = to_pov(scene([Object(Mesh(file=str(path), flat=True, pos=AT), material())]))
    assert "normal_vectors" not in flat and "face_indices" in flat


def test_every_difference_is_reported_at_once():
    s = scene([Object(Sphere((0, 0, 0), 1.0), None, (Scale((1.0, 0.0, 1.0), pos=AT),))],
              [light("spot", shadowless=True), light("area", jitter=True)])
    with pytest.raises(SceneError) as e:
        to_pov(s)
    assert len(e.value.diagnostics) == 3
    assert "zero scale" in str(e.value)


# ------------------------------------------------------------------------------ the runner
def test_aa_plans():
    assert aa_plan(Antialias("none")) == (1, ("-A",))
    assert aa_plan(Antialias("grid", samples=3)) == (3, ("-A",))
    assert aa_plan(Antialias("pov", samples=3))[1][:5] == (
        "Antialias=on", "Sampling_Method=1", "Antialias_Threshold=0.0", "Antialias_Depth=3",
        "Jitter=off")
    assert aa_plan(Antialias("adaptive", threshold=0.3, depth=2))[1][1:4] == (
        "Sampling_Method=2", "Antialias_Threshold=0.3", "Antialias_Depth=2")
    with pytest.raises(PovrayError, match="1..9"):
        aa_plan(Antialias("pov", samples=12))


def test_pov_antialias_with_a_threshold_is_inexact():
    s = scene([Object(Sphere((0, 0, 0), 1.0))], width=8, height=6,
              antialias=Antialias("pov", samples=2, threshold=0.1, pos=AT))
    with pytest.raises(SceneError, match="test.scene:7:3: antialias pov with a threshold"):
        povray_image(s)


def test_box_downsample_averages_blocks():
    pixels = np.arange(4 * 6 * 1, dtype=np.float64).reshape(4, 6, 1)
    out = box_downsample(pixels, 2)
    assert out.shape == (2, 3, 1)
    assert out[0, 0, 0] == np.mean([0, 1, 6, 7])


def test_missing_povray_says_how_to_install_it(monkeypatch, tmp_path):
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(PovrayNotFoundError, match=r"apt-get install -y povray"):
        povray_image(scene([Object(Sphere((0, 0, 0), 1.0))]))


def test_timeout_stops_povray(tmp_path):
    fake = tmp_path / "slowpov"
    fake.write_text("#!/bin/sh\nexec sleep 30\n")
    fake.chmod(0o755)
    with pytest.raises(PovrayTimeoutError, match="did not finish within 0.3 s"):
        povray_image(scene([Object(Sphere((0, 0, 0), 1.0))]), timeout=0.3,
                     executable=str(fake))


@needs_povray
def test_povray_parse_errors_are_shown_with_their_line():
    with pytest.raises(PovrayError) as e:
        run_povray("#version 3.7;\nsphere { 1 }\n", 8, 6)
    message = str(e.value)
    assert "line 2: Parse Error" in message and "2 | sphere { 1 }" in message


@needs_povray
def test_povray_accepts_every_construct(image_file):
    result = povray_image(everything(image_file), width=32, height=24)
    assert "Parse Error" not in result.log and "Warning" not in result.log, result.log
    assert result.image.rgb.shape == (24, 32, 3)
    assert np.all(np.isfinite(result.image.rgb)) and result.image.rgb.max() > 0.05
    assert np.all(result.image.object_ids == -1)


@needs_povray
def test_povray_accepts_approximations():
    s = scene([Object(Sphere((0, 0, 0), 1.0), material()),
               Object(Mesh(), material()),  # no faces: left out
               Object(Csg("union", (Object(Mesh()), Object(Sphere((2, 0, 0), 0.5)))),
                      material())],
              [light("spot", location=(0, 5, -5), point_at=(0, 0, 0), shadowless=True),
               light("area", location=(0, 5, 0), size1=2, size2=2, jitter=True)],
              width=16, height=12)
    result = povray_image(s, approximate=True)
    assert len(result.warnings) == 4
    assert "Parse Error" not in result.log and result.image.rgb.max() > 0.0


EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.scene"))


@needs_povray
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_povray_accepts_every_example(path):
    import lang
    result = povray_image(lang.parse_file(path), width=16, height=12, approximate=True)
    assert "Parse Error" not in result.log and "Warning" not in result.log, result.log


# --------------------------------------------------------- closed forms through POV-Ray
@needs_povray
def test_diffuse_sphere_lit_from_the_eye():
    """Centre pixel: pigment * (ambient + diffuse * N.L), with N.L = 1 facing the light."""
    pigment = (0.8, 0.4, 0.2)
    eye = (0.0, 0.0, -5.0)
    s = scene([Object(Sphere((0, 0, 0), 1.0), material(Solid(Color(*pigment)),
                                                       ambient=(0.1, 0.1, 0.1), diffuse=0.6))],
              [light(location=eye)], camera(location=eye, look_at=(0.0, 0.0, 0.0)),
              width=41, height=31)  # odd: the centre pixel's ray is the optical axis
    image = povray_image(s).image
    expected = np.array(pigment) * (0.1 + 0.6 * 1.0)
    assert np.abs(image.rgb[15, 20] - expected).max() < LINEAR_TOLERANCE
    assert image.alpha[15, 20] == 1.0


def _pov_pixel(cam: Camera, point, width, height):
    """Where POV-Ray's look_at camera (docs/pov-semantics.md 1.3, 1.4) images a world point."""
    right = np.array([width / height, 0.0, 0.0])
    dlen = np.linalg.norm(right) / math.tan(math.radians(cam.angle) / 2) / 2
    d = np.subtract(cam.look_at, cam.location)
    d /= np.linalg.norm(d)
    r = np.cross(cam.sky, d)
    r /= np.linalg.norm(r)
    u = np.cross(d, r)
    v = np.subtract(point, cam.location)
    # v is parallel to dlen*d + x0*right + y0*up: solve in the camera basis.
    scale = dlen / np.dot(v, d)
    x0 = np.dot(v, r) * scale / np.linalg.norm(right)
    y0 = np.dot(v, u) * scale
    return (x0 + 0.5) * width - 0.5, (0.5 - y0) * height - 0.5


@needs_povray
def test_camera_maps_a_point_to_the_predicted_pixel():
    cam = camera(location=(1.0, 2.0, -6.0), look_at=(0.0, 0.5, 0.0), angle=50.0,
                 sky=(0.2, 1.0, 0.0))
    point = (0.9, 1.1, 0.4)
    glow = material(Solid(Color(1, 1, 1)), ambient=(1.0, 1.0, 1.0), diffuse=0.0)
    s = scene([Object(Sphere(point, 0.12), glow)], cam=cam, width=80, height=60)
    weight = povray_image(s).image.rgb[:, :, 0]
    i, j = _pov_pixel(cam, point, 80, 60)
    rows, cols = np.indices(weight.shape)
    centroid = (np.sum(cols * weight) / weight.sum(), np.sum(rows * weight) / weight.sum())
    assert 4 < weight.sum() < 40  # a small disc, a few pixels across
    assert np.hypot(centroid[0] - i, centroid[1] - j) < 0.5


@needs_povray
def test_patterns_move_with_the_object():
    """An orthographic view straight down on a checkered floor moved by x + 0.5: every
    pixel is the checker colour of its point in object space."""
    even, odd = (0.9, 0.2, 0.1), (0.1, 0.3, 0.8)
    glow = dict(ambient=(1.0, 1.0, 1.0), diffuse=0.0)
    floor = Object(Plane((0.0, 1.0, 0.0), 0.0),
                   material(Checker(Solid(Color(*even)), Solid(Color(*odd))), **glow),
                   (Translate((0.5, 0.0, 0.0)),))
    cam = camera(kind="orthographic", location=(0.0, 5.0, 0.0), look_at=(0.0, 0.0, 0.0),
                 sky=(0.0, 0.0, 1.0), right=(3.0, 0.0, 0.0), up=(0.0, 3.0, 0.0))
    n = 20
    image = povray_image(scene([floor], cam=cam, width=n, height=n)).image
    centres = (np.arange(n) + 0.5) / n - 0.5
    x = centres[None, :] * 3.0  # right = +x
    z = -centres[:, None] * 3.0  # up = +z, row 0 at the top
    parity = (np.floor(x - 0.5 + 1e-10) + np.floor(z + 1e-10)) % 2
    expected = np.where(parity[..., None] == 1, odd, even)
    assert np.abs(image.rgb - expected).max() < LINEAR_TOLERANCE


@needs_povray
def test_grid_antialias_is_the_box_average_of_a_larger_render():
    s = scene([Object(Sphere((0, 0, 0), 1.0), material(ambient=(1.0, 1.0, 1.0), diffuse=0.0))],
              width=16, height=12)
    big = povray_image(s, width=48, height=36).image.rgb
    small = povray_image(s, aa=3).image.rgb
    assert np.abs(small - box_downsample(big, 3)).max() < 1e-6
    edge = small[(small.sum(2) > 0.01) & (small.sum(2) < 1.3)]
    assert len(edge) > 0  # the silhouette is blended


@needs_povray
def test_pov_antialias_is_method_1_centre_plus_grid():
    """`pov 3` = (centre + 3 x 3 sub-pixel grid)/10; the grid is a 3x render's pixels."""
    s = scene([Object(Sphere((0, 0, 0), 1.0), material(ambient=(1.0, 1.0, 1.0), diffuse=0.0))],
              width=16, height=12)
    big = povray_image(s, width=48, height=36).image.rgb.astype(np.float64)
    pov = povray_image(s, aa=Antialias("pov", samples=3)).image.rgb
    blocks = big.reshape(12, 3, 16, 3, 3)
    expected = (blocks.sum(axis=(1, 3)) + blocks[:, 1, :, 1]) / 10
    assert np.abs(pov - expected).max() < 1e-4


@needs_povray
def test_render_with_povray_writes_the_image(tmp_path):
    from renderer.image import load_image
    s = scene([Object(Sphere((0, 0, 0), 1.0), material(ambient=(1.0, 1.0, 1.0), diffuse=0.0))],
              width=16, height=12)
    out = tmp_path / "pov.exr"
    result = render_with_povray(s, out, alpha=True, float32=True)
    pixels, info = load_image(out)
    assert pixels.shape == (12, 16, 4) and info["format"] == "float"
    assert pixels[0, 0, 3] == 0.0 and pixels[6, 8, 3] == 1.0  # alpha is coverage
    assert np.allclose(pixels[6, 8, :3], (0.8, 0.4, 0.2), atol=LINEAR_TOLERANCE)
    assert result.pov_text.startswith("#version 3.7;")


@needs_povray
def test_alpha_differences_are_reported():
    s = scene([Object(Sphere((0, 0, 0), 1.0), GLASS)], materials=[GLASS], width=8, height=6)
    warnings = povray_image(s, alpha=True).warnings
    assert any("alpha: where the background is seen through" in str(w) for w in warnings)
    assert povray_image(s).warnings == ()


# ---------------------------------------------------------------------- text and the CLI
SCENE_TEXT = """
settings { image 32 24 }
camera { location <0, 1, -5>  look_at <0, 0.5, 0>  angle 50 }
light point { location <-4, 6, -5> }
material red { pigment rgb <0.8, 0.1, 0.1>  finish { phong 0.5 } }
plane { normal y  offset 0  pigment checker { rgb 1, rgb 0.2 } }
sphere { center <0, 1, 0>  radius 1  material red }
"""


def test_pov_command_writes_sdl(tmp_path, capsys):
    from lang.cli import main
    src = tmp_path / "a.scene"
    src.write_text(SCENE_TEXT)
    out = tmp_path / "a.pov"
    assert main(["pov", str(src), "-o", str(out)]) == 0
    text = out.read_text()
    assert text.startswith("#version 3.7;") and "#declare Tex_red = texture" in text
    assert main(["pov", str(src)]) == 0
    assert capsys.readouterr().out == text


def test_pov_command_reports_errors_without_traceback(tmp_path, capsys):
    from lang.cli import main
    src = tmp_path / "b.scene"
    src.write_text("light spot { location <0, 5, 0>  point_at <0, 0, 0>  shadowless }\n")
    assert main(["pov", str(src), "-o", str(tmp_path / "b.pov")]) == 1
    err = capsys.readouterr().err
    assert "b.scene:1:1: a shadowless spot light" in err and "Traceback" not in err
    assert "\n  light spot {" in err  # the source line, as for parse errors
    assert main(["pov", str(src), "--approximate", "-o", str(tmp_path / "b.pov")]) == 0
    assert "warning: " in capsys.readouterr().err
    assert main(["pov", str(tmp_path / "missing.scene")]) == 1
    assert main(["pov", str(src), "--width", "0"]) == 2


@needs_povray
def test_povray_command_renders(tmp_path, capsys):
    from lang.cli import main
    from renderer.image import load_image
    src = tmp_path / "a.scene"
    src.write_text(SCENE_TEXT)
    out = tmp_path / "a.png"
    assert main(["povray", str(src), "-o", str(out), "--width", "16", "--height", "12",
                 "--aa", "2", "--bits", "16"]) == 0
    pixels, info = load_image(out)
    assert pixels.shape == (12, 16, 3) and info["format"] == "uint16"
    assert main(["povray", str(src), "-o", str(tmp_path / "a.bmp")]) == 2


def test_povray_command_without_povray(tmp_path, monkeypatch, capsys):
    from lang.cli import main
    src = tmp_path / "a.scene"
    src.write_text(SCENE_TEXT)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert main(["povray", str(src), "-o", str(tmp_path / "a.png")]) == 1
    assert "apt-get install -y povray" in capsys.readouterr().err


def test_mesh_rows_are_written_as_vec_writes_each():
    """pov.vecs (a mesh's vertices and normals at once) gives vec's text for every row:
    shortest round trip, '1' for 1.0, '0' for both zeros; a non-finite value still raises."""
    import numpy as np
    from lang.pov import index_triples, vec, vecs
    rng = np.random.default_rng(0)
    rows = np.concatenate([rng.normal(0, 1, (500, 3)), rng.normal(0, 1e20, (50, 3)),
                           rng.normal(0, 1e-20, (50, 3)), rng.integers(-5, 5, (50, 3)),
                           [[0.0, -0.0, 1.0], [5e-324, 1.7976931348623157e308, -1e100]]])
    assert vecs(rows) == [vec(r) for r in rows.tolist()]
    faces = rng.integers(0, 10**6, (100, 3))
    assert index_triples(faces) == [f"<{a}, {b}, {c}>" for a, b, c in faces.tolist()]
    with pytest.raises(ValueError):
        vecs(np.array([[1.0, np.inf, 0.0]]))
