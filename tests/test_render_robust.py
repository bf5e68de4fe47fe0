"""Image-level robustness (docs/robustness.md 7.17) and the orthographic camera: a scene moved far
from the origin or scaled up gives the same picture, with no NaN and no acne."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from lang import ir
from renderer import render

from test_render_helpers import camera, classic, light, material, obj, scene


def moved(sc: ir.Scene, scale: float, offset) -> ir.Scene:
    """Every object, light and the camera scaled about the origin, then translated."""
    off = np.asarray(offset, float)

    def p(v):
        return tuple(float(x) for x in np.asarray(v) * scale + off)

    objs = tuple(dc.replace(o, transforms=o.transforms + (ir.Scale((scale,) * 3),
                                                         ir.Translate(tuple(off))))
                 for o in sc.objects)
    lights = tuple(dc.replace(lt, location=p(lt.location), point_at=p(lt.point_at))
                   for lt in sc.lights)
    cam = dc.replace(sc.camera, location=p(sc.camera.location), look_at=p(sc.camera.look_at))
    return dc.replace(sc, objects=objs, lights=lights, camera=cam)


@pytest.mark.parametrize("scale,offset", [(1.0, (1e5, -3e4, 2e5)), (1e4, (0.0, 0.0, 0.0)),
                                          (1e-3, (0.0, 0.0, 0.0)), (1e-4, (0.0, 0.0, 0.0)),
                                          (1e-6, (0.0, 0.0, 0.0)), (1e5, (0.0, 0.0, 0.0)),
                                          (1e6, (0.0, 0.0, 0.0))],
                         ids=["far", "huge", "tiny", "1e-4", "1e-6", "1e5", "1e6"])
def test_moved_or_scaled_scene_renders_the_same(scale, offset):
    sc = classic(48, 36)
    ref = render(sc, kernel="all")
    got = render(moved(sc, scale, offset), kernel="all")
    assert got.stats["nan_samples"] == 0
    assert np.array_equal(ref.object_ids, got.object_ids)
    diff = np.abs(ref.rgb - got.rgb).max(axis=2)
    # Identical up to float rounding; a few pixels may flip where a reflected ray grazes an edge.
    assert np.mean(diff > 1e-3) < 0.01, np.mean(diff > 1e-3)


def test_scenes_of_unit_size_and_up_keep_pov_rays_tolerances():
    """The shadow tolerance and the largest hit distance are POV-Ray's constants wherever
    they are right (so that translated scenes render the same in both), scaled only for
    scenes smaller than a unit or larger than MAX_DISTANCE_SCENE."""
    from renderer import pack as P
    from renderer.config import MAX_DISTANCE, SHADOW_TOLERANCE
    S = P.pack(classic(48, 36), 48, 36, False)
    assert S.settings[P.S_SHADOW_TOL] == SHADOW_TOLERANCE
    assert S.settings[P.S_MAX_DIST] == MAX_DISTANCE
    tiny = P.pack(moved(classic(48, 36), 1e-4, (0.0, 0.0, 0.0)), 48, 36, False)
    assert tiny.settings[P.S_SHADOW_TOL] < SHADOW_TOLERANCE * 1e-2
    huge = P.pack(moved(classic(48, 36), 1e6, (0.0, 0.0, 0.0)), 48, 36, False)
    assert huge.settings[P.S_MAX_DIST] > MAX_DISTANCE * 1e3


def test_no_acne_on_a_huge_ground_sphere():
    """A sphere of radius 1e6 as the ground, lit from above: every ground pixel is lit
    (self-shadowing would make some black)."""
    ground = obj(ir.Sphere((0.0, -1e6, 0.0), 1e6), material((1, 1, 1), ambient=(0, 0, 0)))
    sc = scene([ground], [light((0.0, 100.0, 0.0))], camera((0.0, 2.0, -5.0), (0.0, 0.0, 5.0)),
               64, 48)
    img = render(sc, kernel="all")
    hit = img.object_ids == 0
    assert hit.sum() > 500
    assert img.rgb[hit][:, 0].min() > 0.01


def test_orthographic_camera_sees_a_sphere_at_its_true_size():
    sphere = obj(ir.Sphere((0.0, 0.0, 0.0), 1.0), material((1, 1, 1), ambient=(1, 1, 1),
                                                          diffuse=0.0))
    cam = camera((0.0, 0.0, -5.0), (0.0, 0.0, 0.0), None, kind="orthographic",
                 right=(4.0, 0.0, 0.0), up=(0.0, 3.0, 0.0))
    W, H = 80, 60
    img = render(scene([sphere], [], cam, W, H), kernel="all")
    # Pixel (i, j) looks along z from x = ((i + 0.5)/W - 0.5) * 4, y = (0.5 - (j + 0.5)/H) * 3.
    ii, jj = np.meshgrid(np.arange(W), np.arange(H))
    x = ((ii + 0.5) / W - 0.5) * 4.0
    y = (0.5 - (jj + 0.5) / H) * 3.0
    inside = x * x + y * y < 1.0
    assert np.array_equal(img.object_ids == 0, inside)
    assert np.allclose(img.rgb[inside], 1.0)


# Issue 10's stability table: every kind the renderer has, together (a plane, spheres, a
# box, a CSG difference, a torus, a mesh, glass and a mirror), moved and scaled with its
# camera and lights, against the unmoved render: mean and p99 CIEDE2000.
STABILITY_SCENE = """
settings { image 96 72 background rgb <0.2, 0.3, 0.4> max_trace_level 6 }
camera { location <0, 2.5, -6> look_at <0, 0.6, 0> angle 50 }
light point { location <-4, 7, -5> color rgb 1 }
light point { location <4, 5, -4> color rgb 0.4 }
plane { normal y offset 0 material { pigment checker { rgb 0.8, rgb 0.45 } } }
sphere { center <-2, 0.7, 0.5> radius 0.7 material { pigment rgb <0.9, 0.3, 0.2> finish { phong 0.5 } } }
box { corner1 <-0.6, 0, 1.4> corner2 <0.6, 1.2, 2.6> rotate <0, 25, 0> pigment rgb <0.3, 0.7, 0.3> }
difference { box { corner1 <1.2, 0, -0.4> corner2 <2.6, 1.4, 1> }
             sphere { center <1.9, 1.2, 0.3> radius 0.6 } pigment rgb <0.8, 0.8, 0.3> }
torus { major 0.6 minor 0.2 rotate <70, 0, 0> translate <0, 0.6, -1.2> pigment rgb <0.4, 0.5, 0.9>
        finish { phong 0.6 } }
sphere { center <-0.9, 0.45, -1.6> radius 0.45
  material { pigment rgbf <1, 1, 1, 0.9> finish { ambient 0 diffuse 0 reflection { 0, 1 fresnel } }
             interior { ior 1.5 } } }
mesh { vertices { <2.2, 0, -1.6>, <3.2, 0, -1.6>, <2.7, 1.2, -1.3>, <2.7, 0, -0.8> }
       faces { <0, 1, 2>, <1, 3, 2>, <3, 0, 2> } pigment rgb <0.9, 0.6, 0.9> }
sphere { center <0.4, 2.4, 3.5> radius 1 finish { reflection 0.8 diffuse 0.1 } pigment rgb 1 }
"""


@pytest.fixture(scope="module")
def stability_reference():
    import lang
    sc = lang.parse_text(STABILITY_SCENE, "stability.scene")
    return sc, render(sc, kernel="all")


@pytest.mark.parametrize("scale,offset,max_mean", [
    (1e-6, (0.0, 0.0, 0.0), 0.01), (1e-4, (0.0, 0.0, 0.0), 0.01),
    (1e5, (0.0, 0.0, 0.0), 0.01), (1e6, (0.0, 0.0, 0.0), 0.01),
    (1.0, (1e6, 0.0, 0.0), 0.01), (1.0, (1e7, -3e6, 5e6), 0.01),
    # Before the offsets' OFFSET_REL went from 1e-10 to 1e-13 (with the camera's distance
    # from the origin in their floor), 1e7 gave mean 0.015 and 1e9 mean 0.39, p99 6.4:
    # glass, mirror and torus rays moved 0.1 at 1e9. Now 0.005 / 0.10 at 1e9, for every
    # kind, not only spheres, planes and boxes.
    (1.0, (1e9, -3e8, 5e8), 0.01),
], ids=["1e-6", "1e-4", "1e5", "1e6", "offset 1e6", "offset 1e7", "offset 1e9"])
def test_stability_table(stability_reference, scale, offset, max_mean):
    """Before the ray offsets, CSG probes and torus tolerance followed each primitive's own
    size (its kind's error in its own space, not its distance from the origin), scale 1e-6
    gave p99 1.0 (torus, glass), offset 1e6 p99 1.9 and offset 1e7 p99 37 (CSG holes cut
    twice their size by a probe of 1 unit)."""
    from renderer.compare import delta_e_map
    sc, ref = stability_reference
    got = render(moved(sc, scale, offset), kernel="all")
    assert got.stats["nan_samples"] == 0
    de = delta_e_map(ref.rgb, got.rgb)  # (after the validation protocol's blur)
    assert de.mean() <= max_mean and np.percentile(de, 99) <= 0.5, (de.mean(),
                                                                   np.percentile(de, 99))


def test_a_distant_camera_sees_what_a_near_one_does(stability_reference):
    """The camera pushed back along its view, its angle narrowed to frame the same scene:
    hit points found from far away are off by rounding of the camera's distance, and the
    offsets' floor has it (pack.S_OFFSET_FLOOR). 3e5 times as far against 1e4 times (where perspective is all but gone:
    0.008 of it remains) gave mean 0.014, p99 0.26 before they did; now 0.008 and 0.05.
    (Much farther, POV-Ray's MAX_DISTANCE of 1e7 cuts the ground off, as it does there.)"""
    import math
    from renderer.compare import delta_e_map
    sc, _ = stability_reference

    def from_afar(f):
        loc, at = np.array(sc.camera.location), np.array(sc.camera.look_at)
        angle = 2.0 * math.degrees(math.atan(math.tan(math.radians(sc.camera.angle / 2)) / f))
        cam = dc.replace(sc.camera, location=tuple(map(float, at + (loc - at) * f)),
                         angle=angle)
        return render(dc.replace(sc, camera=cam), kernel="all").rgb

    de = delta_e_map(from_afar(1e4), from_afar(3e5))
    assert de.mean() <= 0.01 and np.percentile(de, 99) <= 0.1, (de.mean(), np.percentile(de, 99))


def test_a_scene_beyond_float64_says_so(stability_reference, tmp_path):
    """At 1e11 from the origin the stability scene renders wrong (mean dE00 0.16): its
    objects are counted as too small for their distance (pack.RESOLVE_REL), and `whitted
    render` warns in one line; at 1e9, where it renders right, nothing is said."""
    import subprocess
    import sys
    from lang import fmt
    sc, ref = stability_reference
    assert ref.stats["unresolved_objects"] == 0
    near = render(moved(sc, 1.0, (1e9, -3e8, 5e8)), kernel="all")
    assert near.stats["unresolved_objects"] == 0
    far = moved(sc, 1.0, (1e11, -3e10, 5e10))
    got = render(far, kernel="all")
    n = got.stats["unresolved_objects"]  # every bounded one: spheres, box, CSG, torus, triangles
    assert n >= 8 and got.stats["unresolved_ratio"] < 1e-10
    path = tmp_path / "far.scene"
    path.write_text(fmt.format_scene(far))
    r = subprocess.run([sys.executable, "-m", "lang.cli", "render", str(path), "-o",
                        str(tmp_path / "far.png"), "--quiet", "--kernel", "all"],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and f"{n} objects are smaller than 1e-10 of their distance" in lines[0]
