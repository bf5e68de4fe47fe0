"""Anti-aliasing (none, grid, POV-Ray's methods 1 and 2), determinism across runs and
thread counts, and the specialised kernel against the all-features kernel."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from lang import ir
from renderer.specialise import kernel_module
from renderer import render
from renderer.pack import max_csg_leaves, pack
from renderer.stats import N_COUNTERS

from test_render_helpers import classic, light, material, obj, scene

W, H = 32, 24


def base_scene(**kw):
    return classic(W, H, **kw)


def test_grid_is_the_box_filter_of_a_finer_render():
    n = 3
    aa = render(base_scene(), antialias=ir.Antialias("grid", n), kernel="all")
    fine = render(base_scene(), width=n * W, height=n * H, kernel="all")
    down = fine.rgb.reshape(H, n, W, n, 3).mean(axis=(1, 3))
    assert np.abs(aa.rgb - down).max() < 1e-5
    assert aa.stats["samples"] == W * H * n * n


def test_pov_method_1_weights_centre_and_grid():
    n = 2
    none = render(base_scene(), kernel="all").rgb.astype(np.float64)
    grid = render(base_scene(), antialias=ir.Antialias("grid", n), kernel="all").rgb
    pov = render(base_scene(), antialias=ir.Antialias("pov", n, 0.0), kernel="all")
    want = (none + n * n * grid.astype(np.float64)) / (n * n + 1)
    assert np.abs(pov.rgb - want).max() < 1e-5
    assert pov.stats["samples"] == W * H * (n * n + 1)


def test_odd_grids_trace_the_pixel_centre_once():
    """With n odd the middle grid sample is the pixel centre: method 1 reuses the centre
    sample's result for it (n*n rays a pixel, not n*n + 1) and a box grid takes the id from
    it; the image is what tracing it again would give."""
    n = 3
    none = render(base_scene(), kernel="all")
    grid = render(base_scene(), antialias=ir.Antialias("grid", n), kernel="all")
    pov = render(base_scene(), antialias=ir.Antialias("pov", n, 0.0), kernel="all")
    want = (none.rgb.astype(np.float64) + n * n * grid.rgb.astype(np.float64)) / (n * n + 1)
    assert np.abs(pov.rgb - want).max() < 1e-5
    assert pov.stats["samples"] == W * H * n * n
    assert np.array_equal(grid.object_ids, none.object_ids)
    assert np.array_equal(pov.object_ids, none.object_ids)


def test_pov_method_1_threshold_supersamples_only_where_neighbours_differ():
    n = 3
    none = render(base_scene(), kernel="all").rgb
    pov = render(base_scene(), antialias=ir.Antialias("pov", n, 0.3), kernel="all")
    same = np.all(pov.rgb == none, axis=2)
    assert 0.2 < same.mean() < 0.95  # flat regions keep the centre sample, edges do not
    assert W * H < pov.stats["samples"] < W * H * (n * n + 1)


def test_adaptive_threshold_0_is_the_tent_weighted_corner_grid():
    """Threshold 0 splits every square down to 2^(depth-1) cells: each pixel is the
    tent-weighted mean of the samples at i + a/m, j + b/m. Those samples are the corner grid
    of the same scene m times the size (a camera ray's position is taken as a fraction of
    the image: (m x) / (m W) is x / W exactly), from the all-features kernel's corner pass,
    which the adaptive render compiled: not one sample at a time through a Python-callable
    copy of the kernel (which compiled the whole trace again for this test alone, 60 s)."""
    depth = 2
    m = 1 << (depth - 1)
    img = render(base_scene(), antialias=ir.Antialias("adaptive", 1, 0.0, depth), kernel="all")
    fine = pack(classic(m * W, m * H))
    KA = kernel_module()  # what kernel="all" renders with
    corners = np.zeros((m * H + 1, m * W + 1, 4))
    KA.corner_rows(fine, 0, m * H + 1, KA.make_work(fine, max_csg_leaves(fine)), corners,
                   np.zeros((m * H + 1, N_COUNTERS), np.int64))
    rng = np.random.default_rng(0)
    for _ in range(25):
        i, j = int(rng.integers(W)), int(rng.integers(H))
        acc = np.zeros(3)
        for a in range(m + 1):
            for b in range(m + 1):
                w = (1 if a in (0, m) else 2) * (1 if b in (0, m) else 2) / (4 * m * m)
                acc += w * corners[m * j + b, m * i + a, :3]
        assert np.allclose(img.rgb[j, i], acc, atol=1e-6), (i, j)


def test_adaptive_subdivides_only_where_corners_differ():
    flat = scene([obj(ir.Plane((0.0, 0.0, -1.0), -2.0), material((0.5, 0.5, 0.5),
                                                                ambient=(1, 1, 1)))], [],
                 width=W, height=H)
    img = render(flat, antialias=ir.Antialias("adaptive", 1, 0.1, 3), kernel="all")
    assert img.stats["samples"] == (W + 1) * (H + 1)  # the corners only
    assert np.allclose(img.rgb, 0.5)
    busy = render(base_scene(), antialias=ir.Antialias("adaptive", 1, 0.1, 3), kernel="all")
    assert busy.stats["samples"] > (W + 1) * (H + 1)


def jittered_scene():
    sc = base_scene()
    area = light((-5.0, 8.0, -6.0), "area", axis1=(2.0, 0.0, 0.0), axis2=(0.0, 0.0, 2.0),
                 size1=4, size2=4, jitter=True, seed=7)
    return dc.replace(sc, lights=(area,))


@pytest.mark.parametrize("aa", [ir.Antialias("none"), ir.Antialias("adaptive", 1, 0.1, 2)],
                         ids=["none", "adaptive"])
def test_deterministic_across_runs_and_thread_counts(aa):
    sc = jittered_scene()
    a = render(sc, antialias=aa, threads=1, kernel="all")
    b = render(sc, antialias=aa, threads=2, kernel="all")
    c = render(sc, antialias=aa, threads=2, kernel="all")
    assert np.array_equal(a.rgb, b.rgb) and np.array_equal(b.rgb, c.rgb)
    assert np.array_equal(a.object_ids, c.object_ids)
    assert a.stats["nan_samples"] == 0


def test_specialised_kernel_renders_the_same_image_as_the_all_features_kernel():
    sc = base_scene()
    spec = render(sc, kernel="exact")
    full = render(sc, kernel="all")
    assert spec.stats["kernel"] != full.stats["kernel"]
    assert set(spec.stats["features"]) < set(full.stats["features"])
    assert np.abs(spec.rgb - full.rgb).max() <= 1e-6
    assert np.array_equal(spec.object_ids, full.object_ids)
