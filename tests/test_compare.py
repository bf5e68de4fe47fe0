"""renderer.compare and `whitted compare`: the docs/validation.md protocol on a synthetic scene,
and on the shipped goldens.

The scene (160x120, rendered here in numpy with 4x4 box supersampling): a smooth background
gradient and a Lambert-shaded disc with a phong highlight. Each deliberately broken variant
must fail; an AA-noise-sized perturbation must pass. The shipped POV-Ray/whitted golden pairs
must pass without ids, and perturbed copies of them (the negative controls) must fail.
"""

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from renderer.compare import (EXPLAIN_DE, Limits, compare, delta_e_map, estimate_shift,
                              heatmap, heatmap_rgb, luminance, shift_explained_mask,
                              silhouette_mask, summary_table)
from renderer.compare_cli import _load_rgb
from renderer.compare_cli import main as cli_main
from renderer.image import Image, load_image

GOLDENS = Path(__file__).resolve().parents[1] / "goldens"
SHIPPED_PAIRS = sorted(p.name[:-len(".povray.exr")] for p in GOLDENS.glob("*.povray.exr")
                       if (GOLDENS / p.name.replace(".povray.", ".ours.")).exists())

WIDTH, HEIGHT = 160, 120
SUPERSAMPLE = 4  # samples per pixel along each axis
SHIFT_TOLERANCE_PX = 0.05  # the brief's accuracy target for the shift estimator


def render(dx=0.0, dy=0.0, highlight=True, light=1.0):
    """Linear RGB float32 (H, W, 3) and object ids (disc 0, background -1).

    dx, dy move the whole picture (a camera offset), in pixels.
    """
    n = SUPERSAMPLE
    sub = (np.arange(n) + 0.5) / n
    x = (np.arange(WIDTH)[:, None] + sub[None, :]).reshape(-1) - dx
    y = (np.arange(HEIGHT)[:, None] + sub[None, :]).reshape(-1) - dy
    X, Y = np.meshgrid(x, y)
    u, v = X / WIDTH, Y / HEIGHT
    background = np.stack([0.15 + 0.35 * u, 0.2 + 0.1 * v, 0.35 - 0.2 * u * v], axis=-1)
    cx, cy, radius = 0.5 * WIDTH, 0.5 * HEIGHT, 0.3 * HEIGHT
    px, py = (X - cx) / radius, (Y - cy) / radius
    inside = px**2 + py**2 < 1.0
    normal = np.stack([px, -py, np.sqrt(np.clip(1.0 - px**2 - py**2, 0.0, 1.0))], axis=-1)
    to_light = np.array([-0.5, 0.6, 0.62]) / np.linalg.norm([-0.5, 0.6, 0.62])
    albedo = np.array([0.7, 0.3, 0.2])
    disc = albedo * (0.1 + 0.9 * light * np.clip(normal @ to_light, 0.0, None))[..., None]
    if highlight:
        half = (to_light + [0.0, 0.0, 1.0]) / np.linalg.norm(to_light + [0.0, 0.0, 1.0])
        disc = disc + (0.8 * light * np.clip(normal @ half, 0.0, None) ** 40)[..., None]
    rgb = np.where(inside[..., None], disc, background)
    rgb = rgb.reshape(HEIGHT, n, WIDTH, n, 3).mean(axis=(1, 3))
    centre_x = np.arange(WIDTH) + 0.5 - dx - cx
    centre_y = np.arange(HEIGHT) + 0.5 - dy - cy
    ids = np.where(centre_x[None, :] ** 2 + centre_y[:, None] ** 2 < radius**2, 0, -1)
    return rgb.astype(np.float32), ids.astype(np.int32)


@pytest.fixture(scope="module")
def scene():
    return render()


# --- the protocol on known variants --------------------------------------------------------

def test_identical_passes_with_zeros(scene):
    rgb, ids = scene
    r = compare(rgb, rgb, ids)
    assert r.passed, r.failures
    assert (r.mean, r.p99, r.max, r.share_over_2_3, r.mean_dl) == (0, 0, 0, 0, 0)
    assert r.shift == 0 and r.flip_mean == 0
    assert 0 < r.masked_fraction < 0.05 and r.mask_source == "ids"


def _broken_variants():
    rgb, ids = render()
    return {
        "brighter 10 %": (rgb * 1.1, ids),
        "gamma 1.1": (rgb**1.1, ids),
        "half-pixel shift": render(dx=0.5),
        "mirrored in x": (rgb[:, ::-1].copy(), ids[:, ::-1].copy()),
        "missing highlight": render(highlight=False),
    }


@pytest.mark.parametrize("name", list(_broken_variants()))
@pytest.mark.parametrize("use_ids", [True, False], ids=["ids-mask", "no-ids"])
def test_broken_variant_fails(scene, name, use_ids):
    rgb, _ = scene
    test_rgb, test_ids = _broken_variants()[name]
    r = compare(rgb, test_rgb, test_ids if use_ids else None, flip=False)
    assert not r.passed, f"{name} passed: {r.to_json()}"


def test_each_variant_fails_for_the_expected_reason(scene):
    rgb, _ = scene
    v = _broken_variants()
    reasons = {name: compare(rgb, t, i, flip=False).failures for name, (t, i) in v.items()}
    assert any("mean dL*" in f for f in reasons["brighter 10 %"])
    assert any("mean dE00" in f for f in reasons["gamma 1.1"])
    assert [f for f in reasons["half-pixel shift"] if f.startswith("shift")]
    assert any("p99" in f for f in reasons["missing highlight"])
    assert any("mean dE00" in f for f in reasons["mirrored in x"])


def test_tiny_noise_passes(scene):
    rgb, ids = scene
    noise = np.random.default_rng(7).normal(0.0, 0.003, rgb.shape)  # about 1-spp AA noise
    r = compare(rgb, (rgb + noise).astype(np.float32), ids)
    assert r.passed, r.failures
    assert r.mean > 0 and r.flip_mean is not None and r.flip_mean < 0.02


# --- building blocks ---------------------------------------------------------------------

@pytest.mark.parametrize("dx, dy", [(0.13, 0.0), (0.27, 0.0), (-0.41, 0.0), (0.0, 0.33),
                                    (0.21, -0.17), (1.3, 0.0)])
def test_shift_estimator_recovers_subpixel_shift(scene, dx, dy):
    rgb, _ = scene
    est_dx, est_dy = estimate_shift(luminance(rgb), luminance(render(dx=dx, dy=dy)[0]))
    assert math.hypot(est_dx - dx, est_dy - dy) <= SHIFT_TOLERANCE_PX


def test_shift_of_featureless_images_is_zero():
    flat = np.full((40, 50), 0.3)
    assert estimate_shift(flat, flat) == (0.0, 0.0)


def test_silhouette_mask_marks_id_boundaries():
    ids = np.full((5, 6), -1)
    ids[:, 3:] = 4
    mask = silhouette_mask(ids)
    assert mask[:, 2:4].all() and not mask[:, :2].any() and not mask[:, 4:].any()


def test_too_much_masked_fails():
    rng = np.random.default_rng(0)
    rgb = rng.random((30, 40, 3))
    r = compare(rgb, rgb, rng.integers(0, 5, (30, 40)), flip=False)
    assert r.masked_fraction > 0.15 and any("masked" in f for f in r.failures)


def test_non_finite_pixels_fail(scene):
    rgb, ids = scene
    bad = rgb.copy()
    bad[10, 10] = np.nan
    r = compare(rgb, bad, ids, flip=False)
    assert r.nonfinite_test == 1 and not r.passed


def test_size_mismatch_is_a_value_error(scene):
    rgb, _ = scene
    with pytest.raises(ValueError, match="sizes differ"):
        compare(rgb, rgb[:-1])


def test_limits_are_applied(scene):
    rgb, ids = scene
    test_rgb, _ = render(light=1.1)
    assert compare(rgb, test_rgb, ids, Limits(max_share_over_2_3=1.0), flip=False).passed
    assert not compare(rgb, test_rgb, ids, Limits(max_mean=0.01, max_share_over_2_3=1.0),
                       flip=False).passed


def test_optional_share_over_5_limit(scene):
    rgb, ids = scene
    no_highlight, _ = render(highlight=False)
    r = compare(rgb, no_highlight, ids, Limits(max_p99=100, max_share_over_2_3=1.0,
                                               max_share_over_5=0.001), flip=False)
    assert r.failures and all("over dE00 5" in f for f in r.failures)


def test_json_and_summary(scene):
    rgb, ids = scene
    r = compare(rgb, render(highlight=False)[0], ids)
    d = json.loads(r.to_json())
    assert d["passed"] is False and d["failures"] == r.failures
    assert d["limits"]["max_p99"] == 3.0 and "delta_e" not in d
    table = summary_table(r)
    assert "p99 dE00" in table and "FAIL" in table


def test_delta_e_map_and_heatmap(tmp_path, scene):
    rgb, ids = scene
    de = delta_e_map(rgb, render(highlight=False)[0])
    assert de.shape == rgb.shape[:2] and de.max() > 10
    colours = heatmap_rgb(np.array([[0.0, 1.0, 2.3, 5.0, 50.0]]))
    np.testing.assert_allclose(colours[0, 0], 0)  # black at 0
    np.testing.assert_allclose(colours[0, -1], [1, 0, 0])  # red at and above 10
    heatmap(de, tmp_path / "heat.png", silhouette_mask(ids))
    px, _ = load_image(tmp_path / "heat.png")
    assert px.shape == (HEIGHT, WIDTH, 3)


# --- the CLI -------------------------------------------------------------------------------

def _save(path, rgb, ids=None):
    h, w = rgb.shape[:2]
    img = Image(rgb, np.ones((h, w)), ids if ids is not None else np.zeros((h, w)))
    if str(path).endswith(".exr"):
        img.save(path, float32=True)
    else:
        img.save(path, bits=16)
    return img


def test_cli_exit_codes(tmp_path, scene, capsys):
    rgb, ids = scene
    ref, same, broken = tmp_path / "ref.exr", tmp_path / "same.png", tmp_path / "bad.exr"
    _save(ref, rgb)
    _save(same, rgb)
    _save(broken, render(highlight=False)[0], ids).save_ids(tmp_path / "ids.exr")

    assert cli_main(["compare", str(ref), str(same)]) == 0
    out = capsys.readouterr().out
    assert "PASS" in out and "mean dE00" in out

    heat = tmp_path / "heat.png"
    assert cli_main(["compare", str(ref), str(broken), "--ids", str(tmp_path / "ids.exr"),
                     "--json", "--heatmap", str(heat)]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["passed"] is False and report["mask_source"] == "ids" and heat.exists()

    assert cli_main(["compare", str(ref), str(broken), "--max-p99", "100",
                     "--max-over", "100", "--no-flip"]) == 0
    capsys.readouterr()

    assert cli_main(["compare", str(ref), str(tmp_path / "missing.exr")]) == 2
    captured = capsys.readouterr()
    assert "missing.exr" in captured.err and "Traceback" not in captured.err
    assert captured.out == ""


def test_cli_size_mismatch_is_exit_2(tmp_path, scene, capsys):
    rgb, _ = scene
    _save(tmp_path / "a.exr", rgb)
    _save(tmp_path / "b.exr", rgb[:-2])
    assert cli_main(["compare", str(tmp_path / "a.exr"), str(tmp_path / "b.exr")]) == 2
    assert "sizes differ" in capsys.readouterr().err


def test_cli_output_is_clean(tmp_path, scene):
    # A fresh interpreter: catches colour's import notice and OpenImageIO's
    # "nanobind: leaked" message at exit, which only appear on stderr.
    rgb, _ = scene
    _save(tmp_path / "a.exr", rgb)
    run = subprocess.run([sys.executable, "-m", "renderer.compare_cli", "compare",
                          str(tmp_path / "a.exr"), str(tmp_path / "a.exr"), "--json",
                          "--heatmap", str(tmp_path / "h.png")],
                         capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert run.returncode == 0 and run.stderr == ""
    assert json.loads(run.stdout)["passed"] is True


# --- the mask without ids: differences a sub-pixel shift explains ------------------------

def _lab_and_de(ref_rgb, test_rgb):
    from renderer.compare import BLUR_SIGMA_PX, _delta_e_lab
    de, lab_ref, lab_test = _delta_e_lab(np.float64(ref_rgb), np.float64(test_rgb), BLUR_SIGMA_PX)
    return lab_ref, lab_test, de


def test_shift_mask_excuses_a_displaced_edge_and_nothing_else(scene):
    rgb, ids = scene
    lab_ref, lab_test, de = _lab_and_de(rgb, render(dx=0.3)[0])
    mask = shift_explained_mask(lab_ref, lab_test, de, radius=0.35)
    assert mask.any() and not mask[de <= EXPLAIN_DE].any()  # only what needs an excuse
    # Excused pixels lie on the picture's two edges, moved with it: the disc's rim and the
    # flanks of the highlight; none on the smooth shading or the background.
    highlight = delta_e_map(rgb, render(highlight=False)[0]) > EXPLAIN_DE
    edges = ndimage.binary_dilation(silhouette_mask(ids) | highlight, iterations=2)
    assert mask[~edges].sum() == 0 and mask[~highlight].any()
    # The same displacement with no tolerance excuses nothing.
    assert not shift_explained_mask(lab_ref, lab_test, de, radius=0.0).any()


def test_shift_mask_keeps_a_missing_highlight_tested(scene):
    rgb, _ = scene
    lab_ref, lab_test, de = _lab_and_de(rgb, render(highlight=False)[0])
    mask = shift_explained_mask(lab_ref, lab_test, de, radius=0.35)
    assert de.max() > 10 and mask[de > 5].sum() == 0


@pytest.mark.parametrize("dx", [0.1, 0.3])
def test_small_shift_passes_without_ids(scene, dx):
    rgb, _ = scene
    r = compare(rgb, render(dx=dx)[0], flip=False)
    assert r.passed, r.failures
    assert r.mask_source == "shift" and r.masked_fraction < 0.05


# --- the shipped goldens: POV-Ray's render against ours, without ids ----------------------

def _pair(name):
    return (_load_rgb(str(GOLDENS / f"{name}.povray.exr")),
            _load_rgb(str(GOLDENS / f"{name}.ours.exr")))


def test_the_shipped_pairs_include_the_busy_ones():
    # These four failed on the mask's share alone (15.0-21.9 % masked) with the old
    # luminance-edge mask; the case is example-classic.
    assert {"example-classic", "example-lenses-prisms", "example-mirror-room",
            "checker"} <= set(SHIPPED_PAIRS)


@pytest.mark.parametrize("name", SHIPPED_PAIRS)
def test_shipped_pair_passes_without_ids(name):
    r = compare(*_pair(name), flip=False)
    assert r.passed, f"{name}: {r.failures}"
    assert r.mask_source == "shift" and r.masked_fraction < 0.01


CONTROLS = {
    "image x1.1": lambda rgb: rgb * 1.1,
    "gamma 1.1": lambda rgb: np.clip(rgb, 0, None) ** 1.1,
    "+0.5 px": lambda rgb: ndimage.shift(rgb, (0, 0.5, 0), order=3, mode="nearest"),
    "mirrored": lambda rgb: rgb[:, ::-1],
}


@pytest.mark.parametrize("control", list(CONTROLS))
@pytest.mark.parametrize("name", ["example-classic", "example-asymmetric", "phong", "checker"])
def test_perturbed_shipped_pair_fails_without_ids(name, control):
    ref, ours = _pair(name)
    r = compare(ref, CONTROLS[control](ours), flip=False)
    assert not r.passed, f"{control} on {name} passed: {r.to_json()}"


# --- a removed highlight, and --scene, on renders of goldens/phong.scene ---------------------

def _phong_scene_text(highlights=True):
    text = (GOLDENS / "phong.scene").read_text()
    if not highlights:
        text, n = re.subn(r"phong \S+ phong_size \S+", "", text)
        assert n == 2
    return text


@pytest.fixture(scope="module")
def phong_renders():
    """Ours at 160x120: the scene without its phong highlights (a negative control), and
    the scene as shipped with a 3x3 grid per pixel, for its id buffer. Two kernels."""
    import lang
    from lang import ir
    from renderer import render as render_scene
    dull = render_scene(lang.parse_text(_phong_scene_text(False), "phong-dull.scene"),
                        160, 120, kernel="auto")
    full = render_scene(lang.parse_text(_phong_scene_text(), "phong.scene"), 160, 120,
                        antialias=ir.Antialias("grid", 3), kernel="auto")
    return dull, full


def test_removed_highlight_fails_with_and_without_ids(phong_renders):
    dull, _ = phong_renders
    ref, _ = _pair("phong")
    for ids in (None, dull.object_ids):
        r = compare(ref, dull.rgb, ids, flip=False)
        assert not r.passed and any("p99" in f for f in r.failures), r.failures
        assert r.masked_fraction < 0.01 or ids is not None  # the highlight stays tested


def test_cli_scene_gives_the_same_result_as_ids(tmp_path, phong_renders, capsys):
    dull, full = phong_renders
    ids_exr = tmp_path / "ids.exr"
    full.save_ids(ids_exr)
    dull_exr = tmp_path / "dull.exr"
    dull.save(dull_exr, float32=True)
    ref, ours = str(GOLDENS / "phong.povray.exr"), str(GOLDENS / "phong.ours.exr")
    scene = str(GOLDENS / "phong.scene")
    for test, status in ((ours, 0), (str(dull_exr), 1)):
        reports = []
        for option in (["--ids", str(ids_exr)], ["--scene", scene]):
            assert cli_main(["compare", ref, test, "--json", "--no-flip", *option]) == status
            captured = capsys.readouterr()
            assert captured.err == ""  # no warning: the scene's render fits TEST
            reports.append(json.loads(captured.out))
        by_ids, by_scene = reports
        assert by_ids.pop("ids") == str(ids_exr) and by_scene.pop("scene") == scene
        assert by_ids.pop("scene") is None and by_scene.pop("ids") is None
        assert by_scene == by_ids and by_scene["mask_source"] == "ids"


def test_cli_scene_errors_are_exit_2(tmp_path, capsys):
    ref, ours = str(GOLDENS / "phong.povray.exr"), str(GOLDENS / "phong.ours.exr")
    assert cli_main(["compare", ref, ours, "--scene", str(tmp_path / "none.scene")]) == 2
    err = capsys.readouterr().err
    assert "none.scene" in err and "Traceback" not in err
    with pytest.raises(SystemExit):  # --ids and --scene exclude each other
        cli_main(["compare", ref, ours, "--scene", "a.scene", "--ids", "a.exr"])
    capsys.readouterr()
