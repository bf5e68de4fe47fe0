"""renderer.image: encoding, round trips, atomic writes, loading."""

import shutil
import subprocess

import numpy as np
import pytest

from renderer import image as image_mod
from renderer.image import (Image, ImageReadError, ImageWriteError, load_image, load_texture,
                            quantize, srgb_decode, srgb_encode)

# Quantization step bounds (in linear units near 1) for the round-trip tolerances.
TOL_PNG8 = 0.5 / 255 * 13  # sRGB slope is at most 12.92 in linear-per-code terms
TOL_PNG16 = 0.5 / 65535 * 13
TOL_HALF = 2.0**-10  # half float has 10 mantissa bits


def make_image(height=6, width=8, seed=0):
    rng = np.random.default_rng(seed)
    rgb = rng.random((height, width, 3)).astype(np.float32)
    alpha = np.ones((height, width), np.float32)
    alpha[0, :] = rng.random(width).astype(np.float32) * 0.9 + 0.1
    rgb[0] *= alpha[0, :, None]  # premultiplied
    ids = np.arange(height * width, dtype=np.int32).reshape(height, width) - 1
    return Image(rgb, alpha, ids)


# --- transfer functions ------------------------------------------------------------------

def test_known_srgb_values_match_pov_ray():
    # Linear 0.5 -> 188 is docs/pov-semantics.md's verified value; 0.35 -> 160 likewise.
    lin = np.array([0.0, 0.002, 0.2, 0.35, 0.5, 1.0, 1.5, -0.1])
    assert quantize(srgb_encode(lin), 8).tolist() == [0, 7, 124, 160, 188, 255, 255, 0]
    assert quantize(srgb_encode(np.array([0.5])), 16)[0] == 48192  # floor(0.735357*65535+.5)


def test_srgb_decode_inverts_encode():
    x = np.linspace(-0.01, 2.0, 2001)
    np.testing.assert_allclose(srgb_decode(srgb_encode(x)), x, atol=1e-12)


def test_quantize_maps_nan_to_zero():
    assert quantize(np.array([np.nan, np.inf]), 8).tolist() == [0, 255]


# --- round trips -------------------------------------------------------------------------

@pytest.mark.parametrize("name, kwargs, tol, decoded", [
    ("a.png", {}, TOL_PNG8, True),
    ("a16.png", {"bits": 16}, TOL_PNG16, True),
    ("lin.png", {"linear": True}, 0.5 / 65535 + 1e-7, False),
    ("h.exr", {}, TOL_HALF, False),
    ("f.exr", {"float32": True}, 0.0, False),
])
def test_round_trip(tmp_path, name, kwargs, tol, decoded):
    img = make_image()
    img.save(tmp_path / name, **kwargs)
    px, info = load_image(tmp_path / name)
    assert px.shape == (img.height, img.width, 3) and px.dtype == np.float32
    assert info["decoded_srgb"] is decoded
    np.testing.assert_allclose(px, img.rgb, atol=tol, rtol=0 if tol else 0)


def test_png8_bytes_are_pov_ray_encoding(tmp_path):
    img = Image(np.full((2, 3, 3), 0.5, np.float32), np.ones((2, 3)), np.zeros((2, 3)))
    img.save(tmp_path / "g.png")
    px, _ = load_image(tmp_path / "g.png")
    np.testing.assert_array_equal(np.round(srgb_encode(px) * 255), 188)


def test_png_rows_use_the_sub_filter(tmp_path):
    """PNG rows are written with the Sub filter (image.PNG_FILTER_SUB), not libpng's
    try-all-five default: every row's filter-type byte in the inflated IDAT data is 1."""
    import struct
    import zlib
    img = make_image(height=5, width=7)
    img.save(tmp_path / "f.png")
    data = (tmp_path / "f.png").read_bytes()
    pos, idat = 8, b""
    while pos < len(data):
        n, tag = struct.unpack(">I4s", data[pos:pos + 8])
        if tag == b"IDAT":
            idat += data[pos + 8:pos + 8 + n]
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = 1 + 7 * 3
    assert len(raw) == 5 * stride
    assert [raw[y * stride] for y in range(5)] == [1] * 5


def test_png_alpha_is_straight(tmp_path):
    img = make_image()
    img.save(tmp_path / "a.png", alpha=True, bits=16)
    px, info = load_image(tmp_path / "a.png")
    assert px.shape[2] == 4 and info["alpha_channel"] == 3 and not info["premultiplied"]
    np.testing.assert_allclose(px[..., 3], img.alpha, atol=1e-5)
    straight = img.rgb / img.alpha[..., None]
    np.testing.assert_allclose(px[..., :3], straight, atol=TOL_PNG16)


def test_exr_alpha_is_premultiplied(tmp_path):
    img = make_image()
    img.save(tmp_path / "a.exr", alpha=True, float32=True)
    px, info = load_image(tmp_path / "a.exr")
    assert info["premultiplied"]
    np.testing.assert_array_equal(px[..., :3], img.rgb)
    np.testing.assert_array_equal(px[..., 3], img.alpha)


def test_exr_is_unclipped(tmp_path):
    rgb = np.full((2, 2, 3), 3.5, np.float32)
    Image(rgb, np.ones((2, 2)), np.zeros((2, 2))).save(tmp_path / "hdr.exr")
    assert load_image(tmp_path / "hdr.exr")[0].max() == 3.5


def test_ids_round_trip(tmp_path):
    img = make_image()
    img.save_ids(tmp_path / "ids.exr")
    px, _ = load_image(tmp_path / "ids.exr")
    np.testing.assert_array_equal(px[..., 0].astype(np.int32), img.object_ids)


def test_load_texture_adds_opaque_alpha(tmp_path):
    img = make_image()
    img.save(tmp_path / "t.png", bits=16)
    tex = load_texture(tmp_path / "t.png")
    assert tex.shape == (img.height, img.width, 4)
    np.testing.assert_array_equal(tex[..., 3], 1.0)
    np.testing.assert_allclose(tex[0, :, :3], img.rgb[0], atol=TOL_PNG16)  # row 0 = top


def _texture_as_floats(path):
    """The first release's texture loader: every picture decoded whole to float32."""
    px, info = load_image(path)
    a = info["alpha_channel"]
    colour = [c for c in range(px.shape[2]) if c != a]
    rgb = np.repeat(px[..., colour], 3, axis=2) if len(colour) == 1 else px[..., colour[:3]]
    alpha = px[..., a] if a >= 0 else np.ones(px.shape[:2], np.float32)
    return np.dstack([rgb, alpha]).astype(np.float32)


def _grey_png(path, linear=False):
    import OpenImageIO as oiio
    spec = oiio.ImageSpec(16, 16, 1, oiio.UINT8)
    spec.attribute("oiio:ColorSpace", "lin_rec709" if linear else "sRGB")
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec)
    assert out.write_image(np.arange(256, dtype=np.uint8).reshape(16, 16, 1))
    out.close()
    return path


@pytest.mark.parametrize("name, kwargs, stored", [
    ("rgb8.png", {}, image_mod.TEX_SRGB8), ("rgba8.png", {"alpha": True}, image_mod.TEX_SRGB8),
    ("rgb8.ppm", {}, image_mod.TEX_SRGB8), ("rgb8.tif", {}, image_mod.TEX_SRGB8),
    ("rgb16.png", {"bits": 16}, image_mod.TEX_FLOAT),
    ("lin16.png", {"linear": True}, image_mod.TEX_FLOAT),
    ("h.exr", {"alpha": True}, image_mod.TEX_FLOAT), ("grey8.png", None, image_mod.TEX_SRGB8),
    ("greylin8.png", None, image_mod.TEX_LINEAR8),
])
def test_textures_are_kept_as_stored_and_decode_as_before(tmp_path, name, kwargs, stored):
    """8-bit pictures stay 8-bit (4 bytes a texel, not 16) and decode through
    image.texel_tables to exactly the floats the whole-picture decoder gives."""
    path = tmp_path / name
    if kwargs is None:
        _grey_png(path, linear=name.startswith("greylin"))
    else:
        make_image(16, 16, seed=3).save(path, **kwargs)
    texels, encoding = image_mod.read_texture(path)
    assert encoding == stored
    assert texels.dtype == (np.float32 if stored == image_mod.TEX_FLOAT else np.uint8)
    assert texels.shape == (16, 16, 4)
    np.testing.assert_array_equal(image_mod.texture_linear(texels, encoding),
                                  _texture_as_floats(path))
    np.testing.assert_array_equal(load_texture(path), _texture_as_floats(path))


def test_repr_png_decodes_to_pixels(tmp_path):
    img = make_image()
    data = img._repr_png_()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    (tmp_path / "r.png").write_bytes(data)
    px, _ = load_image(tmp_path / "r.png")
    np.testing.assert_allclose(px, img.rgb, atol=TOL_PNG8)


# --- errors and atomicity ----------------------------------------------------------------

def test_unknown_extension(tmp_path):
    with pytest.raises(ValueError, match=r"\.png, \.tif, .*\.exr, \.hdr"):
        make_image().save(tmp_path / "a.bmp")
    assert list(tmp_path.iterdir()) == []


def test_bad_options():
    img = make_image()
    with pytest.raises(ValueError, match="8 or 16"):
        img.save("x.png", bits=12)
    with pytest.raises(ValueError, match="16-bit PNG only"):
        img.save("x.png", bits=8, linear=True)


def test_failed_write_leaves_no_file_and_keeps_existing(tmp_path, monkeypatch):
    target = tmp_path / "keep.png"
    make_image(seed=1).save(target)
    before = target.read_bytes()

    def half_write(path, *args):
        path.write_bytes(b"\x89PNG partial")  # a partial file, then the writer dies
        raise ImageWriteError("disk full (simulated)")

    monkeypatch.setattr(image_mod, "_write_file", half_write)
    with pytest.raises(ImageWriteError, match="simulated"):
        make_image(seed=2).save(target)
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["keep.png"]


def test_interrupted_rename_cleans_up(tmp_path, monkeypatch):
    def broken_replace(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(image_mod.os, "replace", broken_replace)
    with pytest.raises(KeyboardInterrupt):
        make_image().save(tmp_path / "a.exr")
    assert list(tmp_path.iterdir()) == []


def test_missing_directory_is_a_clear_error(tmp_path):
    gone = tmp_path / "gone"
    with pytest.raises(ImageWriteError, match="gone"):
        make_image().save(gone / "a.png")
    assert not gone.exists()


def test_directory_vanishing_during_write(tmp_path, monkeypatch):
    folder = tmp_path / "out"
    folder.mkdir()
    real_write = image_mod._write_file

    def vanish_then_write(path, *args):
        folder.rmdir()
        real_write(path, *args)

    monkeypatch.setattr(image_mod, "_write_file", vanish_then_write)
    with pytest.raises(ImageWriteError, match=r"out/a\.exr"):
        make_image().save(folder / "a.exr")
    assert list(tmp_path.iterdir()) == []


def test_read_errors(tmp_path):
    with pytest.raises(ImageReadError, match="no such file"):
        load_image(tmp_path / "missing.exr")
    (tmp_path / "junk.png").write_bytes(b"not an image")
    with pytest.raises(ImageReadError, match="junk.png"):
        load_image(tmp_path / "junk.png")
    assert issubclass(ImageReadError, OSError)


# --- against POV-Ray itself --------------------------------------------------------------

POV_FLAT = """#version 3.7;
global_settings { assumed_gamma 1.0 }
camera { location <0,0,-5> look_at 0 right x*4/3 }
plane { -z, 0 pigment { rgb <0.5, 0.2, 0.002> } finish { ambient 1 diffuse 0 } }
"""


@pytest.mark.skipif(shutil.which("povray") is None, reason="POV-Ray not installed")
@pytest.mark.parametrize("options, ours", [
    (["+FN"], {}),
    (["+FN16"], {"bits": 16}),
    (["+FN16", "File_Gamma=1.0"], {"linear": True}),
])
def test_png_matches_pov_ray_pixels(tmp_path, options, ours):
    (tmp_path / "flat.pov").write_text(POV_FLAT)
    subprocess.run(["povray", "-W8", "-H6", "-A", "-D", "-GA", *options, "+Opov.png",
                    "flat.pov"], cwd=tmp_path, check=True, capture_output=True)
    rgb = np.broadcast_to(np.array([0.5, 0.2, 0.002], np.float32), (6, 8, 3))
    Image(rgb, np.ones((6, 8)), np.zeros((6, 8))).save(tmp_path / "ours.png", **ours)
    pov, pov_info = load_image(tmp_path / "pov.png")
    mine, my_info = load_image(tmp_path / "ours.png")
    assert pov_info["decoded_srgb"] == my_info["decoded_srgb"]
    np.testing.assert_array_equal(pov, mine)


def test_table_srgb8_encoder_is_the_formula_bit_for_bit():
    from renderer.image import _srgb8_table, encode_srgb8
    patterns = np.arange(0, 0x3F800001, 7919, dtype=np.int64).astype(np.int32)
    x = patterns.view(np.float32)
    thresholds = np.unique(_srgb8_table()[1])
    thresholds = thresholds[np.isfinite(thresholds)]
    near = np.concatenate([np.nextafter(thresholds, np.float32(0)), thresholds,
                           np.nextafter(thresholds, np.float32(2))]).astype(np.float32)
    odd = np.array([0.0, -0.0, -1e-30, -2.0, 1.0, 1.5, np.inf, -np.inf, np.nan, 1e-45,
                    0.0031308], np.float32)
    x = np.concatenate([x, near, odd])
    want = quantize(srgb_encode(x.astype(np.float64)), 8)
    got = encode_srgb8(x)
    assert got.dtype == np.uint8
    np.testing.assert_array_equal(got, want)
    assert len(thresholds) == 255  # every code boundary was found
