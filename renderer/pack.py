"""Pack a scene IR once into flat contiguous arrays: the `Packed` named tuple every kernel
reads. Nothing here runs per ray.

Objects become *primitives* (one row per sphere, box, ... triangle; inline meshes become
triangles with world-space vertices). Top-level *items* are primitives or CSG roots; a SAH
BVH covers the finite items and unbounded ones (planes, ...) are listed apart, as are all
items of a scene with at most `DIRECT_ITEMS` finite ones (plain spheres and planes among those
in lists of their own, `direct_*`). `group` and `union` outside any other CSG operation are
flattened (all their surfaces are kept anyway), so CSG nodes exist only where classification
is needed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections import namedtuple

import numpy as np

from lang import ir, meshfile
from lang.defaults import CAMERA_LOOK_AT, CAMERA_UP, MATERIAL
from lang.errors import error_at
from lang.transform import compose, compose_stack
from lang.imagesize import image_size
from renderer import bvh
from renderer.config import (CSG_BOX_PAD_REL, CSG_PROBE_REL, EPSILON, MAX_DISTANCE,
                             MAX_DISTANCE_SCENE, MAX_INTERIORS, SHADOW_TOLERANCE)
from renderer.halfspaces import halfspace_box
from renderer.shapes import BY_IR, CODE, K_PLANE, K_SPHERE, SHAPES
from renderer.shapes import prism, sphere
from renderer.shapes.frames import EYE

# CSG node operations. OP_XOR (inside: an odd number of children inside) holds the pieces
# of a shape packed as several (a prism: renderer/shapes/prism.py).
OP_UNION, OP_MERGE, OP_INTERSECTION, OP_DIFFERENCE, OP_LEAF, OP_XOR = range(6)
_OPS = {"group": OP_UNION, "union": OP_UNION, "merge": OP_MERGE,
        "intersection": OP_INTERSECTION, "difference": OP_DIFFERENCE}
# Pigment node kinds.
P_SOLID, P_CHECKER, P_GRADIENT, P_IMAGE = range(4)
# Light kinds.
L_POINT, L_SPOT, L_PARALLEL, L_AREA = range(4)
_LIGHT_KIND = {"point": L_POINT, "spot": L_SPOT, "parallel": L_PARALLEL, "area": L_AREA}
# Flags on primitives and items.
FLAG_INVERSE, FLAG_NO_SHADOW = 1, 2
# CSG node columns (node_i), nodes in pre-order: a node's subtree ends before its N_END.
N_OP, N_FLAGS, N_PARENT, N_END, N_PRIM = range(5)
# node_f columns: the box lo (0-2), hi (3-5); at a tree's root what its probes reach beyond
# it, per unit of the coordinates (N_REACH), and the tree's own coordinates (N_SCALE).
N_REACH, N_SCALE, N_NODE_F = 6, 7, 8
# Top-level item kinds (item_i[:, 0]): a primitive, the root node of a CSG tree, or an
# instance of a shared mesh (its index: the instance's row of prim_f / prim_i, see
# `_Packer.mesh_instance`).
ITEM_PRIM, ITEM_CSG, ITEM_INSTANCE = 0, 1, 2
# A mesh, or a named union of primitives (`instanceable`), placed at the top level this many
# times or more is instanced: its primitives are packed once, in its own space, under a
# hierarchy of their own, and each placement is one item that transforms rays into that
# space (a shape placed once keeps its primitives in world space, which costs no transform
# per ray).
INSTANCE_FROM = 2
# Rows at the end of prim_f / prim_i that the kernel fills with an instanced triangle as seen
# in world space (the triangle's parameters under its instance's transform and material),
# two per thread (closest hits; shadow crossings): threads at most, at once, on one scene.
SLOT_THREADS = 64

# Scenes with at most this many finite items get no BVH (it would be a single leaf, see
# bvh.LEAF_SIZE): on the classic scene's two spheres that renders 6 % faster.
DIRECT_ITEMS = bvh.LEAF_SIZE
# Kinds that items outside the BVH are tested as by a loop of their own (`direct_*`, when
# untransformed); the kernel has those loops for these two. A test empties it to compare.
DIRECT_KINDS = (K_SPHERE, K_PLANE)

# Finish / material columns (mat_f).
M_AMBIENT, M_EMISSION, M_DIFFUSE, M_BRILLIANCE, M_PHONG, M_PHONG_SIZE = 0, 3, 6, 7, 8, 9
M_SPECULAR, M_SPEC_EXP, M_METALLIC, M_REFL_MIN, M_REFL_MAX, M_FALLOFF = 10, 11, 12, 13, 16, 19
M_FRESNEL, M_CONSERVE, M_IOR, M_FADE_DIST, M_FADE_POWER, M_FADE_COLOR, M_OPAQUE = (
    20, 21, 22, 23, 24, 25, 28)
M_PIGMENT = 29  # root pigment node (as a float)
N_MAT = 30
# Light columns (light_f).
LF_POS, LF_COLOR, LF_DIR, LF_COS_RADIUS, LF_COS_FALLOFF, LF_TIGHTNESS = 0, 3, 6, 9, 10, 11
LF_FADE_DIST, LF_FADE_POWER, LF_AXIS1, LF_AXIS2, LF_SHADOWLESS = 12, 13, 14, 17, 20
N_LIGHT = 21
# Integer light columns (light_i).
LI_SIZE1, LI_SIZE2, LI_JITTER, LI_SEED, LI_WEIGHTS = range(5)
# Camera (cam) and settings (settings) columns.
CAM_ORTHO, CAM_LOCATION, CAM_DIRECTION, CAM_RIGHT, CAM_UP = 0, 1, 4, 7, 10
S_BACKGROUND, S_AMBIENT_LIGHT, S_MAX_LEVEL, S_ADC, S_WIDTH, S_HEIGHT, S_ALPHA = 0, 3, 6, 7, 8, 9, 10
# Item flags each ray kind skips: data rather than literal arguments, so Numba compiles one
# closest-hit routine instead of one per constant.
S_SKIP_CAMERA, S_SKIP_SHADOW = 11, 12
# 1 where some transparent material has an interior fade: shadow rays must then visit their
# crossings in order (the fade depends on the distance inside); else one pass, any order.
S_ORDERED_SHADOWS = 13
# The shadow tolerance and the largest hit distance, each POV-Ray's constant scaled to the
# scene's size where it would be wrong (renderer/config.py, scene_scale).
S_SHADOW_TOL, S_MAX_DIST = 14, 15
# The first of the instance slot rows (SLOT_THREADS pairs) in prim_f / prim_i; -1: none.
S_SLOTS = 16
# The floor of relative ray offsets (config.OFFSET_REL): the scene's unit, min(1, its size)
# (1 for scenes of unit size and up, the size itself for smaller ones), + how far from the
# origin camera rays start (a hit found by a ray from far away is off by the rounding of
# that distance; every other ray starts at a hit point, whose coordinates the offset has).
S_OFFSET_FLOOR = 17
# The image row of the first row of the buffers a kernel call writes (render's bands): rows
# are traced at their place in the whole image, and stored that many rows up.
S_ROW0 = 18
# Top-level items smaller than RESOLVE_REL of their distance from the origin (see pack), and
# the smallest such ratio: read by render for a warning, not by the kernel.
S_TINY, S_TINY_RATIO = 19, 20
# 1: shadow rays test the item that last blocked their light first (traverse.shadow_pass);
# 0 turns that off, which changes no image (tests/test_shadow_cache.py compares the two).
S_SHADOW_CACHE = 21
N_SETTINGS = 22
# float64 places a surface to about 1e-16 of its coordinates, and the ray offsets and CSG
# probes are 1e-13 and 1e-12 of them: an object smaller than this share of its distance from
# the origin renders wrong (the stability scene, objects 0.4 to 1.7 across, is right at 1e9
# from the origin, mean dE00 0.006, and wrong at 1e10, 0.028, and at 1e11, 0.16).
RESOLVE_REL = 1e-10

# Primitive columns: floats (prim_f) and ints (prim_i).
X_OFW, X_WFO = 18, 30          # object_from_world, world_from_object (3x4 row-major each)
X_SCALE = 42                   # the coordinate magnitude of the primitive (for ray offsets)
N_PRIM_F = 43
I_KIND, I_HASX, I_MAT, I_INTERIOR, I_OBJECT, I_FLAGS, I_PATTERN, I_NODE = range(8)
# (An instance's row: the transform, material, interior, pattern space, object and flags of
# the placement; I_KIND its mesh's triangle kind and I_NODE the root of its hierarchy.)
# Pigment node columns (pig_f: colour rgbft, pattern_from_parent 3x4, gradient direction).
PG_COLOR, PG_X, PG_DIR = 0, 5, 17
N_PIG_F = 20
LI_KIND = 5

# Few, wide arrays: every array in the tuple costs reference counting at each kernel call.
Packed = namedtuple("Packed", [
    "prim_f", "prim_i",            # primitives: params[18] + matrices; kind, material, ...
    "item_i",                      # top-level items: kind (prim, CSG root, instance), index, flags
    # BVH boxes (lo, hi); a, n, axis; items: the top-level tree from node 0, then each
    # instanced mesh's tree, whose leaves list primitives, not items
    "bvh_f", "bvh_i", "bvh_items", "unbounded",
    "direct_f", "direct_i", "direct_n",  # spheres, then planes, outside the BVH (see pack)
    "node_i",                      # CSG nodes, pre-order: op, flags, parent, end, prim
    "node_f",                      # and their boxes (lo, hi): a leaf's its primitive's
    "mat_f", "interior_ior", "pattern_x",         # materials, interiors, pattern spaces
    "pig_f", "pig_i", "cmap", "tex_data", "tex_info",  # pigment nodes, colour maps, images
    "light_f", "light_i", "area_w", "cam", "settings", "init_interiors",
])


# ------------------------------------------------------------------------------ matrices
def _np(m) -> np.ndarray:
    return np.array(m, dtype=np.float64)


def _rows(m4: np.ndarray) -> np.ndarray:
    """The 3x4 affine part of a 4x4 matrix, row-major, as 12 floats."""
    return np.ascontiguousarray(m4[:3, :4]).reshape(12)


def _rows_of(m4s: np.ndarray) -> np.ndarray:
    """_rows of a stack of 4x4 matrices, (n, 12)."""
    return np.ascontiguousarray(m4s[:, :3, :4]).reshape(-1, 12)



EYE4 = EYE  # the identity, shared (read-only): `is EYE4` spares products and comparisons
EYE4.flags.writeable = False
EYE_ROWS = np.ascontiguousarray(EYE4[:3, :4]).reshape(12)  # the identity's 3x4 rows
EYE_ROWS.flags.writeable = False  # shared by every primitive and pattern without a transform


def _moved_and_singular(full: np.ndarray) -> tuple[np.ndarray, int | None]:
    """Of a stack of frames: the rows that are not the identity (`rotate 0` is none), and
    the first of them that is singular (its determinant 0), or None."""
    moved = np.flatnonzero(~(full == EYE4).all(axis=(1, 2)))
    singular = np.flatnonzero(np.linalg.det(full[moved, :3, :3]) == 0.0)
    return moved, (int(moved[singular[0]]) if singular.size else None)


def _is_identity(m) -> bool:
    return bool((m == EYE4).all())  # (np.array_equal's checks cost 6 microseconds more)


_CORNER_SIDE = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)])  # 0 lo, 1 hi
_CORNER_AXIS = np.array([[0, 1, 2]] * 8)


def _world_bounds(m, lo, hi):
    """The world bounds of box (lo, hi) under the 4x4 matrix m."""
    lo, hi = _world_bounds_of(m[None], np.asarray(lo, float)[None], np.asarray(hi, float)[None])
    return lo[0], hi[0]


def _world_bounds_of(m, lo, hi):
    """_world_bounds of a stack: matrices (n, 4, 4), bounds (n, 3) each. The 8 corners of a
    box are picked from its lo and hi at once, x slowest."""
    corners = np.stack([lo, hi], axis=1)[:, _CORNER_SIDE, _CORNER_AXIS]
    pts = corners @ np.transpose(m[:, :3, :3], (0, 2, 1)) + m[:, None, :3, 3]
    return pts.min(axis=1), pts.max(axis=1)


INF3 = (np.full(3, -np.inf), np.full(3, np.inf))


def _plane_halfspace(p):
    """(w, c) of a packed plane primitive's inside, w . x < c in world space: its object
    space's n . x' < offset with x' = R x + t (its object_from_world rows)."""
    n, off = np.asarray(p["p"][:3], float), float(p["p"][3])
    if not p["hasx"]:
        return n, off
    rows = np.asarray(p["ofw"], float).reshape(3, 4)
    return rows[:, :3].T @ n, off - float(n @ rows[:, 3])


def _largest(grows):
    """The largest of these grows, None where all are None."""
    out = None
    for g in grows:
        if g is not None:
            out = g if out is None else max(out, g)
    return out


def probe_reach(grow, lo, hi, scale):
    """How far beyond the box of a region bounded by planes a hit that the CSG rule keeps
    may lie, as (factor, coordinates): the reach is their product. Its probes look
    CSG_PROBE_REL of the coordinates away from the hit (and the leaf boxes they test are
    widened by CSG_BOX_PAD_REL), which moves each face out by that, and the box's corners by
    `grow` times it (halfspace_box); 8 x for the rounding of the hit point and of the solve.
    The coordinates are the tree's own (`scale`, the box): the kernel's test of a tree's box
    adds the ray origin's (csg.misses_tree, from node_f's N_REACH and N_SCALE)."""
    ends = np.concatenate([np.abs(lo[np.isfinite(lo)]), np.abs(hi[np.isfinite(hi)]), [scale]])
    return 8.0 * grow * max(CSG_PROBE_REL, CSG_BOX_PAD_REL), float(ends.max())


def halfspace_pad(grow, lo, hi, scale):
    """The reach of `probe_reach`, as one length."""
    factor, coordinates = probe_reach(grow, lo, hi, scale)
    return factor * coordinates


_ZERO5, _ZERO3 = (0.0,) * 5, (0.0,) * 3  # a solid pigment's colour and direction to begin with


# --------------------------------------------------------------------------------- packer
@dataclass
class _Block:
    """Top-level primitives of one kind without transforms (a mesh's triangles, a run of
    plain spheres), numbered start.. in order: their rows as arrays, one entry a primitive
    (or one value for all)."""

    start: int
    kind: np.ndarray | int
    params: np.ndarray  # (n, 18), or a mesh's _MeshParams
    lo: np.ndarray      # (n, 3)
    hi: np.ndarray
    mat: np.ndarray | int
    interior: np.ndarray | int
    pattern: np.ndarray | int
    object: np.ndarray | int
    flags: np.ndarray | int
    placed: bool = True  # False: an instanced mesh's triangles, reached through its instances
    # A block of transformed primitives (`_Packer.primitives`): which rows have a frame, and
    # its 3x4 rows (world from object, object from world); None: none has.
    hasx: np.ndarray | None = None
    wfo: np.ndarray | None = None
    ofw: np.ndarray | None = None

    def column(self, name: str) -> np.ndarray:
        return np.broadcast_to(np.asarray(getattr(self, name), np.int64), len(self.params))


@dataclass
class _Definition:
    """An instanced union's primitives, rows start.. (dicts in _Packer.prims, not items),
    and their bounds in its own space (for its hierarchy)."""

    start: int
    kind: int  # (its first primitive's: what the slot rows start as)
    lo: np.ndarray
    hi: np.ndarray


# Plain spheres (no transform, no inverse, not in CSG) in a run at least this long are
# packed as one block (a run shorter keeps the per-object path, and the direct loops).
SPHERE_BLOCK_FROM = 256
# So are top-level primitives of these kinds (bounded, with an inside, their transform kept
# as a frame, not baked into their parameters), transformed or not, in a run at least as
# long: their transforms composed, inverted and bounded as stacks of matrices, where one by
# one each cost about 80 microseconds. (Plain spheres go to the sphere blocks first.)
_BLOCK_TYPES = frozenset(m.IR for k, m in enumerate(SHAPES)
                         if hasattr(m, "pack") and not hasattr(m, "bake")
                         and getattr(m, "SOLID", True) and k != K_PLANE)
_SOLID = object()  # the head of a solid pigment's key in _Packer.canon_by_value


class _Packer:
    def __init__(self):
        # Primitives are numbered in the order placed. Those placed one by one are dicts here
        # (by number); a top-level mesh's triangles are one block of arrays (_Block), made at
        # once: a million of them cost a million dicts and Python steps otherwise.
        self.prims: dict[int, dict] = {}
        self.blocks: list[_Block] = []
        self.n_prims = 0
        self.nodes: list[dict] = []
        self.boxes: dict = {}  # node_box's, by (node, surface), once every node is packed
        # Items in scene order: (kind 0 prim / 1 csg, index, flags), or a _Block's triangles.
        self.items: list = []
        self.mats: dict[tuple, int] = {}
        self.mat_finish: list[int] = []    # each material's finish row,
        self.mat_opaque: list[float] = []  # whether its pigment is opaque,
        self.mat_pigment: list[int] = []   # and its pigment
        self.interiors: list[float] = []
        self.patterns: list[np.ndarray] = []
        self.pig_nodes: list[dict] = []
        self.pig_ids: dict[int, int] = {}
        self.cmap: list[list[float]] = []
        self.textures: list[tuple[np.ndarray, int]] = []  # read_texture: (texels, encoding)
        self.tex_ids: dict[str, int] = {}
        self.material_objects: list = []  # keeps the id()s canon_by_id holds alive
        self.canon_by_id: dict[int, int] = {}
        self.canon_by_value: dict = {}
        self.finish_rows: list[list[float]] = []  # by (finish, interior), in finish_ids
        self.finish_ids: dict[tuple, int] = {}
        # Instanced meshes (`INSTANCE_FROM`): the id()s of their shapes, and for each one
        # packed (by that id()) the shape (which keeps the id alive), the block of its
        # triangles and their bounds in its own space.
        self.instanced: set[int] = set()
        self.definitions: dict[int, tuple] = {}  # (shape, _Block or _Definition, lo, hi)
        self.defining: list[int] | None = None  # a definition's primitives while packed
        self.camera = np.zeros(3)  # (a placement around the camera is not instanced)
        # Matrices met as the objects are walked, worked on together (`frames`): (primitive,
        # its frame, its position) and (pattern space, matrix to invert).
        self.framed: list[tuple[dict, np.ndarray, ir.Pos, int]] = []  # (and its number)
        self.framed_blocks: list[tuple[_Block, np.ndarray, list]] = []  # (frames, positions)
        self.patterns_to_invert: list[tuple[int, np.ndarray]] = []

    # ---- materials and pigments
    def canon(self, x) -> int:
        """A number per distinct IR value (equal values, one number): each object is hashed
        once, however many materials share it (a hash of a frozen dataclass recomputes every
        part's hash, a scene's shared finish 100,000 times over)."""
        i = self.canon_by_id.get(id(x))
        if i is None:
            try:  # (one hash: _key would hash it twice)
                i = self.canon_by_value.setdefault(x, len(self.canon_by_value))
            except TypeError:  # cannot be hashed: its identity
                i = self.canon_by_value.setdefault(id(x), len(self.canon_by_value))
            self.canon_by_id[id(x)] = i
            self.material_objects.append(x)
        return i

    def pigment_key(self, p) -> int:
        """`canon` of a pigment; a solid one by its colour's numbers (a scene of 100,000
        spheres has as many colours, and a tuple of floats hashes several times faster than
        the dataclasses holding them)."""
        if type(p) is not ir.Solid:
            return self.canon(p)
        c = p.color
        return self.solid_key((c.r, c.g, c.b, c.filter, c.transmit))

    def solid_key(self, c: tuple) -> int:
        """pigment_key of a solid pigment of colour c (r, g, b, filter, transmit)."""
        return self.canon_by_value.setdefault((_SOLID, *c), len(self.canon_by_value))

    def material(self, m: ir.Material) -> int:
        # Equal materials share a row (a scene may repeat one per object). A row is its
        # finish and interior's (`finish_row`, shared by the materials that differ in their
        # pigment alone) with its pigment's columns: `material_rows` puts them together.
        p = m.pigment
        if type(p) is ir.Solid:
            c = p.color
            return self.solid_material((c.r, c.g, c.b, c.filter, c.transmit), m.finish,
                                       m.interior)
        pkey = self.canon(p)
        key = (pkey, self.canon(m.finish), self.canon(m.interior))
        me = self.mats.get(key)
        if me is not None:
            return me
        return self.new_material(key, m.finish, m.interior, _maybe_transparent(p),
                                 self.pigment(p, pkey))

    def solid_material(self, c: tuple, finish: ir.Finish, interior: ir.Interior) -> int:
        """`material` of a solid colour c (r, g, b, filter, transmit) with this finish and
        interior, made of numbers (a SphereRun's), not of IR nodes."""
        pkey = self.solid_key(c)
        key = (pkey, self.canon(finish), self.canon(interior))
        me = self.mats.get(key)
        if me is not None:
            return me
        return self.new_material(key, finish, interior, c[3] > 0 or c[4] > 0,
                                 self.solid_node(pkey, c))

    def new_material(self, key: tuple, finish, interior, transparent: bool,
                     pigment: int) -> int:
        base = self.finish_ids.get(key[1:])
        if base is None:
            base = self.finish_ids[key[1:]] = len(self.finish_rows)
            self.finish_rows.append(self.finish_row(finish, interior))
        me = self.mats[key] = len(self.mat_finish)
        self.mat_finish.append(base)
        self.mat_opaque.append(0.0 if transparent else 1.0)
        self.mat_pigment.append(pigment)
        return me

    def run_materials(self, run: ir.SphereRun) -> np.ndarray:
        """`solid_material` of every sphere of a run: its colours told apart by numpy, each
        distinct one made a material in the order it first appears (the order `material`,
        called sphere by sphere, numbers them in). solid_material's steps are written out in
        the loop: a call each cost more than the steps (100,000 colours: 0.6 s, now 0.15)."""
        colors = run.color
        uniq, first, inverse = np.unique(colors, axis=0, return_index=True,
                                         return_inverse=True)
        fin = (self.canon(run.finish), self.canon(run.interior))
        base = self.finish_ids.get(fin)
        if base is None:  # (so the first colour makes a material, which would make this row)
            base = self.finish_ids[fin] = len(self.finish_rows)
            self.finish_rows.append(self.finish_row(run.finish, run.interior))
        by_value, mats, pig_ids, nodes = self.canon_by_value, self.mats, self.pig_ids, \
            self.pig_nodes
        mat_finish, mat_opaque, mat_pigment = self.mat_finish, self.mat_opaque, \
            self.mat_pigment
        order = np.argsort(first, kind="stable")
        ids = []
        for c in map(tuple, colors[first[order]].tolist()):
            pkey = by_value.setdefault((_SOLID, *c), len(by_value))  # (solid_key)
            key = (pkey, *fin)
            me = mats.get(key)
            if me is None:  # (new_material, and solid_node)
                node = pig_ids.get(pkey)
                if node is None:
                    node = pig_ids[pkey] = len(nodes)
                    nodes.append(dict(kind=P_SOLID, color=c, a=0, b=0, x=EYE_ROWS, dir=_ZERO3))
                me = mats[key] = len(mat_finish)
                mat_finish.append(base)
                mat_opaque.append(0.0 if c[3] > 0 or c[4] > 0 else 1.0)
                mat_pigment.append(node)
            ids.append(me)
        by_first = np.empty(len(uniq), np.int64)
        by_first[order] = ids
        return by_first[inverse.reshape(-1)]

    def material_rows(self) -> np.ndarray:
        """The material rows (n, N_MAT), column by column (row by row, 100,000 materials
        of one finish cost 0.3 s)."""
        rows = np.array(self.finish_rows, np.float64).reshape(-1, N_MAT)[
            np.array(self.mat_finish, np.int64)]
        rows[:, M_OPAQUE] = self.mat_opaque
        rows[:, M_PIGMENT] = self.mat_pigment
        return np.ascontiguousarray(rows)

    def finish_row(self, f: ir.Finish, it: ir.Interior) -> list[float]:
        """A material row but for its pigment (which many materials change alone)."""
        row = [0.0] * N_MAT  # (a list: numpy's item by item assignment costs 20x more)
        row[M_AMBIENT:M_AMBIENT + 3] = f.ambient
        row[M_EMISSION:M_EMISSION + 3] = f.emission
        row[M_DIFFUSE], row[M_BRILLIANCE] = f.diffuse, f.brilliance
        row[M_PHONG], row[M_PHONG_SIZE] = f.phong, f.phong_size
        row[M_SPECULAR] = f.specular
        row[M_SPEC_EXP] = 1.0 / f.roughness if f.roughness != 0 else 0.0  # POV stores 1/r
        row[M_METALLIC] = f.metallic
        row[M_REFL_MIN:M_REFL_MIN + 3] = f.reflection.min
        row[M_REFL_MAX:M_REFL_MAX + 3] = f.reflection.max
        row[M_FALLOFF] = f.reflection.falloff
        row[M_FRESNEL] = 1.0 if f.reflection.fresnel else 0.0
        row[M_CONSERVE] = 1.0 if f.conserve_energy else 0.0
        row[M_IOR] = it.ior
        row[M_FADE_DIST], row[M_FADE_POWER] = it.fade_distance, it.fade_power
        row[M_FADE_COLOR:M_FADE_COLOR + 3] = it.fade_color
        return row

    def solid_node(self, key: int, c: tuple) -> int:
        """The pigment node of a solid colour c, whose pigment_key is `key`."""
        me = self.pig_ids.get(key)
        if me is None:
            me = self.pig_ids[key] = len(self.pig_nodes)
            self.pig_nodes.append(dict(kind=P_SOLID, color=c, a=0, b=0, x=EYE_ROWS,
                                       dir=_ZERO3))
        return me

    def pigment(self, p, key: int | None = None) -> int:
        """The pigment node of `p` (`key`: its pigment_key, when known)."""
        if type(p) is ir.Solid:
            c = p.color
            c = (c.r, c.g, c.b, c.filter, c.transmit)
            return self.solid_node(self.solid_key(c) if key is None else key, c)
        if key is None:
            key = self.pigment_key(p)
        me = self.pig_ids.get(key)
        if me is not None:
            return me
        node = dict(kind=P_SOLID, color=_ZERO5, a=0, b=0, x=EYE_ROWS, dir=_ZERO3)
        me = len(self.pig_nodes)
        self.pig_nodes.append(node)
        self.pig_ids[key] = me
        pattern_from_parent = np.linalg.inv(_np(compose(p.transforms)))
        node["x"] = _rows(pattern_from_parent)
        if isinstance(p, ir.Checker):
            node["kind"] = P_CHECKER
            node["a"] = self.pigment(p.even)
            node["b"] = self.pigment(p.odd)
        elif isinstance(p, ir.Gradient):
            node["kind"] = P_GRADIENT
            d = np.array(p.direction, float)
            node["dir"] = d / np.linalg.norm(d)
            node["a"] = len(self.cmap)
            node["b"] = len(p.color_map)
            for v, c in p.color_map:
                self.cmap.append([v, c.r, c.g, c.b, c.filter, c.transmit])
        elif isinstance(p, ir.ImageMap):
            node["kind"] = P_IMAGE
            node["a"] = self.texture(p)
            node["b"] = (1 if p.interpolate == "bilinear" else 0) | (2 if p.once else 0)
        return me

    def texture(self, p: ir.ImageMap) -> int:
        if p.file in self.tex_ids:
            return self.tex_ids[p.file]
        from renderer.image import read_texture
        try:
            texels, encoding = read_texture(p.file)
        except Exception as e:  # unreadable or missing image: a scene error
            raise error_at(p.pos, f"cannot read image map {p.file!r}: {e}") from None
        self.tex_ids[p.file] = len(self.textures)
        self.textures.append((texels, encoding))
        return self.tex_ids[p.file]

    # ---- objects
    def walk(self, obj: ir.Object, parent_m, inherited, parent_node, top, flags,
             composed=None):
        m = parent_m
        if composed is not None:  # (a top-level object's transforms, composed already)
            m = composed
        elif obj.transforms:  # (at the top, the composed matrix itself: `primitives` has it)
            m = _np(compose(obj.transforms))
            m = m if parent_m is EYE4 else parent_m @ m
        if obj.material is not None:
            mat = self.material(obj.material)
            owner = self.owner(obj.material, m)
        elif inherited is not None:
            mat, owner = inherited
        else:
            mat = self.material(MATERIAL)
            owner = self.owner(MATERIAL, m)
        flags = flags | (FLAG_NO_SHADOW if obj.no_shadow else 0)
        inv = FLAG_INVERSE if obj.inverse else 0
        shape = obj.shape
        if isinstance(shape, ir.Csg):
            op = _OPS[shape.op]
            if (op == OP_UNION and parent_node is None and id(shape) in self.instanced
                    and self.union_instance(shape, m, mat, owner, top, flags)):
                return
            if op == OP_UNION and parent_node is None:
                for child in shape.children:  # flattened: every surface is kept anyway
                    self.walk(child, m, (mat, owner), None, top, flags)
                return
            node = self.new_node(op, flags | inv, parent_node)
            for child in shape.children:
                self.walk(child, m, (mat, owner), node, top, flags)
            self.nodes[node]["end"] = len(self.nodes)
            if parent_node is None:
                self.add_item(ITEM_CSG, node, flags)
            return
        if isinstance(shape, ir.Prism):
            node = self.new_node(OP_XOR, flags | inv, parent_node)
            params, los, his = prism.parts(shape)
            for k in range(len(params)):
                self.leaf_row(CODE["prism"], params[k], EYE4, los[k], his[k], m, mat, owner,
                              node, top, flags, shape.pos)
            self.nodes[node]["end"] = len(self.nodes)
            if parent_node is None:
                self.add_item(ITEM_CSG, node, flags)
            return
        if isinstance(shape, ir.Mesh):
            # (`inverse` is dropped: a mesh without an inside vector, as POV-Ray's Mesh::Inside
            # says, and a triangle have no inside, inverted or not)
            if parent_node is None and id(shape) in self.instanced:
                self.mesh_instance(shape, m, mat, owner, top, flags)
                return
            node = None
            if parent_node is not None:  # a mesh in CSG is a union of its triangles
                node = self.new_node(OP_UNION, flags, parent_node)
            self.mesh_leaves(*meshfile.triangles(shape), m, mat, owner, node, top, flags)
            if node is not None:
                self.nodes[node]["end"] = len(self.nodes)
            return
        self.leaf(shape, m, mat, owner, parent_node, top, flags | inv)

    def owner(self, material: ir.Material, m) -> tuple:
        """A new interior (POV-Ray gives each object with a material its own) and the
        pattern space of that material: the owner's full transform."""
        self.interiors.append(material.interior.ior)
        if not (m is EYE4 or _is_identity(m)):
            self.patterns_to_invert.append((len(self.patterns), m))  # see `frames`
        self.patterns.append(EYE_ROWS)
        return len(self.interiors) - 1, len(self.patterns) - 1

    def new_node(self, op, flags, parent):
        self.nodes.append(dict(op=op, flags=flags, parent=-1 if parent is None else parent,
                               end=-1, prim=-1))
        return len(self.nodes) - 1

    def leaf(self, shape, m, mat, owner, parent_node, top, flags):
        kind, params, local_m, lo, hi = _primitive(shape)
        if not getattr(SHAPES[kind], "SOLID", True):
            flags &= ~FLAG_INVERSE  # no inside to invert (see `walk`)
        self.leaf_row(kind, params, local_m, lo, hi, m, mat, owner, parent_node, top, flags,
                      shape.pos)

    def leaf_row(self, kind, params, local_m, lo, hi, m, mat, owner, parent_node, top, flags,
                 pos):
        """A primitive from its packed parameters, frame and canonical bounds."""
        full = m if local_m is EYE4 else local_m if m is EYE4 else m @ local_m
        if hasattr(SHAPES[kind], "bake"):  # the transform goes into the parameters
            params, lo, hi = SHAPES[kind].bake(params, full)
            full = EYE4
        prim = dict(kind=kind, p=params, hasx=0, ofw=EYE_ROWS, wfo=EYE_ROWS, mat=mat,
                    interior=owner[0], pattern=owner[1], object=top, flags=flags, node=-1,
                    lo=lo, hi=hi)
        if full is not EYE4:
            self.framed.append((prim, full, pos, self.n_prims))  # (see `frames`)
        self.place(prim, parent_node, flags)

    def frames(self) -> None:
        """What the walk left for later, for all its matrices at once: which primitive
        frames are the identity, the others' rows, inverses (object from world) and world
        bounds, and the pattern spaces' inverses. numpy on a stack of matrices gives each
        one's own floats (inverses, determinants and the products of the bounds alike),
        where a call per matrix cost 50 microseconds an object. A singular frame is an
        error, found by its determinant first, as before."""
        singular = []  # (primitive number, position) of the first singular frame of each
        moved_blocks = []
        for block, full, positions in self.framed_blocks:
            moved, k = _moved_and_singular(full)
            if k is not None:
                singular.append((block.start + k, positions[k]))
            moved_blocks.append((block, full[moved], moved))
        if self.framed:
            full = np.stack([f for _, f, _, _ in self.framed])
            moved, k = _moved_and_singular(full)
            full = full[moved]
            if k is not None:
                _, _, pos, number = self.framed[k]
                singular.append((number, pos))
        if singular:  # the first in scene order, in a block or not
            raise error_at(min(singular, key=lambda s: s[0])[1],
                           "singular transform (a scale of zero?)")
        for block, frames, rows in moved_blocks:  # (every row of a block is bounded)
            block.hasx[rows] = 1
            block.wfo[rows] = _rows_of(frames)
            block.ofw[rows] = _rows_of(np.linalg.inv(frames))
            block.lo[rows], block.hi[rows] = _world_bounds_of(frames, block.lo[rows],
                                                              block.hi[rows])
        if self.framed:
            prims = [self.framed[k][0] for k in moved.tolist()]
            for prim, wfo, ofw in zip(prims, _rows_of(full), _rows_of(np.linalg.inv(full))):
                prim["hasx"], prim["wfo"], prim["ofw"] = 1, wfo, ofw
            bounded = [k for k, prim in enumerate(prims) if prim["lo"] is not None]
            if bounded:
                lo, hi = _world_bounds_of(full[bounded],
                                          np.array([prims[k]["lo"] for k in bounded], float),
                                          np.array([prims[k]["hi"] for k in bounded], float))
                for k, a, b in zip(bounded, lo, hi):
                    prims[k]["lo"], prims[k]["hi"] = a, b
        if self.patterns_to_invert:
            at = [k for k, _ in self.patterns_to_invert]
            inverses = _rows_of(np.linalg.inv(np.stack([m for _, m in self.patterns_to_invert])))
            for k, rows in zip(at, inverses):
                self.patterns[k] = rows
        self.framed, self.framed_blocks, self.patterns_to_invert = [], [], []

    def place(self, prim: dict, parent_node, flags) -> None:
        """Add a primitive: a leaf of the CSG node `parent_node`, or a top-level item."""
        pi = self.n_prims
        self.prims[pi] = prim
        self.n_prims += 1
        if parent_node is not None:
            node = self.new_node(OP_LEAF, flags, parent_node)
            self.nodes[node]["prim"] = pi
            self.nodes[node]["end"] = node + 1
            prim["node"] = node
        elif self.defining is not None:
            self.defining.append(pi)
        else:
            self.add_item(ITEM_PRIM, pi, flags)

    def mesh_leaves(self, v, faces, nrm, nfaces, m, mat, owner, parent_node, top, flags):
        """A mesh's triangles as `leaf` makes them (the transform baked into world-space
        vertices, normals by its inverse transpose), computed for all of them at once."""
        kind, params, los, his = _mesh_rows(v, faces, nrm, nfaces, m)
        if parent_node is None:
            block = _Block(self.n_prims, kind, params, los, his, mat, owner[0], owner[1], top,
                           flags)
            self.n_prims += len(faces)
            self.blocks.append(block)
            self.items.append(block)
            return
        for k in range(len(faces)):
            self.place(dict(kind=kind, p=params[k], hasx=0, ofw=EYE_ROWS, wfo=EYE_ROWS, mat=mat,
                            interior=owner[0], pattern=owner[1], object=top, flags=flags,
                            node=-1, lo=los[k], hi=his[k]), parent_node, flags)

    def mesh_instance(self, shape: ir.Mesh, m, mat, owner, top, flags):
        """A placement of an instanced mesh: one item, whose row holds the placement's
        transform and material. The mesh's triangles are packed once, untransformed, by the
        first placement (a block that is not an item: the kernel reaches it through its
        instances, and pack gives it a hierarchy of its own); their material is the
        placement's (-1)."""
        if id(shape) not in self.definitions:
            kind, params, los, his = _mesh_rows(*meshfile.triangles(shape), EYE4)
            block = _Block(self.n_prims, kind, params, los, his, -1, owner[0], owner[1], top,
                           flags, placed=False)
            self.n_prims += len(params)
            self.blocks.append(block)
            self.definitions[id(shape)] = (shape, block, los.min(axis=0), his.max(axis=0))
        self.placement(shape, m, mat, owner, top, flags)

    def union_instance(self, shape: ir.Csg, m, mat, owner, top, flags) -> bool:
        """A placement of an instanced union (`instanceable`), as `mesh_instance`: its
        primitives packed once, in its own space, by the first placement; each keeps a
        material of its own, or takes the placement's (-1). False, and nothing placed, where
        the placement's bounds hold the camera (which must then learn the interiors it is
        in, from the primitives themselves: the caller packs them one by one)."""
        if id(shape) not in self.definitions:
            start, self.defining = self.n_prims, []
            try:
                self.define(shape, EYE4, -1, top)
            finally:
                prims, self.defining = self.defining, None
            self.frames()  # (their bounds, in its own space)
            los = np.array([self.prims[i]["lo"] for i in prims])
            his = np.array([self.prims[i]["hi"] for i in prims])
            d = _Definition(start, self.prims[start]["kind"], los, his)
            self.definitions[id(shape)] = (shape, d, los.min(axis=0), his.max(axis=0))
        placed = self.placed_bounds(shape, m)
        if np.all(placed[1] <= self.camera) and np.all(self.camera <= placed[2]):
            return False
        self.placement(shape, m, mat, owner, top, flags)
        return True

    def define(self, shape: ir.Csg, m, mat, top):
        """The primitives of an instanceable union under m (in its own space), in order;
        `mat` the material they inherit (-1: the placement's)."""
        for child in shape.children:
            cm = m @ _np(compose(child.transforms)) if child.transforms else m
            cmat = self.material(child.material) if child.material is not None else mat
            if isinstance(child.shape, ir.Csg):
                self.define(child.shape, cm, cmat, top)
            else:
                kind, params, local_m, lo, hi = _primitive(child.shape)
                self.leaf_row(kind, params, local_m, lo, hi, cm, cmat, (-1, -1), None, top, 0,
                              child.shape.pos)

    def placed_bounds(self, shape, m):
        """(whether m is the identity, the bounds of instanced `shape` placed under m)."""
        _, _, lo, hi = self.definitions[id(shape)]
        identity = m is EYE4 or _is_identity(m)
        return (identity, lo, hi) if identity else (identity, *_world_bounds(m, lo, hi))

    def placements(self, run: list) -> None:
        """Top-level placements of instanced shapes with transforms, (number, Object) each,
        walked in order, their transforms composed at once (`compose_stack`: the same bits
        as `compose`, where one by one cost 55 microseconds a placement)."""
        stack = compose_stack([obj.transforms for _, obj in run])
        for (top, obj), m in zip(run, stack):
            self.walk(obj, EYE4, None, None, top, 0, composed=m)

    def placement(self, shape, m, mat, owner, top, flags):
        """One item placing instanced `shape` (its definition packed) under m. Its frame,
        as a primitive's, is left to `frames` (the identity test, the rows, the inverse and
        the world bounds of every placement at once: 0.1 ms a placement one by one)."""
        _, definition, lo, hi = self.definitions[id(shape)]
        prim = dict(kind=definition.kind, p=np.zeros(18), hasx=0, ofw=EYE_ROWS, wfo=EYE_ROWS,
                    mat=mat, interior=owner[0], pattern=owner[1], object=top, flags=flags,
                    node=-1, lo=lo, hi=hi, definition=definition)
        pi = self.n_prims
        if m is not EYE4:
            self.framed.append((prim, m, shape.pos, pi))
        self.prims[pi] = prim
        self.n_prims += 1
        self.add_item(ITEM_INSTANCE, pi, flags)

    def spheres(self, run: list) -> None:
        """Plain top-level spheres in scene order, each (its number, its Object) or (the
        first's number, a SphereRun of them): a block when there are many, else one by one
        (`walk`); the same rows either way."""
        n = sum(len(o) if type(o) is ir.SphereRun else 1 for _, o in run)
        if n < SPHERE_BLOCK_FROM:
            for top, obj in run:
                if type(obj) is ir.SphereRun:
                    for j, o in enumerate(obj.objects()):
                        self.walk(o, EYE4, None, None, top + j, 0)
                else:
                    self.walk(obj, EYE4, None, None, top, 0)
            return
        # Columns in pieces: objects one by one (lists: numpy's item by item is slower),
        # runs whole.
        pieces = []
        one: list[tuple[int, ir.Object]] = []  # plain spheres since the last run
        for top, obj in run:
            if type(obj) is not ir.SphereRun:
                one.append((top, obj))
                continue
            if one:
                pieces.append(self.sphere_columns(one))
                one = []
            pieces.append(self.run_columns(top, obj))
        if one:
            pieces.append(self.sphere_columns(one))
        mat, interior, pattern, flags, tops, centres, radii = (
            np.concatenate([p[k] for p in pieces]) for k in range(7))
        params, lo, hi = sphere.pack_rows(centres, radii)
        block = _Block(self.n_prims, CODE["sphere"], params, lo, hi, mat, interior, pattern,
                       tops, flags)
        self.n_prims += n
        self.blocks.append(block)
        self.items.append(block)

    def primitives(self, run: list) -> None:
        """Top-level primitives of `_BLOCK_TYPES` in scene order, (number, Object) each: a
        block when there are many, else one by one (`walk`); the same rows either way. Each
        object's material, interior and parameters are found as `walk` finds them; its
        transform is composed with the others (`compose_stack`), and its frame, inverse and
        world bounds are worked out by `frames` for the block at once."""
        if len(run) < SPHERE_BLOCK_FROM:
            for top, obj in run:
                self.walk(obj, EYE4, None, None, top, 0)
            return
        n = len(run)
        kinds, mat, flags = (np.empty(n, np.int64) for _ in range(3))
        params, lo, hi = np.empty((n, 18)), np.empty((n, 3)), np.empty((n, 3))
        first_interior, first_pattern = len(self.interiors), len(self.patterns)
        framed = []  # (row, its canonical frame), for the kinds packed in a frame
        by_kind: dict[int, list[int]] = {}
        seen: dict[int, int] = {}  # material row by the IR node's identity (objects share one)
        for r, (_, obj) in enumerate(run):
            material = obj.material if obj.material is not None else MATERIAL
            m = seen.get(id(material))
            if m is None:
                m = seen[id(material)] = self.material(material)
            mat[r] = m
            self.interiors.append(material.interior.ior)
            flags[r] = ((FLAG_NO_SHADOW if obj.no_shadow else 0)
                        | (FLAG_INVERSE if obj.inverse else 0))
            by_kind.setdefault(BY_IR[type(obj.shape)][0], []).append(r)
        for kind, rows in by_kind.items():
            kinds[rows] = kind
            many = getattr(SHAPES[kind], "pack_many", None)
            if many is not None:
                params[rows], local, lo[rows], hi[rows] = many([run[r][1].shape for r in rows])
                if local is not None:
                    framed.extend(zip(rows, local))
                continue
            for r in rows:
                _, params[r], local, lo[r], hi[r] = _primitive(run[r][1].shape)
                if local is not EYE4:
                    framed.append((r, local))
        self.patterns.extend([EYE_ROWS] * n)
        moved = [r for r, (_, obj) in enumerate(run) if obj.transforms]
        full = np.broadcast_to(EYE4, (n, 4, 4)).copy()
        if moved:
            m = compose_stack([run[r][1].transforms for r in moved])
            full[moved] = m
            # pattern spaces (`owner`): each object's own transform, inverted in `frames`
            turned = np.flatnonzero(~(m == EYE4).all(axis=(1, 2))).tolist()
            self.patterns_to_invert.extend((first_pattern + moved[k], m[k]) for k in turned)
        for r, local in framed:  # (`leaf_row`: the frame under the object's transform)
            full[r] = full[r] @ local if run[r][1].transforms else local
        block = _Block(self.n_prims, kinds, params, lo, hi, mat,
                       np.arange(first_interior, first_interior + n, dtype=np.int64),
                       np.arange(first_pattern, first_pattern + n, dtype=np.int64),
                       np.array([top for top, _ in run], np.int64), flags,
                       hasx=np.zeros(n, np.int64), wfo=np.tile(EYE_ROWS, (n, 1)),
                       ofw=np.tile(EYE_ROWS, (n, 1)))
        self.framed_blocks.append((block, full, [obj.shape.pos for _, obj in run]))
        self.n_prims += n
        self.blocks.append(block)
        self.items.append(block)

    def sphere_columns(self, objects: list) -> tuple:
        """(material, interior, pattern, flags, object number, centre, radius) of plain
        spheres, (number, Object) each."""
        mat, interior, pattern, flags = [], [], [], []
        for _, obj in objects:
            material = obj.material if obj.material is not None else MATERIAL
            mat.append(self.material(material))
            i, p = self.owner(material, EYE4)
            interior.append(i)
            pattern.append(p)
            flags.append(FLAG_NO_SHADOW if obj.no_shadow else 0)
        return (*(np.array(x, np.int64) for x in (mat, interior, pattern, flags)),
                np.array([top for top, _ in objects], np.int64),
                np.array([obj.shape.center for _, obj in objects], float).reshape(-1, 3),
                np.array([obj.shape.radius for _, obj in objects], float))

    def run_columns(self, top: int, run: ir.SphereRun) -> tuple:
        """sphere_columns of a SphereRun, whose first sphere is object number `top`: each
        sphere has a material (and an interior and pattern space, as `owner` gives)."""
        n = len(run)
        mat = self.run_materials(run)
        first, first_pattern = len(self.interiors), len(self.patterns)
        self.interiors.extend([run.interior.ior] * n)
        self.patterns.extend([EYE_ROWS] * n)  # (untransformed: the identity)
        return (mat, np.arange(first, first + n, dtype=np.int64),
                np.arange(first_pattern, first_pattern + n, dtype=np.int64), np.zeros(n, np.int64),
                np.arange(top, top + n, dtype=np.int64), run.center, run.radius)

    def add_item(self, kind, index, flags):
        self.items.append((kind, index, flags))

    def item_arrays(self):
        """(kind, index, flags) of every item, as int arrays in scene order."""
        parts = []
        run: list = []
        for it in self.items:
            if isinstance(it, _Block):
                if run:
                    parts.append(np.array(run, np.int64).reshape(-1, 3))
                    run = []
                n = len(it.params)
                parts.append(np.stack([np.full(n, ITEM_PRIM), np.arange(it.start, it.start + n),
                                       it.column("flags")], axis=1))
            else:
                run.append(it)
        if run or not parts:
            parts.append(np.array(run, np.int64).reshape(-1, 3))
        out = np.concatenate(parts)
        return out[:, 0], out[:, 1], out[:, 2]

    def item_boxes(self):
        """(lo, hi) of every item (n, 3) each, in scene order: its surfaces' bounds, infinite
        where it has none."""
        los, his = [], []
        run: list = []

        def flush():
            boxes = np.array(run, float).reshape(-1, 2, 3)
            los.append(boxes[:, 0])
            his.append(boxes[:, 1])
            run.clear()

        for it in self.items:
            if isinstance(it, _Block):
                if run:
                    flush()
                los.append(it.lo)
                his.append(it.hi)
            elif it[0] in (ITEM_PRIM, ITEM_INSTANCE):
                p = self.prims[it[1]]
                run.append((p["lo"], p["hi"]) if p["lo"] is not None else INF3)
            else:
                run.append(self.node_bounds(it[1], surface=True))
        if run or not los:
            flush()
        return np.concatenate(los), np.concatenate(his)  # (each contiguous)

    # ---- bounds
    def node_bounds(self, n, surface=False):
        """Bounds of node n's inside region (infinite when inverted), or with `surface` of
        the surfaces it can show (inverting changes the region, not the surfaces). Where
        planes bound it (an intersection of planes, planes subtracted), the box of the
        half-spaces (renderer/halfspaces.py), padded by what a CSG probe may reach beyond
        it (`halfspace_pad`)."""
        lo, hi, grow = self.node_box(n, surface)
        if grow is None:
            return lo, hi
        pad = halfspace_pad(grow, lo, hi, self.tree_scale(n))
        return lo - pad, hi + pad

    def node_box(self, n, surface=False):
        """(lo, hi, grow) of node n (see node_bounds), unpadded; grow is None where no
        half-space bounds it or any operand (the box is then its operands' boxes, as it
        always was), else how far its corners move per unit its faces move out
        (halfspace_box). Memoised: pack asks for a root's twice (its item box, node_f)."""
        key = (n, surface)
        if key not in self.boxes:
            self.boxes[key] = self._node_box(n, surface)
        return self.boxes[key]

    def _node_box(self, n, surface):
        lo, hi, hs, grow = self.node_region(n, surface)
        if not hs:
            return lo, hi, grow
        axes = [(a, 1.0) for a in range(3) if np.isfinite(hi[a])] \
            + [(a, -1.0) for a in range(3) if np.isfinite(lo[a])]
        w = [h[0] for h in hs] + [sign * np.eye(3)[a] for a, sign in axes]
        c = [h[1] for h in hs] + [hi[a] if sign > 0 else -lo[a] for a, sign in axes]
        slack = [np.abs(h[0]).sum() for h in hs] + [grow or 1.0] * len(axes)
        hlo, hhi, g = halfspace_box(np.array(w), np.array(c), np.array(slack))
        return np.maximum(lo, hlo), np.minimum(hi, hhi), max(g, grow or 1.0)

    def node_region(self, n, surface=False):
        """(lo, hi, halfspaces, grow): a box and half-spaces [(w, c): w . x <= c, world
        space] that hold node n's inside region (with `surface`, the region of its own
        operator uninverted), and the largest `grow` of the operands' boxes resolved from
        half-spaces (None where none was). A plane gives its half-space (the other side when
        inverted); an intersection the boxes and half-spaces of all its operands; a
        difference its first operand's and the other side of each plane it subtracts; a
        union or merge the box of its operands' boxes."""
        nd = self.nodes[n]
        inverted = bool(nd["flags"] & FLAG_INVERSE) and not surface
        if nd["op"] == OP_LEAF:
            p = self.prims[nd["prim"]]
            if p["kind"] == K_PLANE:
                if surface:
                    return INF3[0], INF3[1], [], None
                w, c = _plane_halfspace(p)
                return INF3[0], INF3[1], [(-w, -c) if inverted else (w, c)], None
            if (inverted or p["lo"] is None
                    or not getattr(SHAPES[p["kind"]], "INSIDE_BOUNDED", True)):
                return INF3[0], INF3[1], [], None  # (a disc's inside: beyond its bounds)
            return p["lo"], p["hi"], [], None
        if inverted:
            return INF3[0], INF3[1], [], None
        kids = self.children(n)
        if nd["op"] == OP_INTERSECTION:
            parts = [self.node_region(k) for k in kids]
            return (np.max([x[0] for x in parts], axis=0), np.min([x[1] for x in parts], axis=0),
                    [h for x in parts for h in x[2]], _largest(x[3] for x in parts))
        if nd["op"] == OP_DIFFERENCE:
            lo, hi, hs, grow = self.node_region(kids[0])
            hs = list(hs)
            for k in kids[1:]:
                kd = self.nodes[k]
                if kd["op"] == OP_LEAF and self.prims[kd["prim"]]["kind"] == K_PLANE:
                    (w, c), = self.node_region(k)[2]
                    hs.append((-w, -c))  # outside what it subtracts
            return lo, hi, hs, grow
        boxes = [self.node_box(k) for k in kids]
        return (np.min([x[0] for x in boxes], axis=0), np.max([x[1] for x in boxes], axis=0),
                [], _largest(x[2] for x in boxes))

    def tree_scale(self, n):
        """The largest coordinate magnitude the leaves under node n stand for (their bounds'
        and planes' offsets), which a CSG probe's reach is relative to."""
        out = 0.0
        for j in range(n, self.nodes[n]["end"] if self.nodes[n]["op"] != OP_LEAF else n + 1):
            if self.nodes[j]["op"] == OP_LEAF:
                p = self.prims[self.nodes[j]["prim"]]
                if p["kind"] == K_PLANE:
                    out = max(out, abs(_plane_halfspace(p)[1]))
                elif p["lo"] is not None:
                    out = max(out, float(np.abs(p["lo"]).max()), float(np.abs(p["hi"]).max()))
        return out

    def children(self, n):
        out, k = [], n + 1
        while k < self.nodes[n]["end"]:
            out.append(k)
            k = self.nodes[k]["end"]
        return out


_MESH_CHUNK = 1 << 16  # triangles gathered a step: the temporaries stay small and warm


class _MeshParams:
    """A mesh's triangle rows (n, 18): corners, then the corners' normals (smooth) or
    zeros. Made as they are written into the primitive array (`write`), a chunk at a time,
    not kept as an array of their own (144 MB for a million triangles, written twice)."""

    def __init__(self, v, faces, n, nfaces):
        self.v, self.faces, self.n, self.nfaces = v, faces, n, nfaces

    def __len__(self) -> int:
        return len(self.faces)

    def __getitem__(self, k: int) -> np.ndarray:
        row = np.zeros(18)
        row[:9] = self.v[self.faces[k]].reshape(9)
        if self.n is not None:
            row[9:] = self.n[self.nfaces[k]].reshape(9)
        return row

    def write(self, out: np.ndarray) -> None:
        """Into out (n, >= 18) rows, zeroed where a flat triangle has no normals."""
        for lo in range(0, len(self.faces), _MESH_CHUNK):
            part = out[lo:lo + _MESH_CHUNK]
            part[:, :9] = self.v[self.faces[lo:lo + _MESH_CHUNK]].reshape(-1, 9)
            if self.n is not None:
                part[:, 9:18] = self.n[self.nfaces[lo:lo + _MESH_CHUNK]].reshape(-1, 9)


def _write_params(out: np.ndarray, params) -> None:
    if isinstance(params, _MeshParams):
        params.write(out)
    else:
        out[:, :18] = params


def _mesh_rows(v, faces, nrm, nfaces, m):
    """(kind, params (n, 18) as _MeshParams, lo, hi) of a mesh's triangles under the
    transform m: vertices moved, normals by its inverse transpose."""
    v = v @ m[:3, :3].T + m[:3, 3]
    kind, n = CODE["triangle"], None
    if nrm is not None:
        kind = CODE["smooth_triangle"]
        n = nrm @ np.linalg.inv(m[:3, :3])
        n /= np.linalg.norm(n, axis=1, keepdims=True)
    los, his = np.empty((len(faces), 3)), np.empty((len(faces), 3))
    for lo in range(0, len(faces), _MESH_CHUNK):
        corners = v[faces[lo:lo + _MESH_CHUNK]]
        los[lo:lo + _MESH_CHUNK] = np.minimum(np.minimum(corners[:, 0], corners[:, 1]),
                                              corners[:, 2])
        his[lo:lo + _MESH_CHUNK] = np.maximum(np.maximum(corners[:, 0], corners[:, 1]),
                                              corners[:, 2])
    return kind, _MeshParams(v, faces, n, nfaces), los, his


def numbered(objects):
    """(number, Object) of each top-level object, but (the first's number, the run) for a
    SphereRun (lang.ir.Objects' parts), which is not made into Objects."""
    top = 0
    for part in getattr(objects, "parts", objects):
        yield top, part
        top += len(part) if type(part) is ir.SphereRun else 1


def instance_placements(objects) -> dict[int, int]:
    """How many times each mesh, and each `instanceable` union (by the id() of its shape),
    is placed at the top level, through the unions and groups the packer flattens: `use`
    shares the shape, so these are the shapes worth instancing. Counted per shape, not per
    path (a union of two uses of a union of two uses ... is counted in linear time)."""
    memo: dict[int, dict[int, int]] = {}
    able: dict[int, bool] = {}
    none: dict[int, int] = {}  # (never changed)

    def count(shape) -> dict[int, int]:
        if not isinstance(shape, (ir.Mesh, ir.Csg)):
            return none  # (a primitive: neither counted nor remembered, 100,000 times over)
        hit = memo.get(id(shape))
        if hit is not None:
            return hit
        out: dict[int, int] = {}
        if isinstance(shape, ir.Mesh):
            out[id(shape)] = 1
        elif isinstance(shape, ir.Csg) and _OPS[shape.op] == OP_UNION:
            if instanceable(shape, able):
                out[id(shape)] = 1
            for child in shape.children:
                for k, n in count(child.shape).items():
                    out[k] = out.get(k, 0) + n
        memo[id(shape)] = out
        return out

    total: dict[int, int] = {}
    for part in getattr(objects, "parts", objects):  # (a SphereRun's spheres: nothing to count)
        if type(part) is ir.Object and type(part.shape) in _PLACED:
            for k, n in count(part.shape).items():
                total[k] = total.get(k, 0) + n
    return total


_PLACED = (ir.Mesh, ir.Csg)  # (what instance_placements counts; neither has subclasses)


def instanceable(shape: ir.Csg, memo: dict[int, bool]) -> bool:
    """Can this union be instanced, its placements rendering as its copies would? Its
    primitives (through nested unions) must be bounded, of kinds packed one row each (not
    meshes or prisms, no CSG but unions), neither inverse nor no_shadow, and any material
    given inside it opaque with one colour and no Fresnel reflection: the instance's row
    carries one interior, one pattern space and one set of flags, the placement's, for all
    of them (such a material never reads its interior, whose ior Fresnel reflection would
    take, nor its pattern space)."""
    hit = memo.get(id(shape))
    if hit is not None:
        return hit
    ok = True
    for child in shape.children:
        c = child.shape
        if child.inverse or child.no_shadow:
            ok = False
        elif child.material is not None and not (
                isinstance(child.material.pigment, ir.Solid)
                and not _maybe_transparent(child.material.pigment)
                and not child.material.finish.reflection.fresnel):
            ok = False
        elif isinstance(c, ir.Csg):
            ok = _OPS[c.op] == OP_UNION and instanceable(c, memo)
        elif isinstance(c, (ir.Mesh, ir.Prism)) or type(c) not in BY_IR:
            ok = False
        else:
            ok = _primitive(c)[3] is not None
        if not ok:
            break
    memo[id(shape)] = ok
    return ok


def _primitive(shape):
    """(kind, params[18], object_from_canonical 4x4, canonical bounds lo, hi or None): the
    shape's own module packs it (renderer/shapes)."""
    try:
        kind, module = BY_IR[type(shape)]
    except KeyError:
        raise TypeError(shape) from None
    return (kind, *module.pack(shape))


def _maybe_transparent(p) -> bool:
    if isinstance(p, ir.Solid):
        return p.color.filter > 0 or p.color.transmit > 0
    if isinstance(p, ir.Checker):
        return _maybe_transparent(p.even) or _maybe_transparent(p.odd)
    if isinstance(p, ir.Gradient):
        return any(c.filter > 0 or c.transmit > 0 for _, c in p.color_map)
    return True  # image maps may carry alpha


# --------------------------------------------------------------------------- camera, lights
def scene_scale(scene: ir.Scene, pk: _Packer) -> float:
    """How large the scene is: the diagonal of its finite primitives' bounds, or the camera's
    distance to what it looks at where that is larger (a scene of planes only)."""
    loc = np.array(scene.camera.location, float)
    look = (np.array(scene.camera.look_at, float) if scene.camera.look_at is not None
            else loc + np.array(scene.camera.direction, float))
    size = float(np.linalg.norm(look - loc))
    boxes = [(p["lo"], p["hi"]) for p in pk.prims.values() if p["lo"] is not None]
    boxes += [(_columns(np.min, b.lo), _columns(np.max, b.hi)) for b in pk.blocks if b.placed]
    if boxes:
        lo = np.min([b[0] for b in boxes], axis=0)
        hi = np.max([b[1] for b in boxes], axis=0)
        size = max(size, float(np.linalg.norm(np.asarray(hi) - np.asarray(lo))))
    return size if math.isfinite(size) and size > 0.0 else 1.0


def camera_basis(cam: ir.Camera, width: int, height: int):
    """POV-Ray's camera modifiers, applied in its fixed order (docs/pov-semantics.md 1.3, and
    Parser::Parse_Camera): right, direction, angle, up, sky, location, look_at, then the
    orthographic sizing. Returns (direction, right, up).

    `angle` sets |direction| for perspective and orthographic cameras alike; `look_at`
    turns the camera only when it is given; an orthographic camera given `angle`, or given
    neither `up` nor `right`, has right and up scaled by |look_at - location| / |direction|
    (look_at's default <0, 0, 1> when it was not given)."""
    right = np.array(cam.right if cam.right is not None else (width / height, 0.0, 0.0), float)
    direction = np.array(cam.direction, float)
    up = np.array(cam.up if cam.up is not None else CAMERA_UP, float)
    if cam.angle is not None and cam.angle > 0.0:
        direction = direction / np.linalg.norm(direction) * (
            np.linalg.norm(right) / math.tan(math.radians(cam.angle) / 2.0) / 2.0)
    loc = np.array(cam.location, float)
    look = np.array(cam.look_at if cam.look_at is not None else CAMERA_LOOK_AT, float)
    if cam.look_at is not None:
        dl, ul, rl = (np.linalg.norm(direction), np.linalg.norm(up), np.linalg.norm(right))
        handed = np.dot(np.cross(up, direction), right)
        d = look - loc
        if np.linalg.norm(d) > 0:
            d = d / np.linalg.norm(d)
            r = np.cross(np.array(cam.sky, float), d)
            if np.linalg.norm(r) > EPSILON:
                r = r / np.linalg.norm(r)
            else:  # POV-Ray warns and keeps the right vector it had
                r = right / rl
            u = np.cross(d, r)
            direction, right, up = d * dl, r * (rl if handed > 0 else -rl), u * ul
    if cam.kind == "orthographic" and (cam.angle is not None
                                       or (cam.up is None and cam.right is None)):
        k1, k2 = np.linalg.norm(look - loc), np.linalg.norm(direction)
        if k1 > EPSILON and k2 > EPSILON:
            right, up = right * (k1 / k2), up * (k1 / k2)
    return direction, right, up


def area_weights(n1: int, n2: int) -> np.ndarray:
    """POV-Ray's recursive area-light averaging with full subdivision, as fixed weights on
    the n1 x n2 sample grid (tent weights for 2^k + 1, a plain mean for even sizes)."""
    w = np.zeros((n1, n2))

    def subset(u1, v1, u2, v2, weight):
        if (u2 - u1 > 1) or (v2 - v1 > 1):
            nu1, nv1 = (u1 + u2) // 2, (v1 + v2) // 2
            nu2, nv2 = int((u1 + u2) / 2.0 + 0.5), int((v1 + v2) / 2.0 + 0.5)
            q = weight / 4.0
            subset(u1, v1, nu1, nv1, q)
            subset(nu2, v1, u2, nv1, q)
            subset(u1, nv2, nu1, v2, q)
            subset(nu2, nv2, u2, v2, q)
            return
        for u, v in ((u1, v1), (u2, v1), (u1, v2), (u2, v2)):
            w[u, v] += weight / 4.0

    subset(0, 0, n1 - 1, n2 - 1, 1.0)
    return w


def _direction(frm, to) -> np.ndarray:
    """The unit vector from `frm` to `to`; +z where they coincide. Where the difference or its
    length overflows or underflows (a spot light's point_at at 1e308 packed a zero
    direction), computed from halves scaled by the largest component."""
    with np.errstate(over="ignore", under="ignore"):
        d = np.array(to, float) - np.array(frm, float)
        n = np.linalg.norm(d)
    if math.isfinite(n) and n > 0.0:
        return d / n
    d = np.array(to, float) / 2 - np.array(frm, float) / 2
    m = float(np.max(np.abs(d)))
    if not (math.isfinite(m) and m > 0.0):
        return np.array([0.0, 0.0, 1.0])
    d = d / m
    return d / np.linalg.norm(d)


def _pack_lights(scene, area_w: list):
    n = len(scene.lights)
    lf = np.zeros((n, N_LIGHT))
    li = np.zeros((n, 6), np.int64)
    for i, L in enumerate(scene.lights):
        lf[i, LF_POS:LF_POS + 3] = L.location
        lf[i, LF_COLOR:LF_COLOR + 3] = L.color
        lf[i, LF_DIR:LF_DIR + 3] = _direction(L.location, L.point_at)
        lf[i, LF_COS_RADIUS] = math.cos(math.radians(L.radius))
        lf[i, LF_COS_FALLOFF] = math.cos(math.radians(L.falloff))
        lf[i, LF_TIGHTNESS] = L.tightness
        lf[i, LF_FADE_DIST], lf[i, LF_FADE_POWER] = L.fade_distance, L.fade_power
        lf[i, LF_AXIS1:LF_AXIS1 + 3] = L.axis1
        lf[i, LF_AXIS2:LF_AXIS2 + 3] = L.axis2
        lf[i, LF_SHADOWLESS] = 1.0 if L.shadowless else 0.0
        n1, n2 = (max(1, L.size1), max(1, L.size2)) if L.kind == "area" else (1, 1)
        li[i] = (n1, n2, 1 if L.jitter else 0, L.seed, len(area_w), _LIGHT_KIND[L.kind])
        area_w.extend(area_weights(n1, n2).reshape(-1))
    return lf, li


# ------------------------------------------------------------------------ inside (Python)
def _inside_prim(prim, p) -> bool:
    """The kernel's inside test of the shape (its module's `inside`), at world point p."""
    if not getattr(SHAPES[prim["kind"]], "SOLID", True):
        return False  # (it has no inside: spare the call)
    m = np.eye(4)
    m[:3, :4] = prim["ofw"].reshape(3, 4)
    x = m[:3, :3] @ p + m[:3, 3]
    return bool(SHAPES[prim["kind"]].inside(prim["p"].reshape(1, -1), 0,
                                            (float(x[0]), float(x[1]), float(x[2]))))


def _inside_node(pk: _Packer, n, p) -> bool:
    nd = pk.nodes[n]
    op = nd["op"]
    if op == OP_LEAF:
        v = _inside_prim(pk.prims[nd["prim"]], p)
    else:
        vals = [_inside_node(pk, k, p) for k in pk.children(n)]
        if op == OP_INTERSECTION:
            v = all(vals)
        elif op == OP_DIFFERENCE:
            v = vals[0] and not any(vals[1:])
        elif op == OP_XOR:
            v = sum(vals) % 2 == 1
        else:
            v = any(vals)
    return v != bool(nd["flags"] & FLAG_INVERSE)


# A primitive's inside lies within its bounds; the camera is tested against the bounds
# first, grown by this much of their size for the rounding of transformed corners.
BOUNDS_MARGIN_REL = 1e-9


def _rows_all(m: np.ndarray) -> np.ndarray:
    """m.all(axis=1) of an (n, 3) array, by columns (numpy reduces 3-wide rows slowly)."""
    return m[:, 0] & m[:, 1] & m[:, 2]


def _columns(reduce, m: np.ndarray) -> np.ndarray:
    """reduce(m, axis=0) of an (n, 3) array, column by column (the same values, 15x faster
    for a million rows)."""
    return np.array([reduce(m[:, k]) for k in range(3)])


def _reach(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Per box (n, 3 each), the largest absolute coordinate of its corners, column by
    column (numpy reduces 3-wide rows slowly)."""
    return np.maximum.reduce([np.abs(lo[:, k]) for k in range(3)]
                             + [np.abs(hi[:, k]) for k in range(3)])


def _near_camera(item_kind, box_lo, box_hi, p) -> np.ndarray:
    """Per item: whether a primitive item's bounds hold point p; the exact inside test (a
    Python call per item) runs only there. Other items: True. (An infinite bound makes its
    margin infinite too: that axis holds every point.)"""
    held = np.empty(len(box_lo), bool)
    for at in range(0, len(box_lo), _MESH_CHUNK):  # (in chunks, as _unresolved)
        lo, hi = box_lo[at:at + _MESH_CHUNK], box_hi[at:at + _MESH_CHUNK]
        pad = BOUNDS_MARGIN_REL * (np.abs(lo) + np.abs(hi) + np.abs(p))
        held[at:at + _MESH_CHUNK] = _rows_all((lo - pad <= p) & (p <= hi + pad))
    return held | (item_kind != ITEM_PRIM)


# ------------------------------------------------------------------------------- pack()
def _unresolved(lo: np.ndarray, hi: np.ndarray) -> tuple[int, float]:
    """(how many of these boxes are smaller, across, than RESOLVE_REL of their distance
    from the origin; the smallest such size / distance, or 1)."""
    count, smallest = 0, np.inf
    for at in range(0, len(lo), _MESH_CHUNK):  # (in chunks: small temporaries, kept warm)
        a, b = lo[at:at + _MESH_CHUNK], hi[at:at + _MESH_CHUNK]
        # (by columns, the same sums and maxima: numpy reduces 3-wide rows slowly)
        d = [(b[:, k] - a[:, k]) ** 2 for k in range(3)]
        size = np.sqrt(d[0] + d[1] + d[2])
        far = _reach(a, b)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(far > 0.0, size / far, np.inf)
        small = (ratio < RESOLVE_REL) & (size > 0.0)
        if small.any():
            count += int(small.sum())
            smallest = min(smallest, float(ratio[small].min()))
    return count, (smallest if count else 1.0)


def texture_arrays(textures) -> tuple[np.ndarray, np.ndarray]:
    """(tex_info, tex_data) for `read_texture`'s (texels, encoding) pairs. tex_data is bytes:
    image.texel_tables (float32, 2 x 256) first, then each texture as stored (uint8 RGBA, or
    float32 RGBA), 4-byte aligned. tex_info rows: (offset, width, height, encoding), the
    offset counted in the texture's own elements (bytes for 8-bit, float32 for float)."""
    from renderer.image import TEX_FLOAT, texel_tables
    if not textures:
        return np.zeros((0, 4), np.int64), np.zeros(0, np.uint8)
    parts = [texel_tables().reshape(-1).view(np.uint8)]
    at = parts[0].size
    tex_info = np.zeros((len(textures), 4), np.int64)
    for i, (t, encoding) in enumerate(textures):
        tex_info[i] = (at // 4 if encoding == TEX_FLOAT else at, t.shape[1], t.shape[0],
                       encoding)
        parts.append(np.ascontiguousarray(t).reshape(-1).view(np.uint8))
        at += parts[-1].size
    return tex_info, np.concatenate(parts)


def pack(scene: ir.Scene, width: int | None = None, height: int | None = None,
         alpha: bool = False) -> Packed:
    width, height = image_size(scene.settings, width, height)
    pk = _Packer()
    pk.instanced = {k for k, n in instance_placements(scene.objects).items() if n >= INSTANCE_FROM}
    pk.camera = np.array(scene.camera.location, float)
    run: list[tuple] = []  # plain spheres (`spheres`) or other primitives (`primitives`)
    packer = None
    for top, obj in numbered(scene.objects):
        if type(obj) is ir.SphereRun:
            this = pk.spheres
        elif type(obj.shape) not in _BLOCK_TYPES:
            this = pk.placements if obj.transforms and id(obj.shape) in pk.instanced else None
        elif (type(obj.shape) is ir.Sphere and not obj.transforms and not obj.inverse
              and packer != pk.primitives):  # (plain spheres: in a run of primitives, with it)
            this = pk.spheres
        else:
            this = pk.primitives
        if this != packer and run:  # (bound methods: equal, not identical)
            packer(run)
            run = []
        packer = this
        if this is None:
            pk.walk(obj, EYE4, None, None, top, 0)
        else:
            run.append((top, obj))
    if run:
        packer(run)
    pk.frames()

    # Items: bounded ones go into the BVH, the rest (`unbounded`) are tested one by one.
    item_kind, item_index, item_flags = pk.item_arrays()
    box_lo, box_hi = pk.item_boxes()
    finite_lo = _rows_all(np.isfinite(box_lo))
    ok = finite_lo & _rows_all(np.isfinite(box_hi)) & _rows_all(box_lo <= box_hi)
    bounded = np.flatnonzero(ok)
    if len(bounded) and bounded[-1] - bounded[0] + 1 == len(bounded):  # (one run: a view)
        lo, hi = box_lo[bounded[0]:bounded[-1] + 1], box_hi[bounded[0]:bounded[-1] + 1]
    else:
        lo, hi = box_lo[ok], box_hi[ok]
    tiny, tiny_ratio = _unresolved(lo, hi)
    empty = finite_lo & _rows_all(box_lo > box_hi)  # an empty intersection: dropped
    unbounded = np.flatnonzero(~ok & ~empty).tolist()
    if len(bounded) <= DIRECT_ITEMS and not pk.definitions:
        # The hierarchy would be one leaf: its single box decides little for a few items and
        # costs about a primitive test per ray, so they are tested one by one instead.
        # (Not with instances: their meshes' trees follow the top-level tree, node 0 on.)
        unbounded, bounded, lo, hi = unbounded + bounded.tolist(), bounded[:0], lo[:0], hi[:0]
    # The untransformed spheres and planes among the items outside the BVH get loops of their
    # own in the kernel, the kind known (no dispatch per item: 15 % of the classic scene's
    # time): direct_f holds their parameters (centre and radius; unit normal and offset),
    # direct_i their primitive and item flags, direct_n how many of each, spheres first.
    # The rest (CSG, other kinds, transformed) stay in `unbounded`; scene order in each.
    direct = {K_SPHERE: [], K_PLANE: []}
    rest = []
    for i in unbounded:
        p = pk.prims.get(int(item_index[i])) if item_kind[i] == ITEM_PRIM else None
        if p is not None and not p["hasx"] and p["kind"] in DIRECT_KINDS:
            direct[p["kind"]].append(i)
        else:
            rest.append(i)
    unbounded = rest
    direct_items = direct[K_SPHERE] + direct[K_PLANE]
    b_lo, b_hi, b_a, b_n, b_axis, b_items = bvh.build(lo, hi)
    bvh_items = bounded.astype(np.int32)[b_items] if len(bounded) else np.zeros(0, np.int32)
    # Each instanced mesh's tree, over its triangles in its own space, after the top-level
    # one: child and item numbers shifted, leaves listing primitives. An instance's row
    # names its root in I_NODE.
    parts = [(b_lo, b_hi, b_a, b_n, b_axis, bvh_items)]
    roots = {}
    n_nodes, n_items = len(b_a), len(bvh_items)
    for _, block, _, _ in pk.definitions.values():
        m_lo, m_hi, m_a, m_n, m_axis, m_items = bvh.build(block.lo, block.hi)
        m_a = np.where(m_n > 0, m_a + n_items, m_a + n_nodes)
        parts.append((m_lo, m_hi, m_a, m_n, m_axis, block.start + np.asarray(m_items)))
        roots[id(block)] = n_nodes
        n_nodes, n_items = n_nodes + len(m_a), n_items + len(m_items)
    for p in pk.prims.values():
        if "definition" in p:
            p["node"] = roots[id(p["definition"])]
    if len(parts) > 1:
        b_lo, b_hi, b_a, b_n, b_axis, bvh_items = (np.concatenate([q[k] for q in parts])
                                                   for k in range(6))

    # The camera's interior list: every object containing the camera (docs/pov-semantics.md 1.4).
    init = np.zeros(MAX_INTERIORS + 1, np.int32)
    loc = np.array(scene.camera.location, float)
    seen = []
    near = _near_camera(item_kind, box_lo, box_hi, loc)
    at = 0
    for it in pk.items:
        i, at = at, at + (len(it.params) if isinstance(it, _Block) else 1)
        if isinstance(it, _Block):
            inside = (it.column("flags") & FLAG_INVERSE) != 0
            kinds = it.column("kind")
            for k in np.flatnonzero(near[i:i + len(it.params)]):
                inside[k] ^= _inside_prim(dict(kind=int(kinds[k]), p=it.params[k],
                                               ofw=EYE_ROWS if it.ofw is None else it.ofw[k]),
                                          loc)
            owners = it.column("interior")
            for owner in owners[inside].tolist():
                if owner not in seen and len(seen) < MAX_INTERIORS:
                    seen.append(owner)
            continue
        elif it[0] == ITEM_INSTANCE:  # triangles: no inside
            continue
        elif it[0] == ITEM_PRIM:
            p = pk.prims[it[1]]
            solid_inside = near[i] and _inside_prim(p, loc)
            inside = solid_inside != bool(p["flags"] & FLAG_INVERSE)
            owner = p["interior"]
        else:
            inside = _inside_node(pk, it[1], loc)
            owner = pk.prims[_first_leaf(pk, it[1])]["interior"]
        if inside and owner not in seen and len(seen) < MAX_INTERIORS:
            seen.append(owner)
    init[0] = len(seen)
    init[1:1 + len(seen)] = seen

    area_w: list[float] = []
    lf, li = _pack_lights(scene, area_w)

    direction, right, up = camera_basis(scene.camera, width, height)
    cam = np.zeros(13)
    cam[CAM_ORTHO] = 1.0 if scene.camera.kind == "orthographic" else 0.0
    cam[CAM_LOCATION:CAM_LOCATION + 3] = scene.camera.location
    cam[CAM_DIRECTION:CAM_DIRECTION + 3] = direction
    cam[CAM_RIGHT:CAM_RIGHT + 3] = right
    cam[CAM_UP:CAM_UP + 3] = up

    st = scene.settings
    settings = np.zeros(N_SETTINGS)
    bg = st.background
    settings[S_BACKGROUND:S_BACKGROUND + 3] = np.array(bg.rgb) * (1.0 - bg.transmit)
    settings[S_AMBIENT_LIGHT:S_AMBIENT_LIGHT + 3] = st.ambient_light
    settings[S_MAX_LEVEL] = st.max_trace_level
    settings[S_ADC] = st.adc_bailout
    settings[S_WIDTH], settings[S_HEIGHT] = width, height
    settings[S_ALPHA] = 1.0 if alpha else 0.0
    settings[S_SKIP_CAMERA], settings[S_SKIP_SHADOW] = 0, FLAG_NO_SHADOW
    size = scene_scale(scene, pk)
    settings[S_SHADOW_TOL] = SHADOW_TOLERANCE * min(1.0, size)
    settings[S_MAX_DIST] = MAX_DISTANCE * max(1.0, size / MAX_DISTANCE_SCENE)
    # (an orthographic camera's rays start anywhere on its image plane: half its right and up
    # vectors from the location)
    reach = np.abs(scene.camera.location).max() + (
        0.5 * (np.abs(right).max() + np.abs(up).max()) if scene.camera.kind == "orthographic"
        else 0.0)
    settings[S_OFFSET_FLOOR] = min(1.0, size) + reach
    settings[S_TINY], settings[S_TINY_RATIO] = tiny, tiny_ratio
    settings[S_SHADOW_CACHE] = 1.0

    tex_info, tex_data = texture_arrays(pk.textures)

    n_slots = 2 * SLOT_THREADS if pk.definitions else 0
    prim_f = np.zeros((pk.n_prims + n_slots, N_PRIM_F))
    prim_i = np.zeros((pk.n_prims + n_slots, 8), np.int32)
    if n_slots:  # (a kind the scene has, so that the slots add none to its kernel)
        prim_i[pk.n_prims:, I_KIND] = next(iter(pk.definitions.values()))[1].kind
        prim_i[pk.n_prims:, I_NODE] = -1
    settings[S_SLOTS] = pk.n_prims if n_slots else -1
    if pk.prims:  # column by column
        at, prims = list(pk.prims), list(pk.prims.values())
        prim_f[at, :18] = [p["p"] for p in prims]
        prim_f[at, X_OFW:X_OFW + 12] = [p["ofw"] for p in prims]
        prim_f[at, X_WFO:X_WFO + 12] = [p["wfo"] for p in prims]
        prim_i[at] = [(p["kind"], p["hasx"], p["mat"], p["interior"], p["object"], p["flags"],
                       p["pattern"], p["node"]) for p in prims]
        # Hit points carry errors relative to the primitive's own coordinates (a huge sphere
        # far below the origin), not only to the hit's: offsets scale with both.
        bounded_p = [i for i, p in pk.prims.items() if p["lo"] is not None]
        if bounded_p:
            ends = np.abs(np.array([(pk.prims[i]["lo"], pk.prims[i]["hi"]) for i in bounded_p]))
            prim_f[bounded_p, X_SCALE] = ends.reshape(len(bounded_p), -1).max(axis=1)
        for i, p in pk.prims.items():
            if p["lo"] is None:
                scale = getattr(SHAPES[p["kind"]], "scale", None)
                prim_f[i, X_SCALE] = scale(p["p"]) if scale else 0.0
    for b in pk.blocks:
        rows = slice(b.start, b.start + len(b.params))
        _write_params(prim_f[rows], b.params)
        prim_f[rows, X_OFW:X_OFW + 12] = EYE_ROWS if b.ofw is None else b.ofw
        prim_f[rows, X_WFO:X_WFO + 12] = EYE_ROWS if b.wfo is None else b.wfo
        scale = prim_f[rows, X_SCALE]  # (a view)
        for at in range(0, len(b.params), _MESH_CHUNK):  # (in chunks, as _unresolved)
            part = slice(at, at + _MESH_CHUNK)
            scale[part] = _reach(b.lo[part], b.hi[part])
        columns = (b.column("kind"), b.column("hasx") if b.hasx is not None else 0,
                   b.column("mat"), b.column("interior"), b.column("object"),
                   b.column("flags"), b.column("pattern"), -1)
        for c, column in enumerate(columns):  # (I_KIND .. I_NODE, a column at a time)
            prim_i[rows, c] = column
    nodes = pk.pig_nodes  # (column by column: row by row cost 4 microseconds a pigment)
    pig_f = np.zeros((len(nodes), N_PIG_F))
    pig_f[:, PG_COLOR:PG_COLOR + 5] = np.array([g["color"] for g in nodes], float).reshape(-1, 5)
    pig_f[:, PG_X:PG_X + 12] = EYE_ROWS
    for i, g in enumerate(nodes):  # (patterns alone have a space and a direction)
        if g["kind"] != P_SOLID:
            pig_f[i, PG_X:PG_X + 12], pig_f[i, PG_DIR:PG_DIR + 3] = g["x"], g["dir"]
    pig_i = np.array([(g["kind"], g["a"], g["b"]) for g in nodes], np.int32).reshape(-1, 3)
    node_i = np.array([(n["op"], n["flags"], n["parent"], n["end"], n["prim"])
                       for n in pk.nodes], np.int32).reshape(-1, 5)
    # A leaf's box is its primitive's world bounds (those the BVH holds it by); the kernel
    # skips the leaf's ray test where the ray misses it, and its inside test for a point
    # outside it (renderer/kernel/csg.py), so a kind whose inside reaches beyond its surface
    # (INSIDE_BOUNDED False: a disc) gets none. A tree's root has the box of its surfaces
    # (node_box: planes bound an intersection), and in N_REACH and N_SCALE what a probe may
    # reach beyond it (see halfspace_pad): a ray that misses it, so widened, has no hit the
    # tree keeps; a tree of a kind whose hits may be off by more than the rounding (offset_size:
    # the torus, the prism) gets no box. Other nodes: infinite (not used).
    def leaf_box(n):
        p = pk.prims[n["prim"]] if n["op"] == OP_LEAF else None
        if (p is None or p["lo"] is None
                or not getattr(SHAPES[p["kind"]], "INSIDE_BOUNDED", True)):
            return (*INF3[0], *INF3[1], 0.0, 0.0)
        return (*p["lo"], *p["hi"], 0.0, 0.0)

    node_f = np.array([leaf_box(n) for n in pk.nodes], float).reshape(-1, N_NODE_F)
    for root in item_index[item_kind == ITEM_CSG].tolist():
        leaves = [pk.nodes[j]["prim"] for j in range(root, pk.nodes[root]["end"])
                  if pk.nodes[j]["op"] == OP_LEAF]
        if any(hasattr(SHAPES[pk.prims[q]["kind"]], "offset_size") for q in leaves):
            continue
        lo, hi, grow = pk.node_box(root, surface=True)  # (item_boxes found it: memoised)
        node_f[root] = (*lo, *hi, *probe_reach(grow or 1.0, lo, hi, pk.tree_scale(root)))

    def mat2(rows, width_):
        return np.ascontiguousarray(np.array(rows, dtype=np.float64).reshape(-1, width_))

    mat_f = pk.material_rows()
    settings[S_ORDERED_SHADOWS] = float(np.any((mat_f[:, M_OPAQUE] == 0.0)
                                               & (mat_f[:, M_FADE_DIST] != 0.0)))
    return Packed(
        prim_f=prim_f, prim_i=prim_i,
        item_i=np.stack([item_kind, item_index, item_flags], axis=1).astype(np.int32),
        bvh_f=np.ascontiguousarray(np.hstack([b_lo, b_hi])),
        bvh_i=np.ascontiguousarray(np.stack([b_a, b_n, b_axis], axis=1).astype(np.int32)),
        bvh_items=np.ascontiguousarray(bvh_items, np.int32),
        unbounded=np.array(unbounded, np.int32),
        direct_f=np.ascontiguousarray(prim_f[item_index[direct_items], :4].reshape(-1, 4)),
        direct_i=np.stack([item_index[direct_items], item_flags[direct_items]],
                          axis=1).astype(np.int32).reshape(-1, 2),
        direct_n=np.array([len(direct[K_SPHERE]), len(direct[K_PLANE])], np.int32),
        node_i=node_i, node_f=node_f,
        mat_f=mat_f, interior_ior=np.array(pk.interiors, np.float64),
        pattern_x=mat2(pk.patterns, 12), pig_f=pig_f, pig_i=pig_i, cmap=mat2(pk.cmap, 6),
        tex_data=tex_data, tex_info=tex_info, light_f=np.ascontiguousarray(lf), light_i=li,
        area_w=np.array(area_w, np.float64), cam=cam, settings=settings, init_interiors=init,
    )


def _first_leaf(pk, node):
    n = node
    while pk.nodes[n]["op"] != OP_LEAF:
        n += 1
    return pk.nodes[n]["prim"]


def max_csg_leaves(S: Packed) -> int:
    """The largest number of leaves under one CSG root (sizes the kernels' scratch)."""
    best = 0
    for r in S.item_i[S.item_i[:, 0] == ITEM_CSG, 1].tolist():  # (not a loop over every item)
        best = max(best, int(np.sum(S.node_i[r:S.node_i[r, N_END], N_PRIM] >= 0)))
    return best
