"""The BVH against testing every item: the same closest hits, shadows and ids; and the pack
rule that a scene of a few finite items gets no hierarchy."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from lang import ir
from renderer import pack as P
from renderer import render

from test_render_helpers import camera, classic, color, light, material, obj, scene


def spheres_and_boxes(n: int, seed: int = 7) -> ir.Scene:
    """n random (overlapping) spheres and boxes over a plane, mirrors and glass among them."""
    rng = np.random.default_rng(seed)
    objs = [obj(ir.Plane((0.0, 1.0, 0.0), -1.0), material((0.8, 0.8, 0.8)))]
    for k in range(n):
        c = tuple(float(x) for x in rng.uniform((-3, -1, -1), (3, 2, 4)))
        r = float(rng.uniform(0.2, 0.7))
        if k % 5 == 3:
            m = material((1, 1, 1), f=0.9, ior=1.5, diffuse=0.0, phong=0.5)
        else:
            m = material(tuple(float(x) for x in rng.uniform(0.2, 1.0, 3)), phong=0.4,
                         reflection=((0.3, 0.3, 0.3), (0.3, 0.3, 0.3), 1.0, False)
                         if k % 4 == 0 else None)
        shape = (ir.Sphere(c, r) if k % 3 else
                 ir.Box(tuple(x - r for x in c), tuple(x + r for x in c)))
        objs.append(obj(shape, m))
    return scene(objs, [light((-4.0, 6.0, -5.0)), light((3.0, 4.0, -6.0))],
                 camera((0.0, 1.5, -7.0), (0.0, 0.5, 0.0), 60.0), 64, 48,
                 background=color(0.1, 0.2, 0.4))


def test_bvh_and_direct_tests_render_the_same(monkeypatch):
    sc = spheres_and_boxes(40)
    assert P.pack(sc, 64, 48, False).bvh_i.shape[0] > 1  # a real hierarchy
    with_bvh = render(sc)
    monkeypatch.setattr(P, "DIRECT_ITEMS", 10_000)
    assert P.pack(sc, 64, 48, False).bvh_i.shape[0] == 0
    direct = render(sc)
    assert with_bvh.stats["bvh_nodes_visited"] > 0 and direct.stats["bvh_nodes_visited"] == 0
    assert with_bvh.stats["rays"] == direct.stats["rays"]
    assert np.array_equal(with_bvh.object_ids, direct.object_ids)
    assert np.array_equal(with_bvh.rgb, direct.rgb)


@pytest.mark.parametrize("n,has_bvh", [(P.DIRECT_ITEMS, False), (P.DIRECT_ITEMS + 1, True)])
def test_a_few_finite_items_get_no_hierarchy(n, has_bvh):
    S = P.pack(spheres_and_boxes(n), 64, 48, False)
    assert (S.bvh_i.shape[0] > 0) == has_bvh
    # The plane, and the few (spheres with the plane in direct_*, boxes in unbounded).
    assert S.unbounded.shape[0] + S.direct_i.shape[0] == 1 + (0 if has_bvh else n)
    # The classic scene (two spheres and a plane) is one of those.
    assert P.pack(classic(), 64, 48, False).bvh_i.shape[0] == 0


def test_direct_loops_and_the_generic_dispatch_render_the_same(monkeypatch):
    """Spheres and planes outside the BVH are tested by loops of their own (pack.DIRECT_KINDS);
    with that off, every item goes through the generic per-item dispatch. Same image, rays
    and ids, with the groups mixed: transformed spheres and boxes stay generic, a no_shadow
    sphere is skipped by shadow rays in both, and there are two planes."""
    base = spheres_and_boxes(P.DIRECT_ITEMS)
    extra = [obj(ir.Sphere((0.5, 0.3, 0.5), 0.5), material((0.3, 0.9, 0.3)),
                 transforms=(ir.Scale((1.5, 0.6, 1.0)),)),
             obj(ir.Sphere((-1.5, 1.5, -1.0), 0.4), material((0.9, 0.9, 0.2)), no_shadow=True),
             obj(ir.Plane((0.0, 0.0, -1.0), -6.0), material((0.5, 0.5, 0.9)))]
    sc = scene(list(base.objects) + extra, base.lights, base.camera, 64, 48,
               background=color(0.1, 0.2, 0.4))
    monkeypatch.setattr(P, "DIRECT_ITEMS", 10_000)
    S = P.pack(sc, 64, 48, False)
    assert S.bvh_i.shape[0] == 0
    assert list(S.direct_n) == [3, 2] and S.unbounded.shape[0] == 3  # 2 boxes, 1 scaled sphere
    direct = render(sc)
    monkeypatch.setattr(P, "DIRECT_KINDS", ())
    S = P.pack(sc, 64, 48, False)
    assert S.direct_i.shape[0] == 0 and S.unbounded.shape[0] == 8
    generic = render(sc)
    assert direct.stats["rays"] == generic.stats["rays"]
    # (Test counts differ: a shadow ray stops at the first opaque occluder it meets, and the
    # two visit the items in another order.)
    assert np.array_equal(direct.object_ids, generic.object_ids)
    assert np.abs(direct.rgb - generic.rgb).max() <= 1e-6  # filter products in another order


@pytest.mark.parametrize("shape", ["sphere", "plane"])
def test_rays_leaving_a_direct_sphere_or_plane_do_not_test_it_again(monkeypatch, shape):
    """A ray leaving a plane, or a sphere outward, cannot meet it again: the direct loops
    skip that item for it. With a lone mirror sphere (or mirror floor), its only tests are
    then the camera rays', where the generic dispatch tests it for every ray; same image."""
    m = material((0.6, 0.3, 0.2), phong=0.5,
                 reflection=((0.5, 0.5, 0.5), (0.5, 0.5, 0.5), 1.0, False))
    if shape == "sphere":
        o, cam = obj(ir.Sphere((0.0, 0.0, 0.0), 1.0), m), camera((0.0, 0.5, -4.0))
    else:
        o, cam = obj(ir.Plane((0.0, 1.0, 0.0), -1.0), m), camera((0.0, 1.0, -4.0))
    sc = scene([o], [light((-3.0, 5.0, -4.0))], cam, 32, 24, background=color(0.2, 0.3, 0.6))
    direct = render(sc)
    monkeypatch.setattr(P, "DIRECT_KINDS", ())
    generic = render(sc)
    rays = direct.stats["rays"]
    assert rays["reflected"] > 0 and rays["shadow"] > 0 and rays == generic.stats["rays"]
    assert direct.stats["tests"][shape] == rays["camera"]
    assert generic.stats["tests"][shape] == sum(v for k, v in rays.items()
                                                if k != "total_internal_reflections")
    assert np.array_equal(direct.rgb, generic.rgb)


def test_kernels_compile_the_bvh_and_generic_item_paths_only_where_used():
    """Flags `bvh` and `generic`: the classic scene (direct spheres and a plane only) needs
    neither; 40 objects need the BVH; a few boxes outside it need the generic items loop."""
    from renderer.specialise import flags_for
    f = flags_for(P.pack(classic(), 64, 48, False))
    assert not f["F_BVH"] and not f["F_GENERIC"]
    f = flags_for(P.pack(spheres_and_boxes(40), 64, 48, False))
    assert f["F_BVH"] and not f["F_GENERIC"]
    f = flags_for(P.pack(spheres_and_boxes(P.DIRECT_ITEMS), 64, 48, False))
    assert not f["F_BVH"] and f["F_GENERIC"]


def item_boxes(kind: str, n: int, seed: int):
    """(lo, hi) of n item boxes: random, with many ties, on a grid (as a tessellated plane's
    triangles), all at one point, or in dense clusters far apart."""
    rng = np.random.default_rng(seed)
    if kind == "random":
        c, r = rng.random((n, 3)) * 100, rng.random((n, 3)) * 2
    elif kind == "ties":  # many equal centroids and boxes: the stable order decides
        c, r = np.floor(rng.random((n, 3)) * 4), np.full((n, 3), 0.5)
    elif kind == "grid":
        g = np.arange(n)
        c = np.stack([g % 20, (g // 20) % 15, g // 300], axis=1).astype(float)
        r = np.full((n, 3), 0.6)
    elif kind == "one point":
        c, r = np.zeros((n, 3)), rng.random((n, 3)) + 0.1
    else:  # clusters: unbalanced splits peel small groups off
        c = rng.normal(0, 0.01, (n, 3)) + 1000.0 * rng.integers(0, 5, (n, 1)) ** 3
        r = np.full((n, 3), 0.01)
    return np.ascontiguousarray(c - r), np.ascontiguousarray(c + r)


@pytest.mark.parametrize("count", [5, 37, 300, 3000])
@pytest.mark.parametrize("kind", ["random", "ties", "grid"])
def test_the_compiled_builder_gives_the_python_builders_tree(kind, count):
    """bvh._build_compiled runs from COMPILED_FROM items, and for fewer once it is loaded:
    the same sweeps, ties and order as the numpy builder, so the same tree, array for
    array."""
    from renderer import bvh
    lo, hi = item_boxes(kind, count, 7)
    compiled = bvh._build_compiled(lo, hi, bvh.LEAF_SIZE, bvh.TRAVERSAL_COST)
    reference = bvh.build_swept(lo, hi)
    assert len(compiled) == len(reference) == 6
    for a, b in zip(compiled, reference):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    assert len(reference[0]) > count // 30  # a real tree, not one leaf
    assert all(np.array_equal(a, b) for a, b in zip(bvh.build(lo, hi), reference))


def _check_tree(tree, lo, hi, leaf_max):
    """Every item in exactly one leaf, every node's box holding its items' boxes, the
    depth-first layout (left child next, right child after the left subtree)."""
    node_lo, node_hi, a, n, axis, items = tree
    assert sorted(items.tolist()) == list(range(len(lo)))
    assert n.max() <= leaf_max
    stack = [(0, None)]
    seen = 0
    while stack:
        i, parent = stack.pop()
        seen += 1
        if parent is not None:
            assert np.all(node_lo[parent] <= node_lo[i]) and np.all(node_hi[i] <= node_hi[parent])
        if n[i] > 0:
            its = items[a[i]:a[i] + n[i]]
            assert np.all(node_lo[i] <= lo[its]) and np.all(hi[its] <= node_hi[i])
            # Tight: the box of its items (the binned build gathers a child's box while it
            # partitions the parent's items, not from a pass of its own).
            assert np.array_equal(node_lo[i], lo[its].min(axis=0))
            assert np.array_equal(node_hi[i], hi[its].max(axis=0))
        else:
            assert a[i] > i + 1
            assert np.array_equal(node_lo[i], np.minimum(node_lo[i + 1], node_lo[a[i]]))
            assert np.array_equal(node_hi[i], np.maximum(node_hi[i + 1], node_hi[a[i]]))
            stack += [(a[i], i), (i + 1, i)]
    assert seen == len(node_lo)


@pytest.mark.parametrize("kind", ["random", "ties", "grid", "one point"])
def test_the_binned_builder_makes_a_sound_tree_as_good_as_the_sweep(kind):
    """bvh._build_binned runs from BINNED_FROM items: a valid tree, and its SAH cost within
    2 % of the exact sweep's (measured 0.3-0.6 % on real meshes) where centroids differ."""
    from renderer import bvh
    n = 5000
    lo, hi = item_boxes(kind, n, 3)  # "one point": no binned split exists, one leaf
    binned = bvh._build_binned(lo, hi, bvh.LEAF_SIZE, bvh.TRAVERSAL_COST, bvh.BINS)
    _check_tree(binned, lo, hi, leaf_max=n if kind in ("ties", "one point") else 64)

    def sah(tree):
        node_lo, node_hi, a, cnt, axis, items = tree
        area = bvh._area(node_lo, node_hi)
        inner = cnt == 0
        return (area[inner].sum() * bvh.TRAVERSAL_COST + (area[~inner] * cnt[~inner]).sum())

    exact = bvh._build_compiled(lo, hi, bvh.LEAF_SIZE, bvh.TRAVERSAL_COST)
    if kind != "one point":
        assert sah(binned) <= 1.02 * sah(exact)


def test_a_binned_hierarchy_renders_what_testing_every_item_renders(monkeypatch):
    """The binned tree through the kernel's traversal: the same image, ids and counts as
    the items tested one by one."""
    from renderer import bvh
    sc = spheres_and_boxes(60)
    monkeypatch.setattr(bvh, "BINNED_FROM", 8)
    binned = render(sc, kernel="all")
    monkeypatch.setattr(P, "DIRECT_ITEMS", 10**9)  # no hierarchy at all
    flat = render(sc, kernel="all")
    assert np.array_equal(binned.rgb, flat.rgb)
    assert np.array_equal(binned.object_ids, flat.object_ids)


@pytest.mark.parametrize("kind", ["random", "ties", "one point", "clusters"])
def test_the_threaded_binned_build_gives_the_one_thread_tree(kind, monkeypatch):
    """bvh.build_binned builds the subtrees under the top levels on several threads and
    stitches them: the same tree as _build_binned on one, array for array (small tasks here,
    so that there are many, and leaves among the top nodes)."""
    from renderer import bvh
    lo, hi = item_boxes(kind, 6000, 11)
    monkeypatch.setattr(bvh, "TASK_SIZE", 50)
    one = bvh._build_binned(lo, hi, bvh.LEAF_SIZE, bvh.TRAVERSAL_COST, bvh.BINS)
    for threads in (2, 3):
        many = bvh.build_binned(lo, hi, threads=threads)
        for a, b in zip(one, many):
            assert np.array_equal(a, b)


def _grid_patch_scene(width: int, cells: int, cell_px: int) -> tuple:
    """A flat mesh patch whose vertices, edges and diagonals lie on pixel centres of an
    orthographic view (each cell `cell_px` pixels, split along alternating diagonals)."""
    import lang
    p = 2.0 / width
    xs = [-1 + (0.5 + cell_px * k) * p for k in range(cells + 1)]
    verts = [(x, y, 0.0) for y in xs for x in xs]
    faces = []
    for j in range(cells):
        for i in range(cells):
            a = j * (cells + 1) + i
            b, c, d = a + 1, a + cells + 2, a + cells + 1
            faces += [(a, b, c), (a, c, d)] if (i + j) % 2 == 0 else [(a, b, d), (b, c, d)]
    text = (f"settings {{ image {width} {width} }}\n"
            "camera { orthographic location <0, 0, -5> look_at <0, 0, 0> right <2, 0, 0> "
            "up <0, 2, 0> }\nlight point { location <0, 0, -5> }\n"
            "mesh { vertices { " + ", ".join("<%r, %r, %r>" % v for v in verts) + " } faces { "
            + ", ".join("<%d, %d, %d>" % f for f in faces) + " } }\n")
    centres = -1 + (np.arange(width) + 0.5) * p
    x, y = np.meshgrid(centres, -centres)  # image rows run top to bottom
    lo, hi = xs[0] + p / 4, xs[-1] - p / 4
    return lang.parse_text(text, "patch.scene"), (x > lo) & (x < hi) & (y > lo) & (y < hi)


@pytest.mark.parametrize("hierarchy", ["exact", "binned"])
def test_rays_at_a_mesh_s_shared_edges_and_vertices_never_miss(hierarchy, monkeypatch):
    """Camera rays through every shared vertex, edge and diagonal of a 392-triangle patch,
    through the BVH and the watertight triangle test: every pixel inside the patch hits."""
    from renderer import bvh
    if hierarchy == "binned":
        monkeypatch.setattr(bvh, "BINNED_FROM", 8)
    sc, inside = _grid_patch_scene(64, 14, 4)
    img = render(sc, kernel="all")
    assert inside.sum() > 3000
    assert np.all(img.object_ids[inside] >= 0)


_LOAD = """
import json, sys
import numpy as np
from renderer import bvh
loaded = bvh.load_builders()
names = ("records", "_build_segment", "_top_split", "_all_bounds", "_build_compiled")
before = [len(getattr(bvh, f).signatures) for f in names]
if sys.argv[1] == "build":
    rng = np.random.default_rng(0)
    lo = rng.random((40000, 3))
    bvh.build_binned(lo, lo + 0.01, 2)  # the threaded binned build (on any machine)
    lo = lo[:3000]
    bvh.build(lo, lo + 0.01)  # the compiled sweep
print(json.dumps([loaded, before, [len(getattr(bvh, f).signatures) for f in names]]))
"""


def test_a_warm_server_loads_the_builders_for_the_types_builds_use(tmp_path):
    """bvh.load_builders (lang/warm.py's server calls it before it forks) loads each builder
    from Numba's cache for exactly the types the builds then call it with (no builder gets a
    second signature), and with an empty cache compiles nothing."""
    def run(mode, env=None):
        out = subprocess.run([sys.executable, "-c", _LOAD, mode], capture_output=True,
                             text=True, timeout=600, env=env)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout.splitlines()[-1])
    run("build")  # (fills the cache where it is cold)
    loaded, before, after = run("build")
    assert loaded == 5 and before == [1] * 5 and after == [1] * 5
    empty = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    assert run("none", empty) == [0, [0] * 5, [0] * 5]
