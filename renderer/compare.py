"""Compare two renders the way `docs/validation.md` prescribes.

Pipeline (both images linear RGB, same size):
1. Sub-pixel shift of the test against the reference, by upsampled cross-correlation of
   luminance (Guizar-Sicairos et al. 2008, factor 20; see `estimate_shift`). The shift
   is *measured and limited*, never compensated: a camera, pixel-centre or handedness
   bug must show up as a shift.
2. Both blurred by a Gaussian of sigma 1 px in linear light, so anti-aliasing patterns are
   a small residual.
3. Silhouette mask: from the object-id buffer where given (a pixel whose 3x3 neighbourhood
   holds more than one id), else the pixels whose difference a displacement within the
   shift limit explains (see `shift_explained_mask`).
4. Per-pixel CIEDE2000 on clipped [0,1] linear sRGB -> XYZ (D65) -> Lab (D65).
5. Statistics on the unmasked pixels, checked against `Limits`.

FLIP (OpenImageIO's `ImageBufAlgo.FLIP_diff`, LDR mode) is reported as a confirmation.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numba  # noqa: F401  -- before colour: colour may mock scipy, which breaks numba later
import numpy as np
from scipy import ndimage

from renderer.image import save_display_png

BLUR_SIGMA_PX = 1.0  # docs/validation.md step 3
UPSAMPLE_FACTOR = 20  # docs/validation.md step 2: shift resolution 1/20 px
VISIBLE_DE = 2.3  # the classic "clearly visible" CIEDE2000 level
LARGE_DE = 5.0
# Rec. 709 / sRGB luminance weights (linear light).
LUMINANCE_WEIGHTS = np.array([0.2126, 0.7152, 0.0722])
# Shift-explained mask (used without ids): a pixel needs excusing only when its dE00 is over
# this (one just-noticeable difference); it is excused, and masked, when displacing one
# blurred image by at most the shift limit brings it to this or under. Pixels at or under it
# stay tested, so renders that agree mask next to nothing (at most 0.27 % over the shipped
# goldens), whatever the scene's number of edges.
EXPLAIN_DE = 1.0
# The normal equations of the displacement fit are regularised by this fraction of their
# trace, so that a straight edge (a rank-1 gradient) gets the least-norm displacement.
_FIT_RIDGE = 1e-9
# Displacements tried on the circle of the shift limit when the best one lies outside it.
_CIRCLE_STEPS = 32
_CHUNK = 1 << 16  # pixels per block of that search
# Cross-power below this everywhere means featureless images (float64 FFT round-off).
FLAT_POWER = 1e-20
# Heat-map colour ramp: (dE00, display sRGB colour). Masked pixels are mid grey.
HEATMAP_RAMP = (
    (0.0, (0.0, 0.0, 0.0)),
    (1.0, (0.0, 0.2, 0.8)),
    (VISIBLE_DE, (0.0, 0.8, 0.2)),
    (LARGE_DE, (1.0, 0.9, 0.0)),
    (10.0, (1.0, 0.0, 0.0)),
)
HEATMAP_MASKED = (0.5, 0.5, 0.5)


@dataclass(frozen=True)
class Limits:
    """Pass limits (docs/validation.md's table, tightened as the project decided).

    max_mean: mean dE00 (global shading, colour, exposure bias).
    max_p99: 99th percentile dE00 (local bugs: a missing highlight, a wrong shadow).
    max_share_over_2_3: fraction of pixels over dE00 2.3 (area of clearly visible error).
    max_abs_mean_dl: |mean signed dL*| (intensity bias).
    max_shift: sub-pixel shift magnitude in px (camera, pixel-centre, handedness bugs).
    max_masked: fraction of pixels masked as silhouettes (more means the test says little).
    max_share_over_5: fraction of pixels over dE00 5; None = reported only. Off by
        default (not in docs/validation.md); it catches features under 1 % of the image, such
        as a small missing highlight, that p99 cannot see.
    max_flip: mean FLIP; None = reported only (docs/validation.md: "reported").
    """

    max_mean: float = 0.5
    max_p99: float = 3.0
    max_share_over_2_3: float = 0.005
    max_abs_mean_dl: float = 0.5
    max_shift: float = 0.35
    max_masked: float = 0.15
    max_share_over_5: float | None = None
    max_flip: float | None = None


@dataclass
class CompareResult:
    """Statistics of one comparison. dE figures are CIEDE2000 over unmasked pixels."""

    width: int
    height: int
    mean: float
    p95: float
    p99: float
    max: float
    share_over_2_3: float  # fraction in [0, 1]
    share_over_5: float
    mean_dl: float  # mean signed L*(test) - L*(ref)
    shift_dx: float  # test content displacement against ref, px, +x = right
    shift_dy: float  # +y = down (rows)
    shift: float
    masked_fraction: float
    mask_source: str  # "ids" or "shift" (shift_explained_mask)
    flip_mean: float | None  # over unmasked pixels; None when unavailable
    flip_note: str
    nonfinite_ref: int
    nonfinite_test: int
    limits: Limits = field(default_factory=Limits)
    failures: list[str] = field(default_factory=list)
    # Per-pixel maps for reports (heatmap); not part of to_dict/to_json.
    delta_e: np.ndarray | None = field(default=None, repr=False, compare=False)
    mask: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def passed(self) -> bool:
        return not self.failures

    def to_dict(self) -> dict[str, Any]:
        d = {f.name: getattr(self, f.name) for f in fields(self)
             if f.name not in ("delta_e", "mask")}
        d["limits"] = asdict(self.limits)
        d["passed"] = self.passed
        return _json_safe(d)

    def to_json(self, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent)


def _json_safe(value):
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


# ---------------------------------------------------------------------------------------
# Building blocks
# ---------------------------------------------------------------------------------------


def _as_rgb(name: str, image: np.ndarray) -> np.ndarray:
    """(H, W), (H, W, 1) or (H, W, >=3) -> float64 (H, W, 3); extra channels dropped."""
    a = np.asarray(image, dtype=np.float64)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[2] not in (1, 3, 4) or a.shape[0] < 2 or a.shape[1] < 2:
        raise ValueError(f"{name} must be an (H, W, 3) image, got shape {a.shape}")
    return np.repeat(a, 3, axis=2) if a.shape[2] == 1 else a[:, :, :3]


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Relative luminance Y of linear sRGB, (H, W)."""
    return np.asarray(rgb, dtype=np.float64)[..., :3] @ LUMINANCE_WEIGHTS


def _upsampled_dft(spectrum: np.ndarray, size: int, factor: int,
                   offsets: np.ndarray) -> np.ndarray:
    """Inverse DFT of `spectrum`, sampled on a size x size grid at 1/factor px around
    `offsets` (in upsampled pixels): the matrix-multiply DFT, cheap for a small region."""
    rows, cols = spectrum.shape
    row_kernel = np.exp(2j * np.pi / (rows * factor)
                        * np.outer(np.arange(size) - offsets[0],
                                   np.fft.fftfreq(rows, 1.0 / rows)))
    col_kernel = np.exp(2j * np.pi / (cols * factor)
                        * np.outer(np.fft.fftfreq(cols, 1.0 / cols),
                                   np.arange(size) - offsets[1]))
    return row_kernel @ spectrum @ col_kernel


def estimate_shift(ref_lum: np.ndarray, test_lum: np.ndarray,
                   upsample: int = UPSAMPLE_FACTOR) -> tuple[float, float]:
    """Sub-pixel displacement (dx, dy) of `test_lum`'s content against `ref_lum`'s.

    Guizar-Sicairos, Thurman & Fienup (2008): the peak of the FFT cross-correlation, then
    an upsampled DFT (1/upsample px) in a 1.5 px window around it, then a parabola through
    the three samples at the peak on each axis. Three choices, each measured on a
    synthetic anti-aliased scene (worst error over 16 known shifts up to 1.3 px):
    * the images correlated are gradient magnitudes of luminance, so smooth shading and
      exposure differences do not pull the peak (0.054 -> 0.036 px);
    * plain cross-correlation as in the paper, not skimage's default phase normalisation,
      which weights aliased high frequencies as much as real structure (0.085 -> 0.054);
    * the parabolic sub-grid step removes the 1/upsample quantisation (0.036 -> 0.025).
    A Hann window tapers the non-periodic border.
    """
    ref = _gradient_magnitude(ref_lum)
    test = _gradient_magnitude(test_lum)
    if ref.shape != test.shape:
        raise ValueError(f"shapes differ: {ref.shape} vs {test.shape}")
    window = np.outer(np.hanning(ref.shape[0]), np.hanning(ref.shape[1]))
    ref_f = np.fft.fft2((ref - ref.mean()) * window)
    test_f = np.fft.fft2((test - test.mean()) * window)
    cross = test_f * np.conj(ref_f)
    if not np.any(np.abs(cross) > FLAT_POWER):
        return 0.0, 0.0  # featureless images: nothing to register, no evidence of a shift

    # Coarse peak, wrapped to signed shifts.
    correlation = np.abs(np.fft.ifft2(cross))
    peak = np.array(np.unravel_index(np.argmax(correlation), correlation.shape), float)
    shape = np.array(correlation.shape, float)
    peak[peak > shape // 2] -= shape[peak > shape // 2]

    # Refine in a 1.5 px window around the coarse peak at 1/upsample px.
    peak = np.round(peak * upsample) / upsample
    size = int(math.ceil(upsample * 1.5))
    centre = size // 2
    fine = np.abs(_upsampled_dft(cross, size, upsample, centre - peak * upsample))
    at = np.array(np.unravel_index(np.argmax(fine), fine.shape))
    step = np.zeros(2)
    for axis in range(2):
        if 0 < at[axis] < size - 1:
            below, above = at.copy(), at.copy()
            below[axis] -= 1
            above[axis] += 1
            y_below, y_at, y_above = fine[tuple(below)], fine[tuple(at)], fine[tuple(above)]
            curvature = y_below - 2.0 * y_at + y_above
            if curvature < 0.0:  # a true maximum; otherwise keep the grid sample
                step[axis] = 0.5 * (y_below - y_above) / curvature
    dy, dx = peak + (at + step - centre) / upsample
    return float(dx), float(dy)


def _gradient_magnitude(image: np.ndarray) -> np.ndarray:
    a = np.asarray(image, dtype=np.float64)
    if a.ndim != 2 or min(a.shape) < 2:
        raise ValueError(f"expected a 2-D luminance image, got shape {a.shape}")
    return np.hypot(*np.gradient(a))


def silhouette_mask(object_ids: np.ndarray) -> np.ndarray:
    """True where the 3x3 neighbourhood holds more than one object id (edges clamped)."""
    ids = np.asarray(object_ids)
    if ids.ndim != 2:
        raise ValueError(f"object ids must be (H, W), got shape {ids.shape}")
    ids = ids.astype(np.int64)
    return ndimage.maximum_filter(ids, size=3, mode="nearest") != ndimage.minimum_filter(
        ids, size=3, mode="nearest")


def _best_displacement(lab_from: np.ndarray, lab_to: np.ndarray, where: np.ndarray,
                       radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel of `where`, the displacement (dy, dx), |d| <= radius, that brings
    lab_from(p + d) closest (Euclidean Lab) to lab_to(p) in the linear model
    lab_from(p + d) = lab_from(p) + J(p) d, J by central differences: the least-squares
    step where it lies in the disc, else the best of `_CIRCLE_STEPS` points on its rim
    (a convex quadratic's minimum over a disc lies on the rim when not inside)."""
    gy = np.gradient(lab_from, axis=0)[where]
    gx = np.gradient(lab_from, axis=1)[where]
    r = (lab_to - lab_from)[where]
    a, b, c = (gy * gy).sum(-1), (gy * gx).sum(-1), (gx * gx).sum(-1)
    u, v = (gy * r).sum(-1), (gx * r).sum(-1)
    # Where (next to) nothing varies no displacement helps: keep d = 0 there (a gradient
    # under 1e-6 Lab units per px cannot explain a difference worth excusing).
    flat = ~(a + c > 1e-12)
    a_, c_ = a + _FIT_RIDGE * (a + c), c + _FIT_RIDGE * (a + c)
    det = np.where(flat, 1.0, a_ * c_ - b * b)  # > 0 elsewhere: a c >= b^2
    dy = np.where(flat, 0.0, (c_ * u - b * v) / det)
    dx = np.where(flat, 0.0, (a_ * v - b * u) / det)
    outside = np.flatnonzero(dy * dy + dx * dx > radius * radius)
    angle = np.linspace(0.0, 2.0 * np.pi, _CIRCLE_STEPS, endpoint=False)
    ey, ex = radius * np.sin(angle), radius * np.cos(angle)
    for start in range(0, outside.size, _CHUNK):  # bounded temporaries on large images
        i = outside[start:start + _CHUNK]
        q = (a[i, None] * ey**2 + 2.0 * b[i, None] * ey * ex + c[i, None] * ex**2
             - 2.0 * (u[i, None] * ey + v[i, None] * ex))
        best = np.argmin(q, axis=1)
        dy[i], dx[i] = ey[best], ex[best]
    return dy, dx


def _displaced_delta_e(lab_from: np.ndarray, lab_to: np.ndarray, where: np.ndarray,
                       radius: float) -> np.ndarray:
    """dE00 between lab_to(p) and lab_from(p + d) (bilinear, edges clamped) at the best
    displacement d of `_best_displacement`, for the pixels of `where`."""
    dy, dx = _best_displacement(lab_from, lab_to, where, radius)
    rows, cols = np.nonzero(where)
    moved = np.stack([ndimage.map_coordinates(lab_from[..., k], [rows + dy, cols + dx],
                                              order=1, mode="nearest")
                      for k in range(3)], axis=-1)
    return np.asarray(_colour().delta_E(moved, lab_to[where], method="CIE 2000"), np.float64)


def shift_explained_mask(lab_ref: np.ndarray, lab_test: np.ndarray, delta_e: np.ndarray,
                         radius: float, floor: float = EXPLAIN_DE) -> np.ndarray:
    """Mask without ids: True where a pixel's dE00 is over `floor` but a displacement of
    at most `radius` px explains it, in either direction: the reference displaced onto the
    test, or the test onto the reference, is within `floor` dE00 of the other there.

    lab_ref, lab_test: Lab (H, W, 3) of the *blurred* images; delta_e: their dE00 map.
    An edge drawn a fraction of a pixel apart (a silhouette, a hard shadow, aliasing) is
    explained; a missing or extra feature (a highlight, a shadow), a brightness or colour
    error on flat shading, is not, and stays tested. Pixels at or under `floor` need no
    excuse and stay tested too, so the masked share counts only the excused pixels.
    """
    delta_e = np.asarray(delta_e, np.float64)
    need = delta_e > floor
    mask = np.zeros(delta_e.shape, bool)
    if radius <= 0 or not need.any():
        return mask
    lab_ref = np.asarray(lab_ref, np.float64)
    lab_test = np.asarray(lab_test, np.float64)
    onto_test = _displaced_delta_e(lab_ref, lab_test, need, radius)
    onto_ref = _displaced_delta_e(lab_test, lab_ref, need, radius)
    mask[need] = np.minimum(onto_test, onto_ref) <= floor
    return mask


def _blur(rgb: np.ndarray, sigma: float) -> np.ndarray:
    if sigma <= 0:
        return rgb
    return np.stack([ndimage.gaussian_filter(rgb[:, :, c], sigma, mode="nearest")
                     for c in range(rgb.shape[2])], axis=2)


def _colour():
    """colour-science, imported without its import-time notice about matplotlib (which
    this project does not need) so CLI output stays clean and tests that treat warnings
    as errors can import it."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Matplotlib.* related API features")
        import colour
    return colour


def _to_lab(rgb: np.ndarray) -> np.ndarray:
    colour = _colour()
    d65 = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
    # RGB_to_XYZ, not sRGB_to_XYZ: the data is linear already; decode exactly once.
    xyz = colour.RGB_to_XYZ(np.clip(rgb, 0.0, 1.0), colour.RGB_COLOURSPACES["sRGB"],
                            illuminant=d65)
    return colour.XYZ_to_Lab(xyz, d65)


def _delta_e_lab(ref_rgb: np.ndarray, test_rgb: np.ndarray, blur_sigma: float):
    """dE00 map, the blurred images' Lab (ref, test)."""
    colour = _colour()
    lab_ref = _to_lab(_blur(ref_rgb, blur_sigma))
    lab_test = _to_lab(_blur(test_rgb, blur_sigma))
    de = np.asarray(colour.delta_E(lab_ref, lab_test, method="CIE 2000"), dtype=np.float64)
    return de, lab_ref, lab_test


def delta_e_map(ref_rgb: np.ndarray, test_rgb: np.ndarray,
                blur_sigma: float = BLUR_SIGMA_PX) -> np.ndarray:
    """Per-pixel CIEDE2000 (H, W) of two linear RGB images after the protocol's blur."""
    ref, test = _checked_pair(ref_rgb, test_rgb)
    return _delta_e_lab(np.nan_to_num(ref), np.nan_to_num(test), blur_sigma)[0]


def heatmap_rgb(delta_e: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """Display colours (H, W, 3) in [0, 1] for a dE00 map: black 0, blue 1, green 2.3,
    yellow 5, red 10 and above; masked pixels grey."""
    de = np.nan_to_num(np.asarray(delta_e, dtype=np.float64), nan=HEATMAP_RAMP[-1][0])
    stops = np.array([s for s, _ in HEATMAP_RAMP])
    colours = np.array([c for _, c in HEATMAP_RAMP])
    out = np.stack([np.interp(de, stops, colours[:, c]) for c in range(3)], axis=2)
    if mask is not None:
        out[np.asarray(mask, bool)] = HEATMAP_MASKED
    return out


def heatmap(delta_e: np.ndarray, path: str | os.PathLike,
            mask: np.ndarray | None = None) -> None:
    """Write `heatmap_rgb(delta_e, mask)` as an 8-bit PNG (atomically)."""
    save_display_png(path, heatmap_rgb(delta_e, mask))


def flip_map(ref_rgb: np.ndarray, test_rgb: np.ndarray) -> tuple[np.ndarray | None, str]:
    """Per-pixel LDR-FLIP (H, W) from OpenImageIO on unblurred clipped images, or None and
    the reason it is unavailable.

    OpenImageIO's FLIP_diff takes linear Rec.709 input (untagged buffers are assumed so)
    and returns a one-channel error map; hdr=0 is the original LDR-FLIP, whose figures
    docs/validation.md quotes. Checked once against NVIDIA's flip-evaluator 1.7 (LDR, on the
    sRGB-encoded images) on five POV-Ray renders: per-pixel maps agree within 6e-5.
    """
    try:
        import OpenImageIO as oiio
    except ImportError as exc:  # pragma: no cover - OpenImageIO is a dependency
        return None, f"OpenImageIO unavailable: {exc}"
    flip_diff = getattr(getattr(oiio, "ImageBufAlgo", None), "FLIP_diff", None)
    if flip_diff is None:
        return None, "this OpenImageIO has no ImageBufAlgo.FLIP_diff"
    ref_buf = oiio.ImageBuf(np.ascontiguousarray(np.clip(ref_rgb, 0, 1), np.float32))
    test_buf = oiio.ImageBuf(np.ascontiguousarray(np.clip(test_rgb, 0, 1), np.float32))
    result = flip_diff(ref_buf, test_buf, hdr=0)
    if result.has_error:
        return None, f"FLIP_diff failed: {result.geterror()}"
    return np.asarray(result.get_pixels(oiio.FLOAT), np.float64)[..., 0], "OpenImageIO FLIP_diff, LDR"


def _flip_mean(ref_rgb: np.ndarray, test_rgb: np.ndarray,
               mask: np.ndarray) -> tuple[float | None, str]:
    """Mean LDR-FLIP over unmasked pixels."""
    values, note = flip_map(ref_rgb, test_rgb)
    if values is None:
        return None, note
    keep = ~mask
    if not keep.any():
        return None, "every pixel is masked"
    return float(values[keep].mean()), note + ", mean over unmasked"


def _checked_pair(ref_rgb, test_rgb):
    ref = _as_rgb("reference", ref_rgb)
    test = _as_rgb("test", test_rgb)
    if ref.shape != test.shape:
        raise ValueError(f"image sizes differ: reference {ref.shape[1]}x{ref.shape[0]}, "
                         f"test {test.shape[1]}x{test.shape[0]}")
    return ref, test


# ---------------------------------------------------------------------------------------
# The comparison
# ---------------------------------------------------------------------------------------


def compare(ref_rgb: np.ndarray, test_rgb: np.ndarray, ids: np.ndarray | None = None,
            limits: Limits = Limits(), *, flip: bool = True) -> CompareResult:
    """Compare a test render against a reference (both linear RGB, same size).

    ids: the test render's object-id buffer (H, W), for the silhouette mask; without it
        the mask holds the pixels whose difference a displacement within
        `limits.max_shift` explains (`shift_explained_mask`).
    flip: compute the FLIP mean (about as costly as the rest together).
    """
    ref, test = _checked_pair(ref_rgb, test_rgb)
    height, width = ref.shape[:2]
    nonfinite_ref = int((~np.isfinite(ref)).any(axis=2).sum())
    nonfinite_test = int((~np.isfinite(test)).any(axis=2).sum())
    # A NaN would spread through the blur; count it as a failure, compare the rest as 0.
    ref = np.nan_to_num(ref, nan=0.0, posinf=1.0, neginf=0.0)
    test = np.nan_to_num(test, nan=0.0, posinf=1.0, neginf=0.0)

    dx, dy = estimate_shift(luminance(np.clip(ref, 0, 1)), luminance(np.clip(test, 0, 1)))
    de, lab_ref, lab_test = _delta_e_lab(ref, test, BLUR_SIGMA_PX)
    dl = lab_test[..., 0] - lab_ref[..., 0]

    if ids is not None:
        ids = np.asarray(ids)
        if ids.shape != (height, width):
            raise ValueError(f"object ids must have shape {(height, width)}, got {ids.shape}")
        mask, mask_source = silhouette_mask(ids), "ids"
    else:
        mask = shift_explained_mask(lab_ref, lab_test, de, limits.max_shift)
        mask_source = "shift"
    keep = ~mask
    values = de[keep]
    if values.size:
        p95, p99 = np.percentile(values, [95, 99])
        stats = dict(mean=float(values.mean()), p95=float(p95), p99=float(p99),
                     max=float(values.max()),
                     share_over_2_3=float((values > VISIBLE_DE).mean()),
                     share_over_5=float((values > LARGE_DE).mean()),
                     mean_dl=float(dl[keep].mean()))
    else:
        stats = dict.fromkeys(("mean", "p95", "p99", "max", "share_over_2_3",
                               "share_over_5", "mean_dl"), math.nan)

    flip_mean, flip_note = (_flip_mean(ref, test, mask) if flip
                            else (None, "not computed (flip=False)"))
    result = CompareResult(
        width=width, height=height, **stats, shift_dx=dx, shift_dy=dy,
        shift=math.hypot(dx, dy), masked_fraction=float(mask.mean()),
        mask_source=mask_source, flip_mean=flip_mean, flip_note=flip_note,
        nonfinite_ref=nonfinite_ref, nonfinite_test=nonfinite_test, limits=limits,
        delta_e=de, mask=mask)
    result.failures = _failures(result, limits)
    return result


def _failures(r: CompareResult, limits: Limits) -> list[str]:
    failures = []
    if r.nonfinite_ref or r.nonfinite_test:
        failures.append(f"non-finite pixels: reference {r.nonfinite_ref}, "
                        f"test {r.nonfinite_test}")
    if r.shift > limits.max_shift:
        failures.append(f"shift {r.shift:.3f} px (dx {r.shift_dx:+.2f}, "
                        f"dy {r.shift_dy:+.2f}) > {limits.max_shift} px")
    if r.masked_fraction > limits.max_masked:
        failures.append(f"masked {r.masked_fraction:.1%} of pixels > "
                        f"{limits.max_masked:.1%} (too little left to compare)")
    if not math.isfinite(r.mean):
        failures.append("no unmasked pixels to compare")
        return failures
    if r.mean > limits.max_mean:
        failures.append(f"mean dE00 {r.mean:.3f} > {limits.max_mean}")
    if r.p99 > limits.max_p99:
        failures.append(f"p99 dE00 {r.p99:.3f} > {limits.max_p99}")
    if r.share_over_2_3 > limits.max_share_over_2_3:
        failures.append(f"pixels over dE00 {VISIBLE_DE} {r.share_over_2_3:.2%} > "
                        f"{limits.max_share_over_2_3:.2%}")
    if limits.max_share_over_5 is not None and r.share_over_5 > limits.max_share_over_5:
        failures.append(f"pixels over dE00 {LARGE_DE:g} {r.share_over_5:.2%} > "
                        f"{limits.max_share_over_5:.2%}")
    if abs(r.mean_dl) > limits.max_abs_mean_dl:
        failures.append(f"mean dL* {r.mean_dl:+.3f} outside +-{limits.max_abs_mean_dl}")
    if limits.max_flip is not None and r.flip_mean is not None and r.flip_mean > limits.max_flip:
        failures.append(f"FLIP mean {r.flip_mean:.4f} > {limits.max_flip}")
    return failures


def summary_table(r: CompareResult) -> str:
    """A readable multi-line summary: statistic, value, limit, verdict."""
    lim = r.limits

    def row(name, value, limit, bad):
        verdict = "FAIL" if bad else ("ok" if limit and limit != "reported" else "")
        return f"  {name:<22} {value:>12} {limit:>12}  {verdict}".rstrip()

    def num(v, fmt):
        return "n/a" if v is None or not math.isfinite(v) else format(v, fmt)

    finite = math.isfinite(r.mean)
    lines = [
        f"compare {r.width}x{r.height}, " + (
            "mask from ids" if r.mask_source == "ids" else
            f"mask: differences a shift of up to {lim.max_shift:g} px explains"),
        f"  {'statistic':<22} {'value':>12} {'limit':>12}",
        row("mean dE00", num(r.mean, ".3f"), f"<= {lim.max_mean}",
            finite and r.mean > lim.max_mean),
        row("p95 dE00", num(r.p95, ".3f"), "", False),
        row("p99 dE00", num(r.p99, ".3f"), f"<= {lim.max_p99}",
            finite and r.p99 > lim.max_p99),
        row("max dE00", num(r.max, ".3f"), "", False),
        row(f"over {VISIBLE_DE}", num(100 * r.share_over_2_3, ".2f") + " %",
            f"<= {100 * lim.max_share_over_2_3:g} %",
            finite and r.share_over_2_3 > lim.max_share_over_2_3),
        row(f"over {LARGE_DE:g}", num(100 * r.share_over_5, ".2f") + " %",
            "reported" if lim.max_share_over_5 is None
            else f"<= {100 * lim.max_share_over_5:g} %",
            finite and lim.max_share_over_5 is not None
            and r.share_over_5 > lim.max_share_over_5),
        row("mean signed dL*", num(r.mean_dl, "+.3f"), f"+-{lim.max_abs_mean_dl}",
            finite and abs(r.mean_dl) > lim.max_abs_mean_dl),
        row("shift (px)", f"{r.shift:.3f}", f"<= {lim.max_shift}", r.shift > lim.max_shift),
        row("  dx, dy", f"{r.shift_dx:+.2f},{r.shift_dy:+.2f}", "", False),
        row("masked", f"{100 * r.masked_fraction:.2f} %", f"<= {100 * lim.max_masked:g} %",
            r.masked_fraction > lim.max_masked),
        row("FLIP mean", num(r.flip_mean, ".4f"),
            "reported" if lim.max_flip is None else f"<= {lim.max_flip}",
            lim.max_flip is not None and r.flip_mean is not None
            and r.flip_mean > lim.max_flip),
    ]
    if r.flip_mean is None:
        lines.append(f"  (FLIP: {r.flip_note})")
    lines.append("PASS" if r.passed else "FAIL: " + "; ".join(r.failures))
    return "\n".join(lines)
