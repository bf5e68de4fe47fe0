"""Instanced meshes: a mesh placed more than once at the top level is packed once, in its own
space under a hierarchy of its own, and each placement moves rays into that space
(renderer/pack.py `mesh_instance`, renderer/kernel/traverse.py `instance_walk`). The
image must be the one the expanded scene gives (each placement's triangles moved into world
space), the limits must count the triangles once, and POV-Ray gets the mesh once."""

from pathlib import Path

import numpy as np
import pytest

import lang
import renderer
from lang.errors import SceneError
from renderer import pack as P

ROOT = Path(__file__).parent.parent
SCENE = ROOT / "goldens" / "instances.scene"
RENDER = {"kernel": "all"}  # the suite's one all-features kernel


def render_both(scene, w=96, h=72, threads=None):
    """(instanced, expanded) renders of a scene."""
    a = renderer.render(scene, width=w, height=h, threads=threads, **RENDER)
    old = P.INSTANCE_FROM
    P.INSTANCE_FROM = 10 ** 9
    try:
        b = renderer.render(scene, width=w, height=h, threads=threads, **RENDER)
    finally:
        P.INSTANCE_FROM = old
    return a, b


def assert_same(a, b):
    # Rays moved into the mesh's space round differently from vertices moved into the
    # world's: float64 rounding, far below the float32 of the images.
    assert np.abs(a.rgb - b.rgb).max() <= 1e-6
    assert np.array_equal(a.alpha, b.alpha)
    assert np.array_equal(a.object_ids, b.object_ids)


@pytest.mark.parametrize("threads", [1, 2])
def test_instanced_render_is_the_expanded_render(threads):
    """Opaque, reflective, glass (refraction; shadows through an instance), a pattern that
    moves with its placement, `inverse`; on one thread and two (each its own slots)."""
    scene = lang.parse_file(SCENE)
    a, b = render_both(scene, threads=threads)
    assert_same(a, b)
    assert (a.object_ids >= 1).sum() > 500  # the gems are in view (object 0 is the floor)


def test_ordered_shadows_through_instances():
    """A glass instance with an interior fade: shadow rays visit their crossings in order
    (closest hits on the shadow slot) and must still give the expanded scene's image."""
    text = SCENE.read_text().replace("interior { ior 1.5 }",
                                     "interior { ior 1.5 fade_distance 0.4 fade_power 2 "
                                     "fade_color rgb <0.2, 0.6, 0.3> }")
    assert "fade_distance" in text
    scene = lang.parse_text(text, str(SCENE))
    S = P.pack(scene, 96, 72)
    assert S.settings[P.S_ORDERED_SHADOWS] == 1.0
    assert_same(*render_both(scene))


def _grid_mesh(n):
    """An n x n grid of squares (2 n^2 triangles) in the xz plane, as scene text."""
    verts = ", ".join(f"<{i / n}, 0, {j / n}>" for j in range(n + 1) for i in range(n + 1))
    faces = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            faces += [f"<{a}, {a + 1}, {a + n + 1}>", f"<{a + 1}, {a + n + 2}, {a + n + 1}>"]
    return f"mesh {{ vertices {{ {verts} }} faces {{ {', '.join(faces)} }} }}"


def _scene(body):
    return ("camera { location <0, 3, -4> look_at <0, 0, 0> }\n"
            "light point { location <2, 5, -3> color rgb 1 }\n" + body)


def test_pack_shares_the_triangles():
    uses = "\n".join(f"use tile {{ rotate <0, {7 * k}, 0> translate <{k % 10}, 0, {k // 10}> }}"
                     for k in range(50))
    S = P.pack(lang.parse_text(_scene(f"object tile = {_grid_mesh(4)}\n{uses}\n")), 32, 24)
    kinds = S.item_i[:, 0]
    assert (kinds == P.ITEM_INSTANCE).sum() == 50 and len(kinds) == 50
    assert len(S.prim_f) == 32 + 50 + 2 * P.SLOT_THREADS  # the triangles once
    inst = S.item_i[:, 1]
    roots = S.prim_i[inst, P.I_NODE]
    assert len(set(roots.tolist())) == 1 and roots[0] > 0  # one tree, after the top level's
    # The mesh's tree lists its triangles (0 .. 31), not items.
    r = roots[0]
    leaves = S.bvh_i[r:, 1] > 0
    listed = np.concatenate([S.bvh_items[a:a + n] for a, n in S.bvh_i[r:][leaves][:, :2]])
    assert sorted(listed.tolist()) == list(range(32))


def test_one_placement_is_not_instanced():
    S = P.pack(lang.parse_text(_scene(f"object tile = {_grid_mesh(2)}\nuse tile {{ }}\n")),
               32, 24)
    assert not np.any(S.item_i[:, 0] == P.ITEM_INSTANCE)
    assert S.settings[P.S_SLOTS] == -1 and len(S.prim_f) == 8


def test_each_scratch_takes_its_own_slots():
    S = P.pack(lang.parse_text(_scene(f"object tile = {_grid_mesh(2)}\n"
                                      "use tile { }\nuse tile { translate x }\n")), 32, 24)
    from renderer.kernel import make_work
    from renderer.kernel.scratch import SHADOW_CACHE_AT, SLOTS_AT, W_BVH_STACK
    first = int(S.settings[P.S_SLOTS])
    rows = [tuple(make_work(S, 0)[W_BVH_STACK][SLOTS_AT:SHADOW_CACHE_AT].tolist())
            for _ in range(4)]
    assert len(set(rows)) == 4
    for a, b in rows:
        assert first <= a < len(S.prim_f) and b == a + 1


def test_limit_counts_an_instanced_mesh_once(monkeypatch):
    """With the limit at 1,000: three placements of a 512-triangle mesh (1,536 expanded)
    count 515 at the top level and in a union (instanced), but not in a merge, which the
    renderer expands; three distinct meshes count each."""
    import lang.build
    monkeypatch.setattr(lang.build, "MAX_EXPANDED_PRIMITIVES", 1000)
    uses = "\n".join(f"use tile {{ translate <{k}, 0, 0> }}" for k in range(3))
    head = _scene(f"object tile = {_grid_mesh(16)}\n")
    assert len(lang.parse_text(head + uses).objects) == 3
    assert len(lang.parse_text(head + "union {\n" + uses + "\n}\n").objects) == 1
    assert len(lang.parse_text(head + "group {\n" + uses + "\n}\nuse tile { }\n").objects) == 2
    with pytest.raises(SceneError, match="too many primitives"):
        lang.parse_text(head + "merge {\n" + uses + "\n}\n")
    distinct = "\n".join(_grid_mesh(16)[:-1] + f" translate <{k}, 0, 0> }}" for k in range(3))
    with pytest.raises(SceneError, match="too many primitives"):
        lang.parse_text(_scene(distinct))


def test_pov_declares_a_shared_mesh_once():
    from lang.pov import to_pov
    text, _ = to_pov(lang.parse_file(SCENE), 160, 120)
    assert text.count("mesh2") == 1
    assert text.count("#declare Mesh_1 = mesh2") == 1
    assert text.count("  Mesh_1\n") == 5


@pytest.mark.parametrize("body", [
    "object m = MESH }\nuse m { inverse }\nuse m { translate x inverse }\n",  # instanced
    "MESH inverse }\n",                                                       # baked
    "triangle { corners <-9, -9, 9>, <9, -9, 9>, <0, 9, 9> inverse }\n",
    "union { MESH inverse } sphere { center <5, 0, 0> radius 1 } }\n",
])
def test_inverse_gives_a_mesh_or_triangle_no_inside(body):
    """POV-Ray's Mesh::Inside (without inside_vector) and Triangle::Inside are false,
    inverted or not: a camera within an inverted mesh is in no interior (so its glass keeps
    its Fresnel reflections: goldens/instances.scene has such a mesh)."""
    mesh = _grid_mesh(2)[:-1] + " scale 20 translate <-10, -5, -10>"  # (open: MESH ... })
    S = P.pack(lang.parse_text(_scene(body.replace("MESH", mesh))), 32, 24)
    assert S.init_interiors[0] == 0


def test_check_says_how_many_distinct_meshes_are_placed():
    from lang.summary import summarize
    text = summarize(lang.parse_file(SCENE))
    assert "160 mesh triangles (1 distinct mesh of 32 triangles, placed 5 times)" in text


def test_meshes_of_one_file_are_one_mesh_and_fmt_keeps_the_scene_within_the_limit(tmp_path):
    """Each `mesh { file }` of the same file (and flag) is the same shape, so the renderer
    instances them as it does a `use`; and `fmt`, which writes every use of a mesh out as
    the mesh, gives a scene that counts as its source did (2,000 placements of a 512-triangle
    file: 1,024,000 triangles expanded, over the limit; 2,512 as placements of one mesh)."""
    from lang.fmt import format_scene
    n = 16
    lines = [f"v {i / n} 0 {j / n}" for j in range(n + 1) for i in range(n + 1)]
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i + 1
            lines += [f"f {a} {a + 1} {a + n + 1}", f"f {a + 1} {a + n + 2} {a + n + 1}"]
    (tmp_path / "grid.obj").write_text("\n".join(lines) + "\n")
    text = _scene("object g = mesh { file \"grid.obj\" }\n" + "\n".join(
        f"use g {{ translate <{k}, 0, 0> }}" for k in range(2000)))
    (tmp_path / "s.scene").write_text(text)
    scene = lang.parse_file(tmp_path / "s.scene")
    again = lang.parse_text(format_scene(scene), str(tmp_path / "f.scene"))
    assert again.objects == scene.objects
    assert len({id(o.shape) for o in again.objects}) == 1
    flat = lang.parse_text(_scene('mesh { file "grid.obj" }\nmesh { file "grid.obj" flat }\n'
                                  'mesh { file "grid.obj" }\n'), str(tmp_path / "t.scene"))
    shapes = [o.shape for o in flat.objects]
    assert shapes[0] is shapes[2] and shapes[0] is not shapes[1]
    S = P.pack(flat, 16, 12)
    assert (S.item_i[:, 0] == P.ITEM_INSTANCE).sum() == 2


# A named union of several kinds (a leaf with a transform of its own, one with its own
# opaque material, a nested union), placed five times: opaque, mirror, glass (refraction and
# shadows through it), a checker that moves with its placement, no_shadow. (The floor is
# just below the toys: faces that coincide with it would be a tie between two surfaces,
# which the order of the tests decides, and that order is not the copies'.)
UNION_SCENE = """
settings { image 96 72 background rgb <0.2, 0.3, 0.4> max_trace_level 6 }
camera { location <0, 3.5, -9> look_at <0, 0.8, 0> angle 55 }
light point { location <-4, 8, -6> color rgb 1 }
light point { location <5, 6, -3> color rgb 0.4 }
plane { normal y offset -0.01 material { pigment checker { rgb 0.8, rgb 0.45 } } }
object Toy = union {
  sphere { center <0, 1.1, 0> radius 0.45 }
  box { corner1 <-0.5, 0, -0.5> corner2 <0.5, 0.6, 0.5> rotate <0, 30, 0>
        material { pigment rgb <0.9, 0.8, 0.2> finish { phong 0.6 } } }
  cylinder { base <0, 0.62, 0> cap <0, 0.72, 0> radius 0.3 scale <1.2, 1, 0.8> }
  union { torus { major 0.35 minor 0.08 translate <0, 1.6, 0> }
          cone { base <0.6, 0, 0> base_radius 0.2 cap <0.6, 0.5, 0> cap_radius 0.05 } }
}
use Toy { translate <-3, 0, 0> material { pigment rgb <0.9, 0.3, 0.2> finish { phong 0.5 } } }
use Toy { rotate <0, 40, 0> translate <-1, 0, 1> material { pigment rgb 1 finish { reflection 0.7 diffuse 0.1 } } }
use Toy { scale 1.3 translate <1.2, 0, 0.5> material { pigment rgbf <1, 1, 1, 0.9>
          finish { ambient 0 diffuse 0 reflection { 0, 1 fresnel } } interior { ior 1.5 } } }
use Toy { rotate <20, 0, 10> translate <3.2, 0.3, -1> material { pigment checker { rgb <0.2, 0.2, 0.9>, rgb 1 scale 0.25 } } }
use Toy { scale <0.6, 1.4, 0.6> translate <0, 0, -2.5> no_shadow material { pigment rgb <0.3, 0.8, 0.4> } }
"""


@pytest.mark.parametrize("threads", [1, 2])
def test_a_named_union_is_instanced_and_renders_as_its_copies(threads):
    """Each placement of the union is one item over one set of primitives in its own
    space (the leaves' transforms composed with the placement's when hit): 5 items and 5
    + 1 primitive rows where the copies take 5 x 5 + 1. The image is the copies' (equal
    here to the last bit)."""
    scene = lang.parse_text(UNION_SCENE, "toys.scene")
    S = P.pack(scene)
    assert (S.item_i[:, 0] == P.ITEM_INSTANCE).sum() == 5
    assert S.prim_f.shape[0] == 5 + 5 + 1 + 2 * P.SLOT_THREADS
    a, b = render_both(scene, threads=threads)
    assert_same(a, b)
    assert {1, 2, 3, 4, 5} <= set(np.unique(a.object_ids).tolist())  # every placement in view


@pytest.mark.parametrize("child", [
    "sphere { center <0, 1, 0> radius 0.3 material { pigment rgbf <1, 1, 1, 0.5> } }",
    "sphere { center <0, 1, 0> radius 0.3 material { pigment checker { rgb 1, rgb 0 } } }",
    "sphere { center <0, 1, 0> radius 0.3 material { finish { reflection { 0, 1 fresnel } } } }",
    "sphere { center <0, 1, 0> radius 0.3 no_shadow }",
    "sphere { center <0, 1, 0> radius 0.3 inverse }",
    "plane { normal y offset 3 }",
    "difference { box { corner1 <0, 0, 0> corner2 <1, 1, 1> } sphere { center <0, 1, 0> radius 0.5 } }",
    "prism { height1 0 height2 1 points { <0, 0>, <1, 0>, <0, 1>, <0, 0> } }",
    "mesh { vertices { <0, 0, 0>, <1, 0, 0>, <0, 1, 0> } faces { <0, 1, 2> } }",
], ids=["transparent", "patterned", "fresnel", "no_shadow", "inverse", "unbounded", "csg", "prism", "mesh"])
def test_a_union_that_cannot_be_instanced_is_expanded(child):
    """What one instance row cannot carry for every placement (an interior, a pattern
    space, flags of a primitive's own), or what is not one row a primitive: the copies
    are packed, as before (the nested union, instanceable itself, is instanced: 5 items;
    and so is the mesh, placed 5 times)."""
    text = UNION_SCENE.replace("  sphere { center <0, 1.1, 0> radius 0.45 }\n",
                               f"  sphere {{ center <0, 1.1, 0> radius 0.45 }}\n  {child}\n")
    S = P.pack(lang.parse_text(text, "toys.scene"))
    kinds = S.item_i[:, 0]
    assert (kinds == P.ITEM_INSTANCE).sum() == (10 if child.startswith("mesh") else 5)
    assert (kinds == P.ITEM_PRIM).sum() >= 1 + 5 * 3  # the copies of the outer union


def test_a_placement_around_the_camera_is_expanded():
    """The camera inside a placement's bounds must learn the interiors it is in from the
    primitives themselves: that placement is packed as copies, the others are instanced."""
    text = UNION_SCENE.replace("use Toy { translate <-3, 0, 0>",
                               "use Toy { scale 30 translate <0, 0, -9>")
    scene = lang.parse_text(text, "toys.scene")
    S = P.pack(scene)
    assert (S.item_i[:, 0] == P.ITEM_INSTANCE).sum() == 4
    a, b = render_both(scene)
    assert_same(a, b)
