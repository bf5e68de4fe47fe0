"""The box of an intersection of half-spaces (renderer/halfspaces.py) against linear
programming (scipy's HiGHS), on random regions bounded and not, turned and moved."""

import numpy as np
import pytest
from scipy.optimize import linprog

from renderer.halfspaces import halfspace_box


def lp_box(w, c):
    """The box by linear programming: min and max of each coordinate over w x <= c (inf
    where unbounded)."""
    lo, hi = np.empty(3), np.empty(3)
    for a in range(3):
        for sign, out in ((1.0, lo), (-1.0, hi)):
            cost = np.zeros(3)
            cost[a] = sign
            r = linprog(cost, A_ub=w, b_ub=c, bounds=[(None, None)] * 3, method="highs")
            assert r.status in (0, 3), r.message
            out[a] = sign * r.fun if r.status == 0 else -sign * np.inf
    return lo, hi


def random_region(rng, n, centre, size):
    """n random faces around `centre`, each at a distance from it of 0.2 to 1 times size."""
    w = rng.normal(size=(n, 3)) * rng.uniform(0.1, 10.0, size=(n, 1))
    unit = w / np.linalg.norm(w, axis=1, keepdims=True)
    c = w @ centre + np.linalg.norm(w, axis=1) * size * rng.uniform(0.2, 1.0, n)
    return w, c, unit


@pytest.mark.parametrize("seed", range(40))
def test_random_regions_match_linear_programming(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 14))
    centre = rng.normal(size=3) * 10.0 ** rng.uniform(-2, 3)
    size = 10.0 ** rng.uniform(-2, 2)
    w, c, _ = random_region(rng, n, centre, size)
    lo, hi, grow = halfspace_box(w, c)
    want_lo, want_hi = lp_box(w, c)
    scale = size + np.abs(centre).max()
    assert np.array_equal(np.isinf(lo), np.isinf(want_lo))
    assert np.array_equal(np.isinf(hi), np.isinf(want_hi))
    finite = np.isfinite(want_lo)
    assert np.allclose(lo[finite], want_lo[finite], rtol=0, atol=1e-9 * scale)
    finite = np.isfinite(want_hi)
    assert np.allclose(hi[finite], want_hi[finite], rtol=0, atol=1e-9 * scale)
    assert grow >= 1.0


@pytest.mark.parametrize("seed", range(10))
def test_points_of_a_region_lie_in_its_box_and_grown_faces_within_grow(seed):
    """Every sampled point of the region is in the box; the region with every face moved out
    by e |w|_1 (a point within e of it, coordinate by coordinate) has a box within grow * e
    of the first."""
    rng = np.random.default_rng(100 + seed)
    centre = rng.normal(size=3)
    w, c, _ = random_region(rng, int(rng.integers(0, 8)), centre, 1.0)
    # and a turned tetrahedron's four faces, so that the region is bounded and compact
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    tetra = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) @ q.T
    w, c = np.vstack([w, tetra]), np.concatenate([c, tetra @ centre + 1.5])
    lo, hi, grow = halfspace_box(w, c)
    assert np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))
    p = rng.uniform(lo - 0.5, hi + 0.5, size=(20000, 3))
    inside = p[np.all(p @ w.T <= c, axis=1)]
    assert len(inside) > 0
    assert np.all(inside >= lo) and np.all(inside <= hi)
    e = 1e-3
    glo, ghi = lp_box(w, c + e * np.abs(w).sum(axis=1))
    assert np.all(glo >= lo - grow * e * (1 + 1e-9)) and np.all(ghi <= hi + grow * e * (1 + 1e-9))


def turned(deg_y, deg_x=0.0):
    a, b = np.radians(deg_y), np.radians(deg_x)
    ry = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    return rx @ ry


def test_prism_of_five_planes_turned():
    """The example's prism: three vertical faces 0.6 from the axis and a top and bottom,
    turned 25 degrees: the turned triangle's corners and 0..1.6 in y (vertical faces whose
    normals' y rounds to about 1e-17 meet in no corner)."""
    s = np.sqrt(3) / 2
    n = np.array([[0, 0, 1], [s, 0, -0.5], [-s, 0, -0.5]])
    R = turned(25.0)
    w = np.vstack([n @ R.T, [[0, 1, 0], [0, -1, 0]]])
    c = np.array([0.6, 0.6, 0.6, 1.6, 0.0])
    lo, hi, _ = halfspace_box(w, c)
    corners = np.array([[0, 0, -1.2], [1.2 * s, 0, 0.6], [-1.2 * s, 0, 0.6]]) @ R.T
    assert np.allclose(lo, [corners[:, 0].min(), 0.0, corners[:, 2].min()], atol=1e-12)
    assert np.allclose(hi, [corners[:, 0].max(), 1.6, corners[:, 2].max()], atol=1e-12)
    lo, hi, _ = halfspace_box(w[:3], c[:3])  # no top or bottom: unbounded in y only
    assert np.isinf(lo[1]) and np.isinf(hi[1]) and np.all(np.isfinite(lo[[0, 2]]))


@pytest.mark.parametrize("deg", [0.0, 30.0, 45.0, 90.0])
def test_turned_cube(deg):
    """A cube of six planes turned about two axes: its box is the turned corners' box, and
    faces that are exactly opposite (weights of exactly zero) leave it bounded."""
    R = turned(deg, deg / 3)
    w = np.vstack([np.eye(3), -np.eye(3)]) @ R.T
    c = np.ones(6)
    lo, hi, _ = halfspace_box(w, c)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) @ R.T
    assert np.allclose(lo, corners.min(axis=0), atol=1e-12)
    assert np.allclose(hi, corners.max(axis=0), atol=1e-12)


@pytest.mark.parametrize("w,c,bounded", [
    ([[0, 1, 0], [0, -1, 0]], [1.0, 0.0], [(False, False), (True, True), (False, False)]),
    ([[1, -2, 0]], [0.0], [(False, False)] * 3),
    ([[0, 1, 0]], [2.0], [(False, False), (False, True), (False, False)]),
    ([[1, 1, 0], [-1, 1, 0], [0, 0, 1], [0, 0, -1]], [0.0, 0.0, 1.0, 1.0],
     [(False, False), (False, True), (True, True)]),  # a wedge below y = -|x|
])
def test_unbounded_regions(w, c, bounded):
    lo, hi, _ = halfspace_box(np.array(w, float), np.array(c, float))
    for a, (down, up) in enumerate(bounded):
        assert np.isfinite(lo[a]) == down and np.isfinite(hi[a]) == up
    want_lo, want_hi = lp_box(np.array(w, float), np.array(c, float))
    assert np.array_equal(np.isinf(lo), np.isinf(want_lo))
    assert np.array_equal(np.isinf(hi), np.isinf(want_hi))


def test_no_region_is_never_an_empty_box():
    """Faces that leave nothing (x <= -1 and x >= 1), too many faces, or non-finite ones: an
    infinite box (the tree is then tested as before), never an empty one (which would drop
    the object)."""
    for w, c in (([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                  [-1.0, -1.0, 1.0, 1.0, 1.0, 1.0]),
                 (np.tile(np.eye(3), (20, 1)), np.ones(60)),
                 ([[np.nan, 0, 1]], [1.0])):
        lo, hi, _ = halfspace_box(np.array(w, float), np.array(c, float))
        assert np.all(np.isinf(lo)) and np.all(np.isinf(hi))
