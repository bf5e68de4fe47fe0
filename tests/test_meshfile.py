"""Mesh files (lang/meshfile.py): OBJ and PLY read into arrays, every real model with its
known counts, malformed files each with a clear error naming the file and the place, and
file meshes through check, render and the POV-Ray translation."""

from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import lang
from lang import meshfile
from lang.errors import SceneError

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "meshes"
needs_models = pytest.mark.skipif(not SHARED.is_dir(), reason=f"the public test models are "
                                  f"not here ({SHARED} is absent)")

# name: (vertices, triangles) as read; counts from the models' README (faces: polygons)
MODELS = {"suzanne.obj": (507, 968), "cow.obj": (2903, 5804), "spot.obj": (2930, 5856),
          "teapot.obj": (3644, 6320), "stanford-bunny.obj": (35947, 69451),
          "nefertiti.obj": (49971, 99938), "igea.ply": (134345, None)}


@needs_models
@pytest.mark.parametrize("name", sorted(MODELS))
def test_every_public_model_loads_with_its_counts(name):
    m = meshfile.load(str(SHARED / name))
    nv, nt = MODELS[name]
    assert m.vertices.shape == (nv, 3) and np.all(np.isfinite(m.vertices))
    if nt is not None:
        assert len(m.faces) + m.dropped == nt
    assert m.faces.min() >= 0 and m.faces.max() < nv
    if name == "igea.ply":  # one tristrips element: about two triangles a vertex
        assert 2 * nv * 0.9 < len(m.faces) + m.dropped < 2 * nv * 1.1
    if name == "suzanne.obj":  # 500 polygons, mostly quads, split into fans
        assert m.normals is not None and m.normal_faces.shape == m.faces.shape


def test_polygons_become_fans_and_negative_indices_count_back(tmp_path):
    p = tmp_path / "quad.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf -4 -3 -2 -1\n")
    m = meshfile.load(str(p))
    assert m.faces.tolist() == [[0, 1, 2], [0, 2, 3]] and m.normals is None


def test_strips_alternate_their_winding_and_restart_at_minus_one(tmp_path):
    p = tmp_path / "strip.ply"
    verts = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (0, 2, 0), (1, 2, 0)]
    strip = [0, 1, 2, 3, -1, 2, 3, 4, 5]
    head = ("ply\nformat binary_little_endian 1.0\nelement vertex 6\nproperty float x\n"
            "property float y\nproperty float z\nelement tristrips 1\n"
            "property list int int vertex_indices\nend_header\n").encode()
    body = b"".join(struct.pack("<3f", *v) for v in verts)
    body += struct.pack("<i", len(strip)) + struct.pack(f"<{len(strip)}i", *strip)
    p.write_bytes(head + body)
    m = meshfile.load(str(p))
    assert m.faces.tolist() == [[0, 1, 2], [2, 1, 3], [2, 3, 4], [4, 3, 5]]
    n = np.cross(m.vertices[m.faces[:, 1]] - m.vertices[m.faces[:, 0]],
                 m.vertices[m.faces[:, 2]] - m.vertices[m.faces[:, 0]])
    assert np.all(n[:, 2] > 0)  # all facing the same way


def test_ascii_and_big_endian_ply_read_the_same(tmp_path):
    verts = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    head = ("ply\nformat {}\nelement vertex 4\nproperty double x\nproperty double y\n"
            "property double z\nelement face 4\nproperty list uchar uint vertex_indices\n"
            "end_header\n")
    a = tmp_path / "a.ply"
    a.write_text(head.format("ascii 1.0") + "".join(f"{x} {y} {z}\n" for x, y, z in verts)
                 + "".join(f"3 {i} {j} {k}\n" for i, j, k in faces))
    b = tmp_path / "b.ply"
    b.write_bytes(head.format("binary_big_endian 1.0").encode()
                  + b"".join(struct.pack(">3d", *v) for v in verts)
                  + b"".join(struct.pack(">B3I", 3, *f) for f in faces))
    ma, mb = meshfile.load(str(a)), meshfile.load(str(b))
    assert np.array_equal(ma.vertices, mb.vertices) and ma.faces.tolist() == [list(f) for f in faces]
    assert np.array_equal(ma.faces, mb.faces)


def _ply(fmt="binary_little_endian", n_vert=3, body=None, props=("x", "y", "z"),
         faces="element face 1\nproperty list uchar int vertex_indices\n"):
    head = (f"ply\nformat {fmt} 1.0\nelement vertex {n_vert}\n"
            + "".join(f"property float {c}\n" for c in props) + faces + "end_header\n")
    if body is None:
        body = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<B3i", 3, 0, 1, 2)
    return head.encode() + body


# Malformed files: (file name, content, what the message must say)
MALFORMED = [
    ("zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "zero.obj:4: face vertex index 0 is out of range"),
    ("far.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "far.obj:4: face vertex index 9 is out of range (3 vertices so far)"),
    ("back.obj", "v 0 0 0\nf -1 -2 -3\n", "back.obj:2: face vertex index -2 is out of range"),
    ("word.obj", "v 0 zero 0\n", "word.obj:1: 'v' coordinates must be numbers"),
    ("short.obj", "v 0 0\n", "short.obj:1: 'v' needs three coordinates"),
    ("nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "vertex 1 has a coordinate that is not a finite number"),
    ("inf.obj", "v 0 0 0\nv 1e999 0 0\nv 0 1 0\nf 1 2 3\n", "vertex 2 has a coordinate that is not a finite number"),
    ("two.obj", "v 0 0 0\nv 1 0 0\nf 1 2\n", "two.obj:3: a face needs at least three vertices"),
    ("noface.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "'noface.obj' has no faces"),
    ("empty.obj", "# nothing\n", "'empty.obj' has no vertices"),
    ("flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "'flat.obj' has no triangles (1 degenerate ones dropped)"),
    ("binary.obj", b"v 0 0 0\n\xff\xfe\x00garbage", "binary.obj:2: not a text OBJ file"),
    ("stray.obj", "v 0 0 0\n<html>\n", "stray.obj:2: not an OBJ statement"),
    ("badindex.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "badindex.obj:4: a face vertex index must be an integer, got 'x'"),
    ("noheader.ply", b"not a ply file", "'noheader.ply' is not a PLY file"),
    ("format.ply", _ply(fmt="binary_middle_endian"), "unknown PLY format 'binary_middle_endian'"),
    ("cut.ply", _ply()[:-20], "vertex data is truncated"),
    ("cutface.ply", _ply()[:-5], "face 0: the data is truncated"),
    ("range.ply", _ply(body=struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<B3i", 3, 0, 1, 7)),
     "face 0: vertex index 7 is out of range (3 vertices)"),
    ("noxyz.ply", _ply(props=("x", "y", "w")), "the vertex element has no x, y, z"),
    ("type.ply", _ply().replace(b"property float x", b"property quad x"), "a PLY property this reader does not know"),
    ("ascii.ply", _ply(fmt="ascii", body=b"0 0 0\n1 0 zero\n0 1 0\n3 0 1 2\n"), "vertex 1: 'z' is not a number"),
    ("twoface.ply", _ply(body=struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<B2i", 2, 0, 1)),
     "face 0 has 2 vertices (a face needs three)"),
]


@pytest.mark.parametrize("name,content,message", MALFORMED, ids=[m[0] for m in MALFORMED])
def test_a_malformed_file_gives_one_clear_error(tmp_path, name, content, message):
    p = tmp_path / name
    p.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(meshfile.MeshFileError) as e:
        meshfile.load(str(p))
    assert message in str(e.value), str(e.value)
    assert name in str(e.value)  # the file is named
    assert "\n" not in str(e.value)


def test_check_rejects_a_malformed_mesh_file_at_its_name(tmp_path):
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 5\n")
    scene = tmp_path / "s.scene"
    scene.write_text('camera { location <0, 0, -3> look_at 0 }\nlight point { location <0, 3, -3> }\n'
                     'mesh { file "bad.obj" }\n')
    for cmd in ("check", "render"):
        extra = ["-o", str(tmp_path / "a.png")] if cmd == "render" else []
        r = subprocess.run([sys.executable, "-m", "lang.cli", cmd, str(scene), *extra],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 1, r.stderr
        assert r.stderr.splitlines()[0] == (f"{scene}:3:13: bad.obj:4: face vertex index 5 is "
                                            "out of range (3 vertices so far)"), r.stderr
        assert "Traceback" not in r.stderr
    assert not (tmp_path / "a.png").exists()


TETRA = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
TETRA_FACES = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def _scene(shape_block: str) -> str:
    return ("settings { image 40 30 }\ncamera { location <1.5, 1.2, -2.5> look_at <0.3, 0.3, 0.3> }\n"
            "light point { location <3, 4, -3> }\n"
            f"{shape_block}\n")


def test_a_file_mesh_renders_as_the_same_inline_mesh(tmp_path):
    from renderer import render
    (tmp_path / "t.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in TETRA)
                                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n"
                                              for a, b, c in TETRA_FACES))
    material = "material { pigment rgb <0.8, 0.5, 0.3> finish { phong 0.4 } }"
    (tmp_path / "file.scene").write_text(_scene(f'mesh {{ file "t.obj" flat {material} }}'))
    verts = ", ".join(f"<{x}, {y}, {z}>" for x, y, z in TETRA)
    faces = ", ".join(f"<{a}, {b}, {c}>" for a, b, c in TETRA_FACES)
    (tmp_path / "inline.scene").write_text(
        _scene(f"mesh {{ vertices {{ {verts} }} faces {{ {faces} }} {material} }}"))
    a = render(tmp_path / "file.scene", kernel="all")
    b = render(tmp_path / "inline.scene", kernel="all")
    assert np.array_equal(a.rgb, b.rgb) and a.rgb.max() > 0.1
    assert np.array_equal(a.object_ids, b.object_ids)


def test_file_meshes_are_smooth_unless_flat(tmp_path):
    (tmp_path / "t.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in TETRA)
                                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n"
                                              for a, b, c in TETRA_FACES))
    smooth = lang.parse_text(_scene('mesh { file "t.obj" }'), str(tmp_path / "s.scene"))
    flat = lang.parse_text(_scene('mesh { file "t.obj" flat }'), str(tmp_path / "s.scene"))
    v, f, n, nf = meshfile.triangles(smooth.objects[0].shape)
    assert n is not None and np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert np.allclose(n[0], -np.ones(3) / np.sqrt(3))  # the corner at the origin: outward
    assert meshfile.triangles(flat.objects[0].shape)[2] is None
    from lang.fmt import format_scene
    assert "flat" in format_scene(flat) and "flat" not in format_scene(smooth)


def test_an_unknown_suffix_is_refused(tmp_path):
    (tmp_path / "t.stl").write_text("solid x\n")
    with pytest.raises(SceneError, match=r"mesh file 't.stl': unknown format \(expected one "
                                         r"of \.obj, \.ply\)"):
        lang.parse_text(_scene('mesh { file "t.stl" }'), str(tmp_path / "s.scene"))


@needs_models
@pytest.mark.skipif(__import__("shutil").which("povray") is None,
                    reason="POV-Ray 3.7 is not installed (apt-get install -y povray)")
@pytest.mark.parametrize("name,camera", [
    ("stanford-bunny.obj", "location <-0.05, 0.17, 0.35> look_at <-0.02, 0.1, 0> angle 40"),
    ("suzanne.obj", "location <-2.5, 1.3, -2.5> look_at <-2.5, 1.25, 4.1> angle 40"),
])
def test_a_real_model_agrees_with_povray_as_mesh2(tmp_path, name, camera):
    """The model as we render it and as POV-Ray renders our mesh2 translation: the
    validation limits of docs/validation.md (renderer.compare's defaults)."""
    from renderer import render
    from renderer.compare import compare
    from renderer.povray import povray_image
    text = (f"settings {{ image 96 72 }}\ncamera {{ {camera} }}\n"
            "light point { location <1, 2, 2> }\nlight point { location <-2, 1, -3> color 0.4 }\n"
            f'mesh {{ file "{SHARED / name}" material {{ pigment rgb <0.9, 0.8, 0.6> '
            "finish { phong 0.3 } } }\n")
    scene = lang.parse_text(text, str(tmp_path / "m.scene"))
    ours = render(scene, kernel="all")
    pov = povray_image(scene)
    result = compare(pov.image.rgb, ours.rgb, ours.object_ids)
    assert result.passed, result.failures
    assert ours.rgb.max() > 0.2 and np.mean(ours.object_ids == 0) > 0.1  # the model is seen


# The plain OBJ fast path (numpy over the bytes) reads what the line by line reader reads,
# and leaves everything else to it: each text below gives the same arrays or the same error
# both ways.
PLAIN_CASES = {
    "plain": "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\n",
    "no final newline": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3",
    "crlf, tabs, comments, groups": "# a\r\nv\t0 0 0\r\nv 1\t0 0\r\nv 0 1 0 \r\n\r\n"
                                    "o thing\r\ng a b\r\ns off\r\nusemtl m\r\nf 1 2 3\r\n",
    "four coordinates": "v 0 0 0 1\nv 1 0 0 1\nv 0 1 0 1\nf 1 2 3\n",
    "two coordinates": "v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "slashes": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n",
    "a quad": "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n",
    "negative": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n",
    "a vertex after a face": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nv 0 0 1\nf 1 3 4\n",
    "out of range": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
    "index zero": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
    "leading blank": "v 0 0 0\n v 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "underscores": "v 1_0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "not a number": "v x 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "huge": "v 1e999 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "form feed": "v 0 0 0\x0cv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "unknown statement": "v 0 0 0\nv 1 0 0\nv 0 1 0\nbogus 1\nf 1 2 3\n",
    "texture coordinates": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1 2 3\n",
    "a face index with a sign": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf +1 2 3\n",
    "a lone carriage return": "# a\rv 9 9 9\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "a lone carriage return before faces": "v 0 0 0\nv 1 0 0\nv 0 1 0\n# x\rf 1 2 2\nf 1 2 3\n",
}

# Texts of one block of vertices and one of faces, the form the block reader
# (_read_obj_blocks) takes, and near misses of it that it must leave to the others.
BLOCK = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\n"
BLOCK_CASES = {
    "blocks": BLOCK,
    "a header and blank lines": "####\n# made by hand\n\n" + BLOCK.replace("f 1 2", "\n# 2 faces\n\nf 1 2", 1) + "\n",
    "groups around the blocks": "o a\ng b\n" + BLOCK.replace("f 1 2", "s off\nusemtl m\nf 1 2", 1),
    "exponents and signs": "v -1e-3 +2.5E2 .5\nv 1. 0 -0\nv 0 1 0\nf 1 2 3\n",
    "two blanks in a row": BLOCK.replace("v 1 0 0", "v 1  0 0"),
    "two tokens and two blanks": BLOCK.replace("v 1 0 0", "v 1  0"),
    "a blank at a line's end": BLOCK.replace("v 1 0 0", "v 1 0 0 "),
    "two tokens and a blank at the end": BLOCK.replace("v 1 0 0", "v 1 0 "),
    "a token of two numbers": BLOCK.replace("v 1 0 0", "v 1-2 0"),
    "a token that is no number": BLOCK.replace("v 1 0 0", "v 1 e 0"),
    "a dot for a number": BLOCK.replace("v 1 0 0", "v 1 . 0"),
    "a comment inside the vertices": BLOCK.replace("v 1 0 0", "# c\nv 1 0 0"),
    "a blank line inside the faces": BLOCK.replace("f 1 3 4", "\nf 1 3 4"),
    "a face before the vertices": "f 1 2 3\n" + BLOCK,
    "a vertex after the faces": BLOCK + "v 1 1 1\n",
    "a letter glued to its token": BLOCK.replace("v 1 0 0", "v1 0 0"),
    "four tokens": BLOCK.replace("v 1 0 0", "v 1 0 0 1"),
    "a tab": BLOCK.replace("v 1 0 0", "v\t1 0 0"),
    "crlf": BLOCK.replace("\n", "\r\n"),
    "an unknown line between": BLOCK.replace("f 1 2", "bogus\nf 1 2", 1),
    "an index past the end": BLOCK.replace("f 1 3 4", "f 1 3 5"),
    "an index of zero": BLOCK.replace("f 1 3 4", "f 0 3 4"),
    "a huge index": BLOCK.replace("f 1 3 4", "f 1 3 99999999999999999999999"),
    "a huge coordinate": BLOCK.replace("v 1 0 0", "v 1e999 0 0"),
    "no faces": BLOCK.split("f")[0],
    "no final newline": BLOCK[:-1],
}
TAKEN_AS_BLOCKS = ("blocks", "a header and blank lines", "groups around the blocks",
                   "exponents and signs", "no final newline", "a huge coordinate")


def _read_both(data: bytes):
    def attempt(read):
        try:
            return [None if x is None else np.asarray(x) for x in read()]
        except meshfile.MeshFileError as e:
            return str(e)
    return (attempt(lambda: meshfile._read_obj(data, "m.obj")),
            attempt(lambda: meshfile._read_obj_lines(data.decode(), "m.obj")))


@pytest.mark.parametrize("name", sorted(PLAIN_CASES) + sorted(BLOCK_CASES))
def test_the_plain_obj_reader_reads_what_the_line_reader_reads(name):
    fast, lines = _read_both({**PLAIN_CASES, **BLOCK_CASES}[name].encode())
    if isinstance(lines, str):
        assert fast == lines
    else:
        assert not isinstance(fast, str)
        assert all((a is None and b is None) or np.array_equal(a, b)
                   for a, b in zip(fast, lines))


def test_the_plain_obj_reader_takes_plain_files():
    """(The cases above would pass with every file sent to the line reader.)"""
    for name in ("plain", "no final newline", "crlf, tabs, comments, groups"):
        assert meshfile._read_obj_plain(PLAIN_CASES[name].encode()) is not None, name
    for name in ("slashes", "a quad", "negative", "a vertex after a face", "leading blank"):
        assert meshfile._read_obj_plain(PLAIN_CASES[name].encode()) is None, name


def test_the_block_reader_takes_blocks_and_leaves_the_rest():
    """(The cases above would pass with every file sent to the plain reader.)"""
    for name, text in BLOCK_CASES.items():
        taken = meshfile._read_obj_blocks(text.encode()) is not None
        assert taken == (name in TAKEN_AS_BLOCKS), name
    for name in ("plain", "no final newline"):
        assert meshfile._read_obj_blocks(PLAIN_CASES[name].encode()) is not None, name


def test_the_block_reader_reads_what_the_line_reader_reads_on_mutated_texts():
    """Random edits of block texts (characters of the form and of its near misses put in,
    taken out, doubled): whatever the block reader takes, the line reader reads the same."""
    rng = np.random.default_rng(7)
    alphabet = list("0123456789 \n.-+eEvf#\t") + ["\r\n", "  ", "1e", "g x"]
    base = "# head\n" + "".join(f"v {x:.3g} {y:.3g} {z:.3g}\n" for x, y, z in
                                 rng.normal(size=(6, 3))) + "f 1 2 3\nf 2 3 4\nf 4 5 6\n"
    taken = 0
    for _ in range(3000):
        text = base
        for _ in range(rng.integers(1, 4)):
            at = int(rng.integers(0, len(text)))
            edit = rng.integers(0, 3)
            if edit == 0:
                text = text[:at] + alphabet[rng.integers(0, len(alphabet))] + text[at:]
            elif edit == 1:
                text = text[:at] + text[at + 1:]
            else:
                text = text[:at] + text[at:at + 3] + text[at:]
        got = meshfile._read_obj_blocks(text.encode())
        if got is None:
            continue
        taken += 1
        lines = meshfile._read_obj_lines(text, "m.obj")
        assert all((a is None and b is None) or np.array_equal(a, b)
                   for a, b in zip(got, lines)), repr(text)
    assert taken > 300  # the edits leave many texts of the block form


@needs_models
@pytest.mark.parametrize("name", ["cow.obj", "nefertiti.obj", "stanford-bunny.obj",
                                  "teapot.obj"])
def test_the_block_reader_takes_the_plain_models(name):
    data = (SHARED / name).read_bytes()
    got = meshfile._read_obj_blocks(data)
    assert got is not None
    lines = meshfile._read_obj_lines(data.decode(), name)
    assert all(np.array_equal(a, b) for a, b in zip(got[:2], lines[:2]))


@needs_models
@pytest.mark.parametrize("name", [n for n in sorted(MODELS) if n.endswith(".obj")])
def test_the_plain_obj_reader_reads_the_models_like_the_line_reader(name):
    data = (SHARED / name).read_bytes()
    fast, lines = _read_both(data)
    assert all((a is None and b is None) or np.array_equal(a, b) for a, b in zip(fast, lines))


def test_check_counts_a_file_mesh_s_triangles(tmp_path):
    (tmp_path / "quad.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    (tmp_path / "s.scene").write_text('mesh { file "quad.obj" }\n'
                                      "mesh { vertices { <0, 0, 0>, <1, 0, 0>, <0, 1, 0> } "
                                      "faces { <0, 1, 2> } }\n")
    from lang.summary import summarize
    text = summarize(lang.parse_file(tmp_path / "s.scene"))
    assert "2 (2 mesh), 3 mesh triangles" in text  # the file's two and the inline one


def test_degenerate_triangles_are_those_of_zero_cross_product():
    """The chunked test drops exactly the triangles np.cross and np.linalg.norm find of no
    area, or with a repeated corner, at scales where squares underflow or overflow."""
    rng = np.random.default_rng(3)
    for scale in (1.0, 1e-160, 1e-200, 1e155, 1e160, 1e300):
        v = rng.normal(size=(300, 3)) * scale
        v[::7] = v[1::7]              # coinciding corners
        v[3] = 2 * v[2] - v[1]        # three on a line
        faces = rng.integers(0, 300, (3 * meshfile._CHUNK // 2, 3))
        faces[::13, 1] = faces[::13, 0]
        faces[::17] = (1, 2, 3)
        a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
        with np.errstate(over="ignore", invalid="ignore"):
            area = np.linalg.norm(np.cross(b - a, c - a), axis=1)
        expected = ((faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2])
                    | (faces[:, 0] == faces[:, 2]) | ~(area > 0))
        assert np.array_equal(meshfile._degenerate(v, faces), expected), scale
        assert 0 < expected.sum() < len(faces) or scale != 1.0


def test_vertex_normals_are_the_area_weighted_sums_of_face_normals():
    """The chunked cross products and bincount sums give, bit for bit, what np.cross and
    np.add.at give, corner by corner."""
    rng = np.random.default_rng(5)
    for scale in (1.0, 1e-100, 1e50):
        v = rng.normal(size=(400, 3)) * scale
        faces = rng.integers(0, 400, (3 * meshfile._CHUNK // 2, 3))
        fn = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
        acc = np.zeros((len(v), 3))
        for k in range(3):
            np.add.at(acc, faces[:, k], fn)
        length = np.linalg.norm(acc, axis=1)
        acc[length == 0] = (0.0, 1.0, 0.0)
        expected = acc / np.where(length > 0, length, 1.0)[:, None]
        assert meshfile.vertex_normals(v, faces).tobytes() == expected.tobytes(), scale
