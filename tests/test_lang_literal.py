"""The builder's fast path for literal objects (lang/literal.py) builds exactly what the
general path builds: on every text, the same scene (every value, every position) or the same
errors. Each text is built twice, once as the builder does and once with the fast path
turned off, and the two are compared."""

import dataclasses
import random
import re
from pathlib import Path

import pytest

from lang import build, literal
from lang.build import build_scene
from lang.errors import SceneError
from lang.ir import Objects

ROOT = Path(__file__).parent.parent
NONE = literal.Names(lambda name: None, lambda name: None)  # no names known
SCENES = sorted(p for d in ("examples", "goldens", "tests", "docs")
                for p in (ROOT / d).rglob("*.scene"))


def dump(x):
    """Everything in an IR value, positions included (IR equality leaves them out), floats
    by their bits (so that -0.0 is not 0.0)."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return (type(x).__name__,) + tuple((f.name, dump(getattr(x, f.name)))
                                           for f in dataclasses.fields(x))
    if isinstance(x, (tuple, list, Objects)):
        return tuple(dump(y) for y in x)
    if isinstance(x, float):
        return ("float", x.hex())
    return x


def general_only(m) -> None:
    """Turn the fast path off (the main file's and the included files')."""
    m.setattr(build._Builder, "literal", lambda self, *args: None)
    m.setattr(build._Builder, "literal_alone", lambda self, *args: None)


def outcome(text: str, fast: bool, monkeypatch, counter=None):
    """The scene's dump, or its diagnostics."""
    with monkeypatch.context() as m:
        if not fast:
            general_only(m)
        elif counter is not None:
            real = build._Builder.literal

            def counting(self, *args):  # objects read, and statements declined
                got = real(self, *args)
                if got is None:
                    counter[False] += 1
                else:
                    counter[True] += len(got[0])
                return got
            m.setattr(build._Builder, "literal", counting)
        try:
            return dump(build_scene(text, "t.scene"))
        except SceneError as e:
            return ("errors", tuple((str(d.pos), d.message, d.source_line) for d in e.diagnostics))


def agree(text: str, monkeypatch, counter=None) -> None:
    fast = outcome(text, True, monkeypatch, counter)
    general = outcome(text, False, monkeypatch)
    assert fast == general, text


@pytest.mark.parametrize("path", SCENES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_scene_in_the_repository_builds_the_same(path, monkeypatch):
    text = path.read_text(encoding="utf-8")
    with monkeypatch.context() as m:
        m.chdir(path.parent)  # (image and mesh files relative to the scene)
        agree(text, monkeypatch)


EXPORTER_LINE = ("sphere { center <1.5, -2.25, 3e-1> radius 0.25 "
                 "material { pigment rgb <0.8, 0.2, 0.1> } }")


def test_an_exporter_s_lines_take_the_fast_path(monkeypatch):
    """The forms a large scene is written in are read by the fast path (a test that the fast
    path is used, so that the comparisons below are not of the general path with itself)."""
    lines = [
        EXPORTER_LINE,
        "box { corner1 <0, 0, 0> corner2 <1, 2, 3> translate <1, 0, 0> material paint }",
        "cylinder { base <0, 0, 0> cap <0, 1, 0> radius 0.1 open pigment { color rgb 1 } }",
        "cone { base 0 base_radius 1 cap <0, 2, 0> cap_radius 0 rotate <0, 45, 0> no_shadow }",
        "torus { major 1 minor 0.25 finish { phong 0.9 phong_size 60 reflection 0.2 } }",
        "triangle { corners <0, 0, 0>, <1, 0, 0>, <0, 1, 0> pigment <1, 0.5, 0> inverse off }",
        "use pot { rotate <0, 48.4, 0> translate <-20, 0, -20> pigment { color rgb <0.85, 0.76, 0.26> } }",
        "use pot { translate <1, 0, 0> material paint inverse no_shadow off }",
    ]
    text = ("material paint { pigment rgb 1 }\nobject pot = union { sphere { center 0 radius 1 } "
            "sphere { center 1 radius 1 } no_shadow }\n" + "\n".join(lines) + "\n")
    counter = {True: 0, False: 0}
    agree(text, monkeypatch, counter)
    assert counter == {True: len(lines), False: 2}  # (the material and object statements)


# Pieces of object statements, right and wrong, drawn at random below.
NUMBERS = ["1", "0.25", "-2", "0", "-0", "1e-3", "3.", ".5", "1e999", "R", "2 * R", "-R",
           "1 + 1", "(1)", "true", '"s"', "sqrt(4)", "lift.y", "R / 0", "R / (1 - 1)",
           "1e308 * 10", "-(R)", "- -R", "+R", "(R + 1) * 2", "R - 0.5", "C", "B", "pi / 4",
           "-0 * R", "2 * -R", "R * R * R", "(((R)))", "R / 3 * 3"]
VECTORS = ["<1, 2, 3>", "<-1, 0, 2.5>", "<0, 0, 0>", "<-0, 1, -0>", "<1, 2>",
           "<1, 2, 3, 4>", "<R, 0, 1>", "<1, 2, 3> + lift", "<1, 2, 3>.x", "<1, 2, 3> * 2",
           "2", "-1.5", "-0", "x", "lift", "<1e999, 0, 0>", "<1, -2, 3e2>", "<1,2,3>-<0,1,0>",
           "<<1, 2, 3>, 1, 2>", "<R * 2, -R, R / 2>", "<1, 2, 3> + <1, 2>", "2 * lift",
           "lift * 2 - 1", "-lift", "<1, 2, 3> / 0", "<C, 1, 1>", "y * R + lift", "<1, R>",
           "(lift + x) / 2", "V2", "V2 + <1, 1>"]
COLORS = ["rgb <0.8, 0.2, 0.1>", "rgb 0.5", "rgb -0.2", "rgbf <1, 1, 1, 0.9>",
          "rgbf <1, 1, 1, 1.5>", "rgbt <1, 1, 1, 0.5>", "rgbt 0.5", "rgbft <1, 1, 1, 0.2, 0.3>",
          "rgbft <1, 1, 1, 0.2>", "rgbf <1, 1, 1, -0.1>", "<0.2, 0.3, 0.4>",
          "<1, 1, 1, 0.5, -0.1>", "<1, 1, 1, 0.5>", "<1, 1, 1, 0.5, 0.25>", "0.7", "-1",
          "Red", "rgb <1, 0, 0> * 0.5", "color rgb <1, 0, 0>", "rgb <R, 0, 0>", "rgb 1e999",
          "rgb <1, 2>"]
FINISH = ["ambient 0.2", "ambient rgb <0.1, 0.2, 0.3>", "ambient -0.1", "ambient rgbf 0.1",
          "ambient <0.1, 0.1, 0.1>", "emission rgb 0.3", "diffuse 0.7", "diffuse -1",
          "brilliance 2", "brilliance 0", "phong 0.5", "phong_size 0", "phong_size 30",
          "specular 0.4", "roughness 0", "roughness 0.01", "reflection 0.3",
          "reflection rgb <0.1, 0.2, 0.3>", "reflection { 0, 1 fresnel }", "reflection -1",
          "conserve_energy", "conserve_energy off", "metallic", "metallic 0.5",
          "phong R", "diffuse 0.5 phong 1"]
SHAPES = {
    "sphere": [("center", VECTORS), ("radius", NUMBERS)],
    "box": [("corner1", VECTORS), ("corner2", VECTORS)],
    "cylinder": [("base", VECTORS), ("cap", VECTORS), ("radius", NUMBERS),
                 ("open", ["", "on", "off", "false"])],
    "cone": [("base", VECTORS), ("base_radius", NUMBERS), ("cap", VECTORS),
             ("cap_radius", NUMBERS), ("open", ["", "true"])],
    "torus": [("major", NUMBERS), ("minor", NUMBERS)],
    "triangle": [("corners", ["<0, 0, 0>, <1, 0, 0>, <0, 1, 0>", "<0, 0, 0>, <1, 1, 1>, <2, 2, 2>",
                              "<0, 0, 0>, 1, <0, 1, 0>", "<0, 0, 0> <1, 0, 0>, <0, 1, 0>",
                              "<0, 0, 0>, <1, 0, 0>"])],
}
PREAMBLE = """let R = 0.5
let lift = <0, 1, 0>
let C = rgb <1, 0, 0>
let B = on
let V2 = <1, 2>
material paint { pigment rgb <0.8, 0.3, 0.2> finish { phong 0.5 } }
object thing = sphere { center <0, 1, 0> radius 0.5 material paint rotate <0, 30, 0> inverse no_shadow }
object thing2 = box { corner1 <0, 0, 0> corner2 <1, 1, 1> translate <1, 0, 0> }
object toy = union { sphere { center <0, 0, 0> radius 1 } box { corner1 -1 corner2 0 pigment rgb 0.3 } scale 2 }
"""


def pigment(rng) -> str:
    c = rng.choice(COLORS)
    return rng.choice([f"pigment {c}", f"pigment {{ {c} }}", f"pigment {{ color {c} }}",
                       f"pigment color {c}", "pigment checker { rgb 1, rgb 0 }"])


def finish(rng) -> str:
    return "finish { " + " ".join(rng.choice(FINISH) for _ in range(rng.randrange(4))) + " }"


def material(rng) -> str:
    items = [pigment(rng), finish(rng), "interior { ior 1.5 }"]
    body = " ".join(rng.sample(items, rng.randrange(3)))
    return rng.choice([f"material {{ {body} }}", "material paint", "material nosuch",
                       "material R", f"material paint {{ {body} }}", f"material {{ {body} }}"])


def item(rng, kind: str) -> str:
    r = rng.random()
    if r < 0.3:
        name = rng.choice(["translate", "rotate", "scale", "translate", "scale"])
        v = rng.choice(VECTORS + ["<1, 0, 1>", "1e300", "<1e-300, 1, 1>"])
        return f"{name} {v}" if rng.random() < 0.95 else \
            "matrix <1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0>"
    if r < 0.5:
        return material(rng)
    if r < 0.65:
        return pigment(rng)
    if r < 0.75:
        return finish(rng)
    if r < 0.85:
        return rng.choice(["inverse", "no_shadow", "no_shadow off", "inverse on", "inverse 1"])
    name, values = rng.choice(SHAPES[kind])  # a parameter twice
    return f"{name} {rng.choice(values)}"


USE_NAMES = ["thing", "toy", "nosuch", "paint", "R", "thing2"]


def statement(rng) -> str:
    if rng.random() < 0.2:  # a placement of a named object (or of a name of something else)
        parts = [item(rng, "sphere") for _ in range(rng.randrange(4))]
        parts = [p for p in parts if not p.startswith(("center", "radius"))]
        return f"use {rng.choice(USE_NAMES)} {{ {' '.join(parts)} }}"
    kind = rng.choice(list(SHAPES))
    parts = []
    for name, values in SHAPES[kind]:
        if rng.random() < 0.05:
            continue  # a parameter missing
        value = values[0] if rng.random() < 0.4 else rng.choice(values)
        if name in ("radius", "base_radius", "cap_radius", "major", "minor") and \
                rng.random() < 0.3:
            value = rng.choice(["0", "1"] if kind == "cone" else ["0.5", "1", "0.125", "2"])
        if name == "cap" and rng.random() < 0.6:
            value = "<0, 1, 0>"
        parts.append(f"{name} {value}".rstrip())
    for _ in range(rng.randrange(4)):
        parts.insert(rng.randrange(len(parts) + 1), item(rng, kind))
    return f"{kind} {{ {' '.join(parts)} }}"


@pytest.mark.parametrize("run_from", [literal.RUN_FROM, 1])
@pytest.mark.parametrize("seed", range(8))
def test_generated_objects_build_the_same_either_way(seed, run_from, monkeypatch):
    monkeypatch.setattr(literal, "RUN_FROM", run_from)  # 1: every sphere row in a SphereRun
    rng = random.Random(seed)
    counter = {True: 0, False: 0}
    for _ in range(150):
        lines = [statement(rng) for _ in range(rng.randrange(1, 4))]
        agree(PREAMBLE + "\n".join(lines) + "\n", monkeypatch, counter)
    # Both paths are exercised: the fast one reads some, declines the rest.
    assert counter[True] > 10 and counter[False] > 10, counter


def test_a_statement_after_a_declined_one_is_read_from_its_own_start():
    """literal_object consumes nothing when it declines: it says where the object ends only
    when it has read it all."""
    from lang.tokens import tokens
    k, v, _, _ = tokens("sphere { center <1, 2, 3> radius R }\n" + EXPORTER_LINE)
    k.append("$END")
    v.append("")
    assert literal.literal_object(k, v, 0, lambda i: i, NONE) is None
    start = k.index("w", 1)
    while v[start] != "sphere":
        start += 1
    obj, end = literal.literal_object(k, v, start, lambda i: i, NONE)
    assert k[end] == "$END"
    assert obj.shape.center == (1.5, -2.25, 0.3) and obj.material.pigment.color.g == 0.2
    # a run stops before the first statement it declines, and reads at most `most`
    from lang.descent import _Parser
    p = _Parser("\n".join([EXPORTER_LINE] * 5 + ["sphere { center 0 radius R }"]), "t.scene",
                100)
    k, v = p.k, p.v
    objects, end = literal.literal_objects(p, NONE)
    assert len(objects) == 5 and v[end] == "sphere" and v[end + 5] == "R"
    p.i = end
    assert literal.literal_objects(p, NONE) is None
    one = literal.literal_object(k, v, 0, p.pos, NONE)[1]
    p.i = 0
    objects, end = literal.literal_objects(p, NONE, most=2)
    assert len(objects) == 2 and end == 2 * one


def _exporter_text(n: int, seed: int = 3, box: bool = True) -> str:
    rng = random.Random(seed)
    lines = ["camera { location <0, 2, -9> look_at 0 }", "light point { location <5, 5, -5> }"]
    for i in range(n):
        if i == n // 2 and box:
            lines.append("box { corner1 -1 corner2 1 pigment rgb 1 }")
        c = ", ".join(f"{rng.uniform(-5, 5):.3f}" for _ in range(3))
        col = rng.choice(["rgb <0.1, 0.2, 0.3>", f"rgbf <{rng.random():.2f}, 1, 1, 0.5>",
                          "<-0, 0.5, 1>", "0.25", "rgbt <0.2, 0.3, 0.4, 0.5>",
                          "rgbft <0.123456789012345, 0.987654321098765, 0.555555555555555, "
                          "0.111111111111111, 0.222222222222222>"])
        form = rng.choice([f"material {{ pigment {col} }}", f"pigment {col}",
                           f"pigment {{ colour {col} }}", f"material {{ pigment {{ {col} }} }}"])
        lines.append(f"sphere {{ {form} radius {rng.uniform(0.1, 1):.3f} center <{c}> }}")
    return "\n".join(lines) + "\n"


def test_sphere_runs_read_as_the_objects_they_stand_for(monkeypatch):
    """Spheres in a row kept as arrays (SphereRun) are, wherever the scene is read, the
    Objects the general path builds: as a sequence, in the IR's JSON, the canonical
    printer's output and the POV-Ray translation."""
    from lang import fmt, irjson, pov
    from lang.ir import SphereRun
    text = _exporter_text(2 * literal.RUN_FROM + 10)
    runs = build_scene(text, "t.scene")
    with monkeypatch.context() as m:
        general_only(m)
        plain = build_scene(text, "t.scene")
    objs, ref = runs.objects, plain.objects
    assert isinstance(objs, Objects) and type(ref) is tuple
    assert [type(p).__name__ for p in objs.parts] == ["SphereRun", "Object", "SphereRun"]
    assert dump(tuple(objs)) == dump(ref) and len(objs) == len(ref)
    assert objs == ref and ref == objs and runs == plain and hash(objs) == hash(ref)
    for i in (0, 1, literal.RUN_FROM + 4, len(ref) - 1, -1, -len(ref)):
        assert dump(objs[i]) == dump(ref[i])
    assert dump(objs[3:9]) == dump(ref[3:9]) and ref[7] in objs
    with pytest.raises(IndexError):
        objs[len(ref)]
    assert irjson.to_json(runs) == irjson.to_json(plain)
    assert fmt.format_scene(runs) == fmt.format_scene(plain)
    assert pov.to_pov(runs) == pov.to_pov(plain)
    assert runs.features == plain.features and "transparency" in runs.features
    from lang.lint import lint
    from lang.summary import summarize
    assert summarize(runs) == summarize(plain) and lint(runs) == lint(plain)
    opaque = re.sub(r"rgbf? <([^,]*), 1, 1, 0.5>", r"rgb <\1, 1, 1>", text)
    opaque = re.sub(r"rgbf?t <[^>]*>", "rgb 0.5", opaque)
    runs, plain = build_scene(opaque, "t.scene"), None
    with monkeypatch.context() as m:
        general_only(m)
        plain = build_scene(opaque, "t.scene")
    assert isinstance(runs.objects, Objects)
    assert runs.features == plain.features and "transparency" not in runs.features
    first = objs.parts[0]
    assert type(first) is SphereRun and not first.center.flags.writeable


def test_a_run_past_the_primitive_limit_is_refused_at_the_sphere_that_crosses_it(monkeypatch):
    from lang.ir import SphereRun
    monkeypatch.setattr(build, "MAX_EXPANDED_PRIMITIVES", literal.RUN_FROM + 5)
    text = _exporter_text(literal.RUN_FROM + 20, box=False)
    assert type(build_scene(_exporter_text(literal.RUN_FROM + 1, box=False)).objects.parts[0]) \
        is SphereRun

    def errors(fast: bool):
        with monkeypatch.context() as m:
            if not fast:
                general_only(m)
            with pytest.raises(SceneError) as e:
                build_scene(text, "t.scene")
        return [str(d) for d in e.value.diagnostics]

    fast = errors(True)
    assert fast == errors(False) and "too many primitives" in fast[0]


def test_included_files_take_the_fast_path_and_build_the_same(tmp_path, monkeypatch):
    """An included file, parsed whole before it runs and run again where it is included
    again, reads its literal objects fast too (not those naming a material, which the
    builder looks up as each statement runs): the same scene as the general path's."""
    from lang.ir import SphereRun
    spheres = _exporter_text(literal.RUN_FROM + 3, box=False).split("\n", 2)[2]
    (tmp_path / "plain.inc").write_text(spheres + "cone { base 0 base_radius 1 cap y "
                                        "cap_radius 0 }\n", encoding="utf-8")
    (tmp_path / "named.inc").write_text("material later { pigment rgb 0.5 }\n" + spheres
                                        + "box { corner1 0 corner2 1 material later }\n",
                                        encoding="utf-8")
    camera = "camera { location <0, 2, -9> look_at 0 }\n"
    scenes = {"twice": camera + 'include "plain.inc"\ninclude "plain.inc"\n',
              "named": camera + 'include "named.inc"\nsphere { center 0 radius 1 '
                                'material later }\n',
              "named twice": camera + 'include "named.inc"\ninclude "named.inc"\n'}
    built = {}
    for name, text in scenes.items():
        path = tmp_path / (name.replace(" ", "_") + ".scene")
        path.write_text(text, encoding="utf-8")
        with monkeypatch.context() as m:
            general_only(m)
            general = _built(path)
        built[name] = fast = _built(path)
        assert fast == general, name
    assert built["named twice"][0] == "errors"  # (`later` defined twice)
    scene = build.build_file(tmp_path / "twice.scene")
    kinds = [type(p).__name__ for p in scene.objects.parts]
    assert kinds == ["SphereRun", "Object", "SphereRun", "Object"] and \
        isinstance(scene.objects.parts[0], SphereRun)


def _built(path):
    try:
        return dump(build.build_file(path))
    except SceneError as e:
        return ("errors", tuple((str(d.pos), d.message, d.source_line) for d in e.diagnostics))


def test_an_included_file_streams_its_named_objects_fast(tmp_path, monkeypatch):
    """An included file runs as the main file does, the first time: its objects that name a
    material defined before them (in it, or in the file that includes it) are read by the
    fast path, and the scene, positions and errors are those of a build from whole parses
    (`stream=False`)."""
    body = "".join(f"box {{ corner1 -0.5 corner2 0.5 material {'mA' if i % 2 else 'mB'} "
                   f"scale {0.1 + i * 1e-3:.4f} rotate <{i % 360}, 30, 0> "
                   f"translate <{i * 0.01:.2f}, 0, {-i * 0.02:.2f}> }}\n" for i in range(300))
    (tmp_path / "body.inc").write_text("material mB { pigment rgb 0.5 }\n" + body)
    main = ("camera { location <0, 2, -9> look_at 0 }\nmaterial mA { pigment rgb 1 }\n"
            'include "body.inc"\n')
    variants = {"ok": main,
                "twice": main + 'include "body.inc"\n',  # (mB defined twice: errors)
                "after": main + "sphere { center 0 radius -1 }\n"}
    counter = {True: 0, False: 0}
    real = build._Builder.literal

    def counting(self, *args):
        got = real(self, *args)
        counter[got is not None] += len(got[0]) if got is not None else 1
        return got
    for name, text in variants.items():
        path = tmp_path / f"{name}.scene"
        path.write_text(text)
        with monkeypatch.context() as m:
            m.setattr(build._Builder, "literal", counting)
            fast = _built(path)
        try:
            whole = dump(build._Builder(str(path)).build(text))
        except SceneError as e:
            whole = ("errors", tuple((str(d.pos), d.message, d.source_line)
                                     for d in e.diagnostics))
        assert fast == whole, name
        if name == "ok":
            assert counter[True] >= 300  # (the included boxes, read fast)
    assert _built(tmp_path / "twice.scene")[0] == "errors"


def test_a_syntax_error_in_an_included_file_is_reported_as_from_a_whole_parse(tmp_path):
    """A stream that stops (a syntax error in the included file, before or after a fatal
    error) builds again from whole parses: the same diagnostics as that build."""
    line = "sphere { center 0 radius 1 material m }\n"
    too_many = 'include "leaf.inc"\n' * (build.MAX_INCLUDES + 1)  # (a fatal error)
    cases = {"plain": line * 5 + "sphere { center 0 radius }\n" + line,
             "after a stop": line * 3 + too_many + "sphere { radius ]\n",
             "a stop alone": line * 3 + too_many + line}
    for name, inc in cases.items():
        folder = tmp_path / name.replace(" ", "_")
        folder.mkdir()
        (folder / "body.inc").write_text(inc)
        (folder / "leaf.inc").write_text("// nothing\n")
        text = "material m { pigment rgb 1 }\ninclude \"body.inc\"\n"
        (folder / "s.scene").write_text(text)
        got = _built(folder / "s.scene")
        try:
            build._Builder(str(folder / "s.scene")).build(text)
            raise AssertionError("no error")
        except SceneError as e:
            whole = ("errors", tuple((str(d.pos), d.message, d.source_line)
                                     for d in e.diagnostics))
        assert got == whole and got[0] == "errors", name
