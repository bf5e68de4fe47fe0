"""Pigments evaluated by the kernel at chosen points: POV-Ray's checker cell rule (with its
boundary bias and nested, transformed checkers), gradient colour maps and wrapping, and image
maps (planar, top row at y = 1, repeat or once, nearest and bilinear, alpha as transmit)."""

from __future__ import annotations

import numpy as np
import pytest

from lang import ir
from renderer.specialise import kernel_module
from renderer.image import Image
from renderer.pack import pack

from test_render_helpers import color, material, obj, scene

K = kernel_module(python_calls=True)  # the all-features kernel, callable from Python

RED, BLUE, GREEN = color(1, 0, 0), color(0, 0, 1), color(0, 1, 0)


def pig_at(pigment, points, transforms=()):
    S = pack(scene([obj(ir.Sphere((0.0, 0.0, 0.0), 1.0), material(pigment=pigment),
                        transforms=transforms)]))
    return [np.array(K.pigment_at(S, 0, tuple(map(float, p)))) for p in points]


def test_checker_cell_rule_and_boundary_bias():
    c = ir.Checker(ir.Solid(RED), ir.Solid(BLUE))
    pts = [(0.5, 0.5, 0.5), (1.5, 0.5, 0.5), (1.5, 1.5, 0.5), (-0.5, 0.5, 0.5),
           (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (-1e-12, 0.2, 0.2), (2.0 - 1e-12, 0.1, 0.1)]
    want = [RED, BLUE, RED, BLUE, RED, BLUE, RED, RED]
    # (-1e-12 and 2 - 1e-12 round up into the upper cells 0 and 2: the +1e-10 bias)
    for got, w in zip(pig_at(c, pts), want):
        assert np.allclose(got[:3], w.rgb)


def test_nested_transformed_checker_follows_the_object():
    inner = ir.Checker(ir.Solid(RED), ir.Solid(GREEN), (ir.Scale((0.5, 0.5, 0.5)),))
    c = ir.Checker(inner, ir.Solid(BLUE), (ir.Scale((2.0, 2.0, 2.0)),))
    # The object is moved by +10 in x: its pattern moves with it.
    got = pig_at(c, [(10.1, 0.2, 0.2), (10.6, 0.2, 0.2), (12.5, 0.2, 0.2)],
                 (ir.Translate((10.0, 0.0, 0.0)),))
    # Outer cells are 2 wide; inner cells (inside the even outer cell) are 1 wide.
    assert np.allclose(got[0][:3], RED.rgb)
    assert np.allclose(got[1][:3], RED.rgb)
    assert np.allclose(got[2][:3], BLUE.rgb)
    got = pig_at(c, [(11.5, 0.2, 0.2)], (ir.Translate((10.0, 0.0, 0.0)),))
    assert np.allclose(got[0][:3], GREEN.rgb)


def test_gradient_interpolates_all_channels_and_wraps():
    cmap = ((0.0, color(0, 0, 0, 0.0, 0.0)), (0.5, color(1, 0, 0, 0.4, 0.0)),
            (1.0, color(1, 1, 1, 0.0, 1.0)))
    g = ir.Gradient((0.0, 2.0, 0.0), cmap)  # normalised to y
    got = pig_at(g, [(0.0, 0.25, 0.0), (0.0, 0.75, 0.0), (5.0, 1.25, 3.0), (0.0, -0.25, 0.0)])
    assert np.allclose(got[0], (0.5, 0.0, 0.0, 0.2, 0.0))
    assert np.allclose(got[1], (1.0, 0.5, 0.5, 0.2, 0.5))
    assert np.allclose(got[2], got[0])   # r > 1 wraps with fmod
    assert np.allclose(got[3], got[1])   # negative r wraps to 1 + r


@pytest.fixture(scope="module")
def texture(tmp_path_factory):
    """A 4x2 linear EXR: row 0 (top) red-ish ramp, row 1 blue-ish; alpha 0.5 in one texel."""
    rgb = np.zeros((2, 4, 3), np.float32)
    for x in range(4):
        rgb[0, x] = (x / 3, 0.0, 0.0)
        rgb[1, x] = (0.0, 0.0, x / 3)
    alpha = np.ones((2, 4), np.float32)
    alpha[1, 3] = 0.5
    path = tmp_path_factory.mktemp("tex") / "t.exr"
    Image(rgb * alpha[..., None], alpha, np.zeros((2, 4), np.int32)).save(path, float32=True,
                                                                           alpha=True)
    return str(path)


def test_image_map_nearest_orientation_and_repeat(texture):
    im = ir.ImageMap(texture)
    got = pig_at(im, [(0.1, 0.9, 0.0), (0.9, 0.9, 0.0), (0.1, 0.1, 0.0), (1.1, 1.9, 7.0),
                      (0.9, 0.1, 0.0)])
    assert np.allclose(got[0][:3], (0.0, 0.0, 0.0))      # top-left texel
    assert np.allclose(got[1][:3], (1.0, 0.0, 0.0))      # top-right
    assert np.allclose(got[2][:3], (0.0, 0.0, 0.0))      # bottom-left
    assert np.allclose(got[3], got[0])                   # repeats, z ignored
    assert np.isclose(got[4][4], 0.5)                    # alpha 0.5 -> transmit 0.5


def test_image_map_once_and_bilinear(texture):
    once = ir.ImageMap(texture, once=True)
    got = pig_at(once, [(1.5, 0.5, 0.0), (0.5, 0.5, 0.0)])
    assert got[0][4] == 1.0 and got[1][4] < 1.0          # clear outside the unit square
    bil = ir.ImageMap(texture, interpolate="bilinear")
    # Halfway between the centres of texels (1, 0) and (2, 0) in the top row.
    got = pig_at(bil, [(0.5, 0.75, 0.0)])
    assert np.allclose(got[0][:3], (0.5, 0.0, 0.0), atol=1e-6)


@pytest.mark.parametrize("alpha", [False, True])
def test_an_8bit_image_map_samples_as_its_float_copy(tmp_path, alpha):
    """An 8-bit picture is packed as stored (4 bytes a texel, decoded by table in the
    kernel) and samples exactly as the same texels stored as float32 do, nearest and
    bilinear, alpha included."""
    from renderer.image import load_texture
    rng = np.random.default_rng(5)
    rgb = rng.random((9, 13, 3)).astype(np.float32)
    a = (rng.random((9, 13)) * 0.8 + 0.2).astype(np.float32) if alpha else np.ones((9, 13),
                                                                                  np.float32)
    eight = tmp_path / "t8.png"
    Image(rgb * a[..., None], a, np.zeros((9, 13), np.int32)).save(eight, alpha=alpha)
    lin = load_texture(eight)
    floats = tmp_path / "t32.exr"
    # (as stored: the EXR's colour is read as it is, the PNG's straight colour too)
    Image(lin[..., :3], lin[..., 3], np.zeros((9, 13), np.int32)).save(floats, float32=True,
                                                                        alpha=True)
    S8 = pack(scene([obj(ir.Sphere((0.0, 0.0, 0.0), 1.0),
                         material(pigment=ir.ImageMap(str(eight))))]))
    assert S8.tex_data.nbytes == 2 * 256 * 4 + 9 * 13 * 4  # the tables, then 4 bytes a texel
    pts = [tuple(map(float, p)) for p in rng.random((200, 3)) * 3 - 1]
    for interpolate in ("nearest", "bilinear"):
        got = pig_at(ir.ImageMap(str(eight), interpolate=interpolate), pts)
        want = pig_at(ir.ImageMap(str(floats), interpolate=interpolate), pts)
        np.testing.assert_array_equal(np.array(got), np.array(want))
