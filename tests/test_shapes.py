"""The shape registry (renderer/shapes): one module per primitive kind, the only list of
kinds; codes, names, flags, packing and the kernel's hooks all come from it."""

from __future__ import annotations

import typing

import numpy as np
import pytest

from lang import ir
from renderer import shapes, specialise, stats
from renderer.pack import _inside_prim, _primitive

HOOKS = ("pack", "hits", "inside", "normal")


def test_every_ir_primitive_has_exactly_one_module():
    concrete = [t for t in typing.get_args(ir.Shape) if t not in (ir.Mesh, ir.Csg)]
    assert sorted(t.__name__ for t in concrete) == sorted(s.IR.__name__ for s in shapes.SHAPES)
    assert len(shapes.BY_IR) == len(shapes.SHAPES)


@pytest.mark.parametrize("shape", shapes.SHAPES, ids=lambda s: s.NAME)
def test_each_module_holds_its_whole_kind(shape):
    for hook in HOOKS:
        if hook == "pack" and hasattr(shape, "parts"):
            hook = "parts"  # packed as pieces (a prism)
        assert callable(getattr(shape, hook)), (shape.NAME, hook)
    assert shape.NAME == shape.__name__.rsplit(".", 1)[1]


def test_codes_names_and_flags_follow_the_registry_order():
    assert shapes.KIND_NAMES == tuple(s.NAME for s in shapes.SHAPES)
    assert stats.KIND_NAMES is shapes.KIND_NAMES  # the statistics count kinds in this order
    assert specialise.SHAPE_FLAGS == tuple("F_" + s.NAME.upper() for s in shapes.SHAPES)
    assert set(specialise.SHAPE_FLAGS) <= set(specialise.FLAGS)
    assert shapes.SHAPES[shapes.K_SPHERE].NAME == "sphere"
    assert shapes.SHAPES[shapes.K_PLANE].NAME == "plane"


EXAMPLES = {
    "sphere": ir.Sphere((1.0, 2.0, 3.0), 0.5),
    "plane": ir.Plane((0.0, 2.0, 0.0), 1.0),
    "box": ir.Box((1.0, 1.0, 1.0), (-1.0, 0.0, 2.0)),
    "cylinder": ir.Cylinder((0.0, 0.0, 0.0), (0.0, 2.0, 0.0), 0.5, False),
    "cone": ir.Cone((0.0, 0.0, 0.0), 1.0, (0.0, 0.0, 2.0), 0.25, False),
    "disc": ir.Disc((0.0, 1.0, 0.0), (0.0, 1.0, 0.0), 1.0, 0.0),
    "torus": ir.Torus(1.0, 0.25),
    "triangle": ir.Triangle((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "smooth_triangle": ir.SmoothTriangle((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                                         (0.0, 0.0, 2.0), (0.0, 0.0, 1.0), (0.0, 0.0, 1.0)),
}


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_pack_gives_the_kind_its_row_and_bounds_that_hold_it(name):
    shape = EXAMPLES[name]
    kind, p, m, lo, hi = _primitive(shape)
    assert kind == shapes.CODE[name] and p.shape == (18,) and m.shape == (4, 4)
    module = shapes.SHAPES[kind]
    if lo is None:
        return
    # every canonical point found inside lies within the canonical bounds
    rng = np.random.default_rng(1)
    span = np.maximum(hi - lo, 1e-9)
    pts = lo - span + 3 * span * rng.random((2000, 3))
    inside = [bool(module.inside(p.reshape(1, -1), 0, tuple(map(float, x)))) for x in pts]
    assert any(inside) or name == "disc"
    for x, ins in zip(pts, inside):
        if ins and name != "disc":  # a disc's inside is a half-space (POV-Ray's)
            assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12), (name, x)


def test_the_python_inside_test_is_the_kernels():
    prim = {"kind": shapes.CODE["sphere"], "p": _primitive(EXAMPLES["sphere"])[1],
            "ofw": np.eye(4)[:3].reshape(12)}
    assert _inside_prim(prim, np.array([1.0, 2.0, 3.2]))
    assert not _inside_prim(prim, np.array([1.0, 2.0, 3.6]))
