"""The packer's shortcuts for large scenes change nothing they pack: the camera's starting
interiors found through the bounds prefilter equal the exact test on every item, and equal
materials share one row while different ones do not."""

import random

import numpy as np
import pytest

import lang
from renderer import pack as P

SHAPES = [
    "sphere {{ center <{x}, {y}, {z}> radius {r} }}",
    "box {{ corner1 <{x} - {r}, {y} - {r}, {z} - {r}> corner2 <{x} + {r}, {y} + {r}, {z} + {r}> }}",
    "cylinder {{ base <{x}, {y} - {r}, {z}> cap <{x}, {y} + {r}, {z}> radius {r} / 2 }}",
    "cone {{ base <{x}, {y}, {z}> base_radius {r} cap <{x}, {y} + {r}, {z}> cap_radius 0 }}",
    "torus {{ major {r} minor {r} / 3 translate <{x}, {y}, {z}> }}",
    "sphere {{ center 0 radius 1 scale <{r}, {r} / 3, {r}> rotate <20, 30, 40> "
    "translate <{x}, {y}, {z}> }}",
]


def random_scene(seed: int, n: int = 300) -> str:
    rng = random.Random(seed)
    lines = ["camera { location <0.1, 0.2, 0.3> look_at <0, 0, 1> }",
             "light point { location <5, 5, -5> }"]
    for i in range(n):
        # Many objects around the camera, some holding it, some inverted, some exactly
        # touching it (a sphere whose surface passes through the camera).
        x, y, z = (round(rng.uniform(-2, 2), 3) for _ in range(3))
        r = round(rng.uniform(0.2, 2.5), 3)
        text = rng.choice(SHAPES).format(x=x, y=y, z=z, r=r)
        if i % 17 == 0:
            d = float(np.linalg.norm(np.array([x, y, z]) - (0.1, 0.2, 0.3)))
            text = f"sphere {{ center <{x}, {y}, {z}> radius {d!r} }}"
        if rng.random() < 0.2:
            text = text[:-1] + "inverse }"
        pig = f"rgbf <{rng.random():.3f}, 0.5, 0.5, {rng.choice([0, 0.5])}>"
        lines.append(text[:-1] + f"material {{ pigment {pig} interior {{ ior 1.{i} }} }} }}")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("seed", range(4))
def test_camera_interiors_through_the_bounds_equal_the_exact_test(seed, monkeypatch):
    scene = lang.parse_text(random_scene(seed), "t.scene")
    fast = P.pack(scene).init_interiors.copy()
    monkeypatch.setattr(P, "_near_camera",
                        lambda item_kind, lo, hi, p: np.ones(len(item_kind), bool))
    exact = P.pack(scene).init_interiors
    assert fast[0] > 3  # the camera is inside several of them
    assert np.array_equal(fast, exact)


def test_equal_materials_share_a_row_and_different_ones_do_not():
    text = ("material m { pigment rgb <1, 0, 0> finish { phong 0.5 } }\n"
            "sphere { center <0, 0, 5> radius 1 material m }\n"
            "sphere { center <2, 0, 5> radius 1 material { pigment rgb <1, 0, 0> "
            "finish { phong 0.5 } } }\n"  # equal to m, written out
            "sphere { center <4, 0, 5> radius 1 material { pigment rgb <1, 0, 0> "
            "finish { phong 0.6 } } }\n"  # another finish
            "sphere { center <6, 0, 5> radius 1 material { pigment rgb <0, 1, 0> "
            "finish { phong 0.5 } } }\n")  # another pigment
    pk = P.pack(lang.parse_text(text, "t.scene"))
    mats = pk.prim_i[:, 2]
    assert mats[0] == mats[1] and len({mats[0], mats[2], mats[3]}) == 3
    assert len(pk.mat_f) == 3
    assert pk.mat_f[mats[3], P.M_PIGMENT] != pk.mat_f[mats[0], P.M_PIGMENT]
    assert pk.mat_f[mats[2], P.M_PHONG] == 0.6


def test_a_run_of_plain_spheres_packs_as_one_block_into_the_same_arrays(monkeypatch):
    """Many top-level spheres without transforms are packed as one block of arrays: every
    array equals the object-by-object packing (camera inside some of them, no_shadow on
    some, a material of their own or none, other objects before and after the run)."""
    rng = random.Random(5)
    lines = ["camera { location <0.1, 0.2, 0.3> look_at <0, 0, 1> }",
             "light point { location <5, 5, -5> }",
             "box { corner1 -1 corner2 1 translate <0, 0, 9> }"]
    for i in range(700):
        x, y, z = (round(rng.uniform(-3, 3), 3) for _ in range(3))
        r = round(rng.uniform(0.1, 3), 3)
        mat = "" if i % 7 == 0 else f"material {{ pigment rgb <{rng.random():.2f}, 0.5, 0.5> }}"
        flag = "no_shadow" if i % 11 == 0 else ""
        lines.append(f"sphere {{ center <{x}, {y}, {z}> radius {r} {mat} {flag} }}")
    lines.append("sphere { center 0 radius 1 inverse }")
    scene = lang.parse_text("\n".join(lines) + "\n", "t.scene")
    blocked = P.pack(scene)
    monkeypatch.setattr(P, "SPHERE_BLOCK_FROM", 10**9)
    one_by_one = P.pack(scene)
    assert blocked.init_interiors[0] > 3
    for name in one_by_one._fields:
        a, b = getattr(blocked, name), getattr(one_by_one, name)
        assert np.array_equal(a, b), name


def exporter_scene(seed: int, n: int = 1200) -> str:
    """Spheres as an exporter writes them (SphereRuns), colours from a small palette (many
    repeated, some see-through, one also a named material's), other objects between them,
    the camera inside several."""
    rng = random.Random(seed)
    palette = ["rgb <1, 0, 0>", "rgb <0.2, 0.3, 0.4>", "rgbf <1, 1, 1, 0.5>",
               "rgbt <0.5, 0.5, 0.5, 0.25>", "rgb <-0, 0, 1>", "rgb <0, 0, 1>", "0.5"]
    lines = ["camera { location <0.1, 0.2, 0.3> look_at <0, 0, 1> }",
             "light point { location <5, 5, -5> }",
             "material m { pigment rgb <1, 0, 0> }"]
    for i in range(n):
        if i in (300, 900):  # (runs of 300 between: literal.RUN_FROM is 256)
            lines.append("box { corner1 -1 corner2 1 translate <0, 0, 9> material m }")
        if i == 600:
            lines.append("sphere { center <0, 0, 3> radius 0.5 material m }")
        x, y, z = (round(rng.uniform(-3, 3), 3) for _ in range(3))
        r = round(rng.uniform(0.1, 3), 3)
        c = rng.choice(palette) if rng.random() < 0.5 else \
            f"rgb <{rng.random():.2f}, {rng.random():.2f}, 0.5>"
        form = rng.choice([f"material {{ pigment {c} }}", f"pigment {c}",
                           f"material {{ pigment {{ color {c} }} }}"])
        lines.append(f"sphere {{ center <{x}, {y}, {z}> radius {r} {form} }}")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("block_from", [P.SPHERE_BLOCK_FROM, 10**9])
@pytest.mark.parametrize("seed", range(3))
def test_sphere_runs_pack_into_the_arrays_of_their_objects(seed, block_from, monkeypatch):
    """A scene whose spheres the builder kept as SphereRuns (lang/literal.py) packs into
    every array the same scene packs into when it is built object by object; in blocks and
    (block_from huge) sphere by sphere."""
    import lang.build
    from lang.ir import Objects, SphereRun
    text = exporter_scene(seed)
    runs = lang.parse_text(text, "t.scene")
    assert isinstance(runs.objects, Objects)
    assert sum(len(p) for p in runs.objects.parts if type(p) is SphereRun) == 1200
    with monkeypatch.context() as m:
        m.setattr(lang.build._Builder, "literal", lambda self, parser: None)
        m.setattr(lang.build._Builder, "literal_alone", lambda self, parser: None)
        objects = lang.parse_text(text, "t.scene")
    assert type(objects.objects) is tuple and runs == objects
    monkeypatch.setattr(P, "SPHERE_BLOCK_FROM", block_from)
    a, b = P.pack(runs), P.pack(objects)
    assert a.init_interiors[0] > 3
    for name in a._fields:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
