"""bench/time_vs_error.py: its error measurement gives known CIEDE2000 values, its summary
picks whitted's fastest point at matched or lower error, and `--quick` runs end to end
(both renderers, the table and a summary line). Nothing here asserts on speed."""

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import load_bench, needs_povray

ROOT = Path(__file__).parent.parent
SCRIPT = ROOT / "bench" / "time_vs_error.py"


tve = load_bench("time_vs_error")


def grey_of_lightness(L: float) -> float:
    """The linear grey (R = G = B = Y, D65 white Y = 1) whose CIE L* is L (L > 8)."""
    return ((L + 16.0) / 116.0) ** 3


def flat(value: float, shape=(8, 10)) -> np.ndarray:
    return np.full(shape + (3,), value, np.float64)


def lightness_only_de00(L1: float, L2: float) -> float:
    """CIEDE2000 of two neutral colours, worked by hand: with a* = b* = 0 only the lightness
    term is left, |dL| / S_L with S_L = 1 + 0.015 (L' - 50)^2 / sqrt(20 + (L' - 50)^2),
    L' the mean lightness (k_L = 1)."""
    mean = (L1 + L2) / 2.0
    s_l = 1.0 + 0.015 * (mean - 50.0) ** 2 / math.sqrt(20.0 + (mean - 50.0) ** 2)
    return abs(L2 - L1) / s_l


def test_identical_images_have_no_error():
    rng = np.random.default_rng(1)
    image = rng.uniform(0.0, 1.0, (12, 16, 3))
    stats = tve.error_stats(image, image.copy())
    assert stats == {"mean": 0.0, "p99": 0.0, "mean_blur": 0.0, "p99_blur": 0.0}


@pytest.mark.parametrize("L1, L2", [(40.0, 60.0), (70.0, 72.0), (20.0, 21.5), (90.0, 85.0)])
def test_a_pure_lightness_shift_gives_dl_over_s_l(L1, L2):
    assert lightness_only_de00(40.0, 60.0) == pytest.approx(20.0)  # S_L = 1 at L' = 50
    expected = lightness_only_de00(L1, L2)
    stats = tve.error_stats(flat(grey_of_lightness(L1)), flat(grey_of_lightness(L2)))
    # Flat images: the blur changes nothing, and every pixel has the same error.
    for key in ("mean", "p99", "mean_blur", "p99_blur"):
        assert stats[key] == pytest.approx(expected, rel=1e-4), key


def test_the_mean_and_p99_are_over_every_pixel():
    L1, L2 = 50.0, 56.0
    ref = flat(grey_of_lightness(L1), (10, 10))
    test = ref.copy()
    test[:, :5] = grey_of_lightness(L2)  # half the pixels differ by dL = 6
    stats = tve.error_stats(ref, test)
    de = lightness_only_de00(L1, L2)
    assert stats["mean"] == pytest.approx(de / 2, rel=1e-4)
    assert stats["p99"] == pytest.approx(de, rel=1e-4)
    # The blur (sigma 1 px, linear light) only softens the edge: pixels away from it keep
    # their error, and the mean stays about half (a linear-light blur is not a Lab blur).
    assert stats["p99_blur"] == pytest.approx(de, rel=1e-3)
    assert 0.3 * de < stats["mean_blur"] < 0.7 * de


def _row(renderer, setting, whole, render, mean):
    row = tve.Row("s", 64, 48, renderer, setting, whole=[whole], render=[render])
    row.errors = {"mean_own": mean}
    return row


def test_the_summary_takes_whitteds_fastest_point_at_matched_or_lower_error():
    rows = [
        _row("whitted", "none", 1.0, 0.10, 0.80),
        _row("whitted", "grid 2", 2.0, 0.30, 0.30),
        _row("whitted", "grid 3", 3.0, 0.60, 0.20),
        _row("povray", "-A", 0.5, 0.05, 0.80),  # matched by none: 0.5 / 1.0
        _row("povray", "+A0.3 +AM2 +R2", 4.0, 0.90, 0.295),  # within 2 %: grid 2
        _row("povray", "+A0.0 +AM1 +R3", 6.0, 1.20, 0.10),  # nothing is that good
    ]
    found = {p.setting: (best and best.setting, ratio)
             for p, best, ratio in tve.speedups(rows, "mean_own", "whole_s")}
    assert found["-A"] == ("none", pytest.approx(0.5))
    assert found["+A0.3 +AM2 +R2"] == ("grid 2", pytest.approx(2.0))
    assert found["+A0.0 +AM1 +R3"] == (None, None)
    lines = tve.summary_lines("s", rows, "mean_own")
    assert lines[0].startswith("summary s 64x48: ")
    assert "whitted faster at 1/3 POV-Ray points, no whitted match at 1" in lines[0]
    assert len(lines) == 4
    assert tve.pareto([(1, 0.8), (2, 0.3), (2.5, 0.5), (3, 0.2)]) == [(1, 0.8), (2, 0.3),
                                                                       (3, 0.2)]


@needs_povray
def test_quick_runs_end_to_end_and_prints_a_summary(tmp_path):
    out = tmp_path / "results"
    # --own-process: no warm server left behind by a test (tests/test_warm.py tests those)
    proc = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--own-process",
                           "--out", str(out)],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    summary = [line for line in proc.stdout.splitlines() if line.startswith("summary quick")]
    assert summary, proc.stdout[-3000:]
    assert "64x48" in summary[0]
    assert (out / "time_vs_error.txt").read_text().count("summary quick") >= 1
    with (out / "time_vs_error.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    measured = [r for r in rows if not r["reference"]]
    assert sorted({r["renderer"] for r in measured}) == ["povray", "whitted"]
    assert len([r for r in measured if r["renderer"] == "whitted"]) == 2
    assert len([r for r in measured if r["renderer"] == "povray"]) == 2
    for r in measured:
        assert float(r["whole_s"]) > 0 and float(r["render_s"]) >= 0, r
        for column in tve.ERROR_COLUMNS:
            assert math.isfinite(float(r[column])) and float(r[column]) >= 0, (column, r)
        assert Path(r["image"]).suffix == ".exr" and Path(r["image"]).is_file()
    refs = {r["renderer"]: r for r in rows if r["reference"]}
    assert set(refs) == {"whitted", "povray"}
    for r in refs.values():
        assert float(r["mean_own"]) == 0.0
        # The two converged references agree (the renderers are validated against each
        # other); a loose bound, this is no validation test.
        assert float(r["mean_other"]) < 0.5
