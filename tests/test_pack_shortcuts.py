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


BLOCK_SHAPES = [
    "sphere {{ center <{x}, {y}, {z}> radius {r} }}",
    "box {{ corner1 <{x} + {r}, {y} - {r}, {z}> corner2 <{x} - {r}, {y} + {r}, {z} + {r}> }}",
    "cylinder {{ base <{x}, {y}, {z}> cap <{x} + {r}, {y} + {r}, {z}> radius {r} / 2 }}",
    "cylinder {{ base <{x}, {y}, {z}> cap <{x}, {y}, {z} - {r}> radius 0.1 open }}",
    "cone {{ base <{x}, {y}, {z}> base_radius {r} cap <{x}, {y} + {r}, {z}> cap_radius 0.1 }}",
    "torus {{ major {r} minor {r} / 3 }}",
    "disc {{ center <{x}, {y}, {z}> normal <1, {r}, 0> radius {r} }}",
]
TRANSFORMS = ["", "translate <{x}, {y}, {z}>", "rotate <0, {a}, 0>", "rotate <{a}, 0, {a}>",
              "rotate 0", "scale <{r}, -1, 2>", "scale 2 rotate <90, 180, 0> translate 1",
              "matrix <1, 0, 0, 0.5, 1, 0, 0, 0, 1, {x}, {y}, {z}>"]


def transformed_scene(seed: int, n: int = 900, singular=()) -> str:
    """Primitives of every kind a block takes, each transformed or not, with materials of
    their own (some with patterns, whose spaces follow the object), some inverted, some
    without shadows, the camera inside several; a plane, a union and plain spheres break the
    runs. `singular`: the objects whose transform is made singular."""
    rng = random.Random(seed)
    lines = ["camera { location <0.1, 0.2, 0.3> look_at <0, 0, 1> }",
             "light point { location <5, 5, -5> }",
             "material m { pigment checker { rgb 1, rgb 0 scale 0.3 } }"]
    for i in range(n):
        if i in (200, 205, 450):  # (205: a run of 5, walked object by object)
            lines.append("plane { normal y offset -5 }")
        if i == 700:
            lines.append("union { sphere { center 0 radius 1 } box { corner1 0 corner2 1 } "
                         "translate <0, 0, 7> }")
        x, y, z = (round(rng.uniform(-3, 3), 3) for _ in range(3))
        r = round(rng.uniform(0.2, 2.5), 3)
        a = rng.choice([0, 90, 180, 270, round(rng.uniform(-360, 360), 2)])
        text = rng.choice(BLOCK_SHAPES).format(x=x, y=y, z=z, r=r)
        t = rng.choice(TRANSFORMS).format(x=x, y=y, z=z, r=r, a=a)
        if i in singular:
            t = "matrix <1, 0, 0, 2, 0, 0, 0, 0, 1, 0, 0, 0>"
        mat = rng.choice(["", "material m", f"pigment rgbf <{rng.random():.2f}, 0.5, 0.5, "
                          f"{rng.choice([0, 0.5])}>", "material m pigment { gradient { "
                          "direction y color_map { [0 rgb 0] [1 rgb 1] } } }"])
        flags = rng.choice(["", "", "inverse", "no_shadow"])
        lines.append(text[:-1] + f"{t} {mat} {flags} }}")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("block_from", [16, P.SPHERE_BLOCK_FROM])
@pytest.mark.parametrize("seed", range(3))
def test_transformed_primitives_pack_as_blocks_into_the_same_arrays(seed, block_from,
                                                                    monkeypatch):
    """Runs of top-level primitives (`_Packer.primitives`) pack, in blocks, into every array
    the object-by-object walk gives, bit for bit; their transforms composed as stacks
    (`compose_stack`) and their kinds packed many at once (`pack_many`). (The scene's plain
    spheres go to the sphere blocks and end the runs: 16 makes many blocks of them.)"""
    scene = lang.parse_text(transformed_scene(seed, n=900 if block_from == 16 else 3000),
                            "t.scene")
    runs = []
    original = P._Packer.primitives
    monkeypatch.setattr(P._Packer, "primitives",
                        lambda self, run: (runs.append(len(run)), original(self, run)))
    monkeypatch.setattr(P, "SPHERE_BLOCK_FROM", block_from)
    blocked = P.pack(scene)
    assert max(runs) >= block_from  # blocks were made
    monkeypatch.setattr(P, "SPHERE_BLOCK_FROM", 10**9)
    one_by_one = P.pack(scene)
    assert blocked.init_interiors[0] > 2
    assert np.any(blocked.prim_i[:, P.I_HASX] == 0) and np.any(blocked.prim_i[:, P.I_HASX] == 1)
    for name in one_by_one._fields:
        a, b = np.asarray(getattr(blocked, name)), np.asarray(getattr(one_by_one, name))
        assert a.shape == b.shape and a.tobytes() == b.tobytes(), name


@pytest.mark.parametrize("singular", [(30, 600), (30, 202), (202, 600), (600, 800), (820,)])
def test_the_first_singular_transform_is_the_one_reported(singular, monkeypatch):
    """In a block or not, the error names the first object whose transform is singular.
    (The builder refuses a singular `matrix`, so the IR is made singular by hand, as a
    program building IR could.)"""
    import dataclasses
    from lang.ir import Matrix
    scene = lang.parse_text(transformed_scene(1), "t.scene")
    flat = Matrix((1.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0))
    objects = list(scene.objects)
    plain = [k for k, o in enumerate(objects) if type(o.shape).__name__ != "Plane"
             and type(o.shape).__name__ != "Csg"]
    for k in singular:
        objects[plain[k]] = dataclasses.replace(objects[plain[k]], transforms=(flat,))
    scene = dataclasses.replace(scene, objects=tuple(objects))
    first = objects[plain[singular[0]]].shape.pos
    for block_from in (16, 10**9):
        monkeypatch.setattr(P, "SPHERE_BLOCK_FROM", block_from)
        with pytest.raises(lang.SceneError) as e:
            P.pack(scene)
        assert f"t.scene:{first.line}:{first.col}:" in str(e.value)
        assert "singular transform" in str(e.value)


def test_compose_stack_gives_the_bits_of_compose():
    from lang.ir import Matrix, Rotate, Scale, Translate
    from lang.transform import compose, compose_stack
    rng = random.Random(3)

    def value():
        return rng.choice([0.0, -0.0, 1.0, -1.0, 90.0, 180.0, 45.0, rng.uniform(-400, 400),
                           rng.uniform(-1e-3, 1e-3), 1e10])

    def transform():
        k = rng.randrange(4)
        if k == 0:
            return Translate((value(), value(), value()))
        if k == 1:
            return Rotate((value(), value(), value()))
        if k == 2:
            return Scale((value() or 1.0, value() or 2.0, value() or 0.5))
        return Matrix(tuple(value() for _ in range(12)))

    lists = [tuple(transform() for _ in range(rng.randrange(0, 5))) for _ in range(3000)]
    assert compose_stack(lists).tobytes() == np.array([compose(ts) for ts in lists]).tobytes()


def test_compose_stack_tells_apart_long_lists_of_rotations():
    """Lists of the same types are grouped by the axes each rotation turns about, however
    many rotations a list has (25 here: more than a packed number of them could tell)."""
    from lang.ir import Rotate, Translate
    from lang.transform import compose, compose_stack
    rng = random.Random(4)
    rest = [Rotate((rng.choice([0.0, 30.0]), rng.choice([0.0, -0.0, 45.0]),
                    rng.choice([0.0, 10.0]))) for _ in range(24)]
    # (the lists differ in their first rotation's axes alone)
    lists = [tuple([Rotate(v)] + rest + [Translate((1.0, 2.0, 3.0))])
             for v in [(30.0, 0.0, 0.0), (0.0, 30.0, 0.0), (0.0, 0.0, 30.0), (30.0, 30.0, 0.0),
                       (0.0, -0.0, 30.0), (30.0, 30.0, 30.0)]]
    assert compose_stack(lists).tobytes() == np.array([compose(ts) for ts in lists]).tobytes()
