"""The validation suite: every feature scene in goldens/ and every example, rendered by us
and by POV-Ray 3.7 at matched sampling, compared perceptually; our render against our
golden; POV-Ray's render against its stored golden. And negative controls: deliberately
wrong translations that the comparison must catch."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import lang
from conftest import needs_povray
from renderer import golden

ROOT = Path(__file__).parent.parent
GOLDENS = ROOT / "goldens"
ARTEFACTS = ROOT / "artefacts"

# Examples are rendered small to keep CI quick; feature scenes carry their own small size.
EXAMPLE_SIZE = (160, 120)
# One kernel with every feature serves the whole suite (one compile); tests of the
# specialised kernels show that both render the same image.
RENDER = {"kernel": "all"}

FEATURE_CASES = golden.discover(GOLDENS)
EXAMPLE_CASES = [dataclasses.replace(c, name="example-" + c.name,
                                     ours=GOLDENS / f"example-{c.name}.ours.exr",
                                     povray=GOLDENS / f"example-{c.name}.povray.exr")
                 for c in golden.discover(ROOT / "examples")]
CASES = FEATURE_CASES + EXAMPLE_CASES


def size_of(case):
    return EXAMPLE_SIZE if case.name.startswith("example-") else (None, None)


@pytest.fixture(scope="session")
def povray_renders():
    """POV-Ray runs once per scene per test session."""
    from renderer.povray import povray_image
    cache = {}

    def get(case, scene=None, key=None):
        k = key or case.name
        if k not in cache:
            w, h = size_of(case)
            cache[k] = povray_image(scene or lang.parse_file(case.scene), w, h, hdr=True).image
        return cache[k]
    return get


@pytest.fixture(scope="session")
def report():
    results = []
    yield results
    if any(not r.passed for r in results):
        golden.write_report(results, ARTEFACTS)


def test_the_suite_covers_every_feature():
    features = set()
    for case in CASES:
        features |= lang.parse_file(case.scene).features
    needed = {"sphere", "plane", "box", "cylinder", "cone", "disc", "torus", "triangle",
              "smooth_triangle", "mesh", "light_point", "light_spot", "light_parallel",
              "light_area", "shadowless", "light_fade", "phong", "specular", "metallic",
              "brilliance", "emission", "reflection", "fresnel", "transparency", "refraction",
              "interior_fade", "checker", "gradient", "image_map", "transform", "csg",
              "merge", "inverse"}
    assert needed <= features, f"not covered: {sorted(needed - features)}"


@needs_povray
@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_case(case, povray_renders, update_goldens, report):
    w, h = size_of(case)
    result = golden.check_case(case, w, h, povray=True, update=update_goldens,
                               render_options=RENDER, povray_image=povray_renders(case))
    report.append(result)
    assert result.passed, "\n".join(result.notes) + f"\n(artefacts in {ARTEFACTS})"


# ------------------------------------------------------------------ negative controls
def _brighter(scene, width, height):
    return dataclasses.replace(scene, lights=tuple(
        dataclasses.replace(l, color=tuple(1.1 * c for c in l.color)) for l in scene.lights))


def _no_highlights(scene, width, height):
    def strip(obj):
        m = obj.material
        if m is not None:
            m = dataclasses.replace(m, finish=dataclasses.replace(m.finish, phong=0.0, specular=0.0))
        shape = obj.shape
        if hasattr(shape, "children"):
            shape = dataclasses.replace(shape, children=tuple(strip(c) for c in shape.children))
        return dataclasses.replace(obj, material=m, shape=shape)
    return dataclasses.replace(scene, objects=tuple(strip(o) for o in scene.objects))


def _half_pixel(scene, width, height):
    """Turn the camera by half a pixel of the rendered image to the right (at its centre)."""
    c = scene.camera
    view = np.subtract(c.look_at, c.location)
    dist = float(np.linalg.norm(view))
    right = np.cross(c.sky, view)
    right /= np.linalg.norm(right)
    if c.angle is not None:
        step = dist * math.tan(math.radians(c.angle) / 2) / width
    else:
        step = 0.5 * dist / height / float(np.linalg.norm(c.direction))
    look_at = tuple(np.add(c.look_at, step * right))
    return dataclasses.replace(scene, camera=dataclasses.replace(c, look_at=look_at))


def _mirrored(scene, width, height):
    return dataclasses.replace(scene, camera=dataclasses.replace(
        scene.camera, right=(-width / height, 0.0, 0.0)))


CONTROLS = [
    ("light-10%-brighter", "sphere", _brighter, None),
    ("light-10%-brighter", "checker", _brighter, None),
    ("specular-dropped", "phong", _no_highlights, None),
    ("specular-dropped", "specular", _no_highlights, None),
    ("gamma-1.1", "sphere", None, 1.1),
    ("gamma-1.1", "example-classic", None, 1.1),
    ("half-pixel-offset", "checker", _half_pixel, None),
    ("half-pixel-offset", "example-classic", _half_pixel, None),
    ("x-mirrored", "example-asymmetric", _mirrored, None),
    ("x-mirrored", "transforms", _mirrored, None),
]


@needs_povray
@pytest.mark.parametrize("control,name,change,gamma", CONTROLS,
                         ids=[f"{c}-{n}" for c, n, _, _ in CONTROLS])
def test_negative_control_fails_the_comparison(control, name, change, gamma, povray_renders):
    from renderer import render
    from renderer.compare import compare
    case = next(c for c in CASES if c.name == name)
    w, h = size_of(case)
    scene = lang.parse_file(case.scene)
    w, h = w or scene.settings.width, h or scene.settings.height
    limits = golden.scene_limits(case.scene.read_text())
    ours = render(scene, w, h, **RENDER)
    honest = compare(povray_renders(case).rgb, ours.rgb, ids=ours.object_ids, limits=limits)
    assert honest.passed, f"the honest translation must pass first: {honest.failures}"
    wrong_scene = change(scene, w, h) if change else scene
    wrong = povray_renders(case, wrong_scene, key=f"{name}/{control}").rgb
    if gamma:
        wrong = np.clip(wrong, 0, None) ** (1 / gamma)
    result = compare(wrong, ours.rgb, ids=ours.object_ids, limits=limits)
    assert not result.passed, (f"{control} on {name} was not caught: mean {result.mean:.3f} "
                               f"p99 {result.p99:.3f} over {result.share_over_2_3:.4f} "
                               f"shift {result.shift:.3f}")


def test_a_plane_renders_the_same_whichever_way_it_faces():
    # The backdrop written both ways is one surface. Before the builder turned planes to
    # face the camera, the camera counted as inside one of them, and POV-Ray's relative-IOR
    # rule zeroed the glass sphere's inner Fresnel reflection (docs/pov-semantics.md 4.6).
    from renderer import render
    text = (GOLDENS / "fresnel_backdrop.scene").read_text()
    flipped = text.replace("plane { normal z offset 3", "plane { normal -z offset -3")
    assert flipped != text
    a = render(lang.parse_text(text, "a.scene"), 80, 60, **RENDER)
    b = render(lang.parse_text(flipped, "b.scene"), 80, 60, **RENDER)
    assert np.array_equal(a.rgb, b.rgb)
