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
