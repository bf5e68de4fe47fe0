"""Every example parses, validates, and survives the canonical-format round trip."""

import json
from pathlib import Path

import pytest

import lang
from lang.fmt import format_scene
from lang.irjson import to_json

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.scene"))


def test_there_are_at_least_eight_examples():
    assert len(EXAMPLES) >= 8


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_round_trips(path, tmp_path):
    scene = lang.parse_file(path)
    assert scene.objects or scene.lights or scene.materials, "an example that defines nothing"
    text = format_scene(scene)
    again_path = tmp_path / path.name
    again_path.write_text(text)
    again = lang.parse_file(again_path)
    assert again == scene
    assert format_scene(again).splitlines()[1:] == text.splitlines()[1:]
    assert json.loads(to_json(again))["type"] == "Scene"


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_starts_with_a_comment_saying_what_it_shows(path):
    assert path.read_text().lstrip().startswith("//")


def test_every_shape_kind_round_trips_with_values_off_their_defaults():
    """fmt writes most kinds from their IR fields alone (lang/fmt.py `_shape_params`): each
    kind, with every optional parameter set, parses back to an equal IR."""
    text = """camera { location <0, 1, -5> look_at 0 }
light point { location <2, 5, -3> }
sphere { center <0.1, 0.2, 0.3> radius 0.7 }
plane { normal <0, 1, 0> offset -0.25 }
box { corner1 <-1, -1, -1> corner2 <1, 2, 3> }
cylinder { base <0, 0, 0> cap <0, 1.5, 0> radius 0.3 open on }
cone { base <0, 0, 0> base_radius 0.5 cap <0, 1, 0> cap_radius 0.1 open on }
disc { center <1, 0, 0> normal <0, 0, 1> radius 2 hole_radius 0.5 }
torus { major 1.5 minor 0.25 }
triangle { corners <0, 0, 0>, <1, 0, 0>, <0, 1, 0> }
prism { height1 0 height2 1 points { <0, 0>, <1, 0>, <0, 1>, <0, 0> } conic_sweep open }
"""
    scene = lang.parse_text(text)
    out = format_scene(scene)
    assert lang.parse_text(out) == scene
    assert "open on" in out and "hole_radius 0.5" in out


NEW_KIND = """
import dataclasses
import lang.ir as ir

@dataclasses.dataclass(frozen=True, slots=True)
class Blob:
    center: tuple
    size: float
    open: bool = False
    pos: ir.Pos = ir._pos()

ir.SHAPE_PARAMS["blob"] = {"center": ir.ONE, "size": ir.ONE, "open": ir.FLAG}
ir.PRIMITIVE_KINDS += ("blob",)
ir._KIND_OF[Blob] = "blob"

from lang import build

def shape_blob(self, b):
    ps = self.params(b, ("center", "size", "open"))
    self.require(b, ps, ("center", "size"))
    return Blob(self.vec3(ps["center"]), self.number(ps["size"], lo=0.0, lo_open=True),
                self.flag(ps["open"]) if "open" in ps else False, pos=b.pos)

build._Builder.shape_blob = shape_blob

import lang
from lang.features import scene_features
from lang.fmt import format_scene
scene = lang.parse_text("blob { center <1, 2, 3> size 2 open on translate x }")
assert lang.parse_text(format_scene(scene)) == scene, format_scene(scene)
assert scene.objects[0].shape == Blob((1.0, 2.0, 3.0), 2.0, True)
assert scene_features(scene) == {"blob", "transform"}
try:
    lang.parse_text("blob { center 0 sise 2 }")
except lang.SceneError as e:
    print(e)
"""


def test_a_new_kind_needs_only_its_dataclass_table_entry_and_builder():
    """The README's checklist for a primitive, on the language side: a dataclass, its
    keywords in lang/ir.py SHAPE_PARAMS and `_KIND_OF`, and a `shape_<kind>` builder. The
    grammar, the fast reader, fmt, the feature names and the errors follow (a fresh
    interpreter: the table is read as the modules load)."""
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-c", NEW_KIND], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("<string>:1:17: unknown parameter 'sise' in blob; did you mean "
                               "'size'?"), r.stdout


def test_the_kind_tables_agree():
    from lang.build import LIGHT_PARAMS
    from lang.ir import _KIND_OF, LIGHT_KINDS, LIGHT_SYNTAX, PRIMITIVE_KINDS, SHAPE_PARAMS
    assert sorted(_KIND_OF.values()) == sorted(PRIMITIVE_KINDS) == sorted(SHAPE_PARAMS)
    assert sorted(LIGHT_PARAMS) == sorted(LIGHT_KINDS)
    # every keyword the grammar takes in a light is some kind's (colour: color's spelling)
    assert {w for names in LIGHT_PARAMS.values() for w in names} | {"colour"} == set(LIGHT_SYNTAX)
