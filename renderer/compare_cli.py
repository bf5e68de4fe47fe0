"""`whitted compare REF TEST`: the docs/validation.md comparison from the command line.

Exit status: 0 within limits, 1 outside them, 2 when an input cannot be used (unreadable,
sizes differ, bad id buffer, a scene that does not parse or render) or the heat map cannot
be written. `lang.cli` calls `register(subparsers)` and then `args.func(args)`.

`--scene FILE` renders FILE's object-id buffer at the images' size (pixel-centre rays, one
per pixel: the ids every antialias mode writes) and masks with it, as `--ids` would.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from renderer.compare import LARGE_DE, VISIBLE_DE, Limits, compare, heatmap, summary_table
from renderer.image import ImageReadError, ImageWriteError, load_image

EXIT_PASS, EXIT_FAIL, EXIT_BAD_INPUT = 0, 1, 2
_DEFAULTS = Limits()


def register(subparsers) -> argparse.ArgumentParser:
    """Add the `compare` sub-command to an argparse sub-parser collection."""
    p = subparsers.add_parser(
        "compare", help="compare a render against a reference image (CIEDE2000 protocol)",
        description="Compare TEST against REF as validation.md prescribes: shift estimate, "
                    "sigma-1 blur, silhouette mask, per-pixel CIEDE2000 statistics. "
                    "Exit 0 within limits, 1 outside, 2 on unusable input.")
    p.add_argument("ref", metavar="REF", help="reference image (e.g. POV-Ray's output)")
    p.add_argument("test", metavar="TEST", help="image under test (our render)")
    p.add_argument("--json", action="store_true", help="print the statistics as JSON")
    p.add_argument("--heatmap", metavar="OUT.png", help="write a dE00 heat map PNG")
    source = p.add_mutually_exclusive_group()
    source.add_argument("--ids", metavar="IDS.exr",
                        help="TEST's object-id buffer (first channel, integer ids, -1 "
                             "background; `whitted render --ids` writes it) for the "
                             "silhouette mask; without ids (or --scene) the mask holds the "
                             "pixels whose difference a shift within --max-shift explains")
    source.add_argument("--scene", metavar="FILE",
                        help="the .scene both images were rendered from, at their size: "
                             "its object-id buffer is rendered at that size (one ray per "
                             "pixel) and used as --ids would be")
    p.add_argument("--no-flip", action="store_true", help="skip the FLIP statistic")
    g = p.add_argument_group("limits")
    g.add_argument("--max-mean", type=float, default=_DEFAULTS.max_mean, metavar="DE",
                   help=f"mean dE00 (default {_DEFAULTS.max_mean})")
    g.add_argument("--max-p99", type=float, default=_DEFAULTS.max_p99, metavar="DE",
                   help=f"99th percentile dE00 (default {_DEFAULTS.max_p99})")
    g.add_argument("--max-over", type=float, default=100 * _DEFAULTS.max_share_over_2_3,
                   metavar="PERCENT",
                   help=f"percent of pixels over dE00 {VISIBLE_DE} "
                        f"(default {100 * _DEFAULTS.max_share_over_2_3:g})")
    g.add_argument("--max-over5", type=float, default=None, metavar="PERCENT",
                   help=f"percent of pixels over dE00 {LARGE_DE:g} (default: reported only)")
    g.add_argument("--max-dl", type=float, default=_DEFAULTS.max_abs_mean_dl, metavar="DL",
                   help=f"|mean signed dL*| (default {_DEFAULTS.max_abs_mean_dl})")
    g.add_argument("--max-shift", type=float, default=_DEFAULTS.max_shift, metavar="PX",
                   help=f"shift magnitude in pixels (default {_DEFAULTS.max_shift})")
    g.add_argument("--max-masked", type=float, default=100 * _DEFAULTS.max_masked,
                   metavar="PERCENT",
                   help=f"percent of pixels masked (default {100 * _DEFAULTS.max_masked:g})")
    p.set_defaults(func=run)
    return p


def _load_rgb(path: str) -> np.ndarray:
    """Linear RGB composited over black (PNG alpha is straight, EXR premultiplied)."""
    pixels, info = load_image(path)
    alpha = info["alpha_channel"]
    colour = [c for c in range(pixels.shape[2]) if c != alpha][:3]
    rgb = pixels[:, :, colour]
    if alpha >= 0 and not info["premultiplied"]:
        rgb = rgb * pixels[:, :, alpha:alpha + 1]
    return rgb


def _load_ids(path: str) -> np.ndarray:
    pixels, _ = load_image(path)
    ids = pixels[:, :, 0].astype(np.float64)
    if not np.all(np.isfinite(ids)) or np.any(ids != np.round(ids)):
        raise ValueError(f"{path}: the id buffer must hold integer object ids")
    return ids.astype(np.int64)


def scene_ids(path: str, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """The object-id buffer of the scene file at `path` rendered at width x height, and
    the rendered image (linear RGB) it came with.

    One ray per pixel through its centre: the renderer takes every antialias mode's ids
    from that ray, so the buffer equals the one a full render at this size writes. Raises
    ValueError when the file does not parse or cannot be rendered.
    """
    import lang
    from lang import ir
    from renderer import render
    try:
        scene = lang.parse_file(path)
        image = render(scene, width, height, antialias=ir.Antialias("none"), kernel="auto")
    except (lang.SceneError, OSError, MemoryError) as exc:
        raise ValueError(f"--scene: {exc}") from exc
    return image.object_ids, image.rgb


def _scene_warning(path: str, rendered: np.ndarray, test: np.ndarray,
                   limits: Limits) -> str | None:
    """A warning when the scene's render is displaced from TEST by more than the shift
    limit: its ids would then mask the wrong pixels (another scene, size or camera)."""
    from renderer.compare import estimate_shift, luminance
    dx, dy = estimate_shift(luminance(np.clip(np.nan_to_num(rendered), 0, 1)),
                            luminance(np.clip(np.nan_to_num(test), 0, 1)))
    shift = float(np.hypot(dx, dy))
    if shift <= limits.max_shift:
        return None
    return (f"warning: TEST is displaced {shift:.2f} px from {path} rendered at "
            f"{test.shape[1]}x{test.shape[0]}; its ids may not fit the images (another "
            f"scene, size or camera?)")


def run(args: argparse.Namespace) -> int:
    """Run one comparison; returns the exit status."""
    limits = Limits(max_mean=args.max_mean, max_p99=args.max_p99,
                    max_share_over_2_3=args.max_over / 100.0,
                    max_share_over_5=(None if args.max_over5 is None
                                      else args.max_over5 / 100.0),
                    max_abs_mean_dl=args.max_dl, max_shift=args.max_shift,
                    max_masked=args.max_masked / 100.0)
    try:
        ref = _load_rgb(args.ref)
        test = _load_rgb(args.test)
        ids, warning = (_load_ids(args.ids) if args.ids else None), None
        if getattr(args, "scene", None):
            if ref.shape[:2] != test.shape[:2]:  # refused before anything is rendered
                raise ValueError(f"image sizes differ: reference {ref.shape[1]}x"
                                 f"{ref.shape[0]}, test {test.shape[1]}x{test.shape[0]}")
            ids, rendered = scene_ids(args.scene, test.shape[1], test.shape[0])
            warning = _scene_warning(args.scene, rendered, test, limits)
        result = compare(ref, test, ids, limits, flip=not args.no_flip)
        if args.heatmap:
            heatmap(result.delta_e, args.heatmap, result.mask)
    except (ImageReadError, ImageWriteError, ValueError) as exc:
        print(f"whitted compare: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if warning:
        print(f"whitted compare: {warning}", file=sys.stderr)
    scene = getattr(args, "scene", None)
    if args.json:
        print(json.dumps({"ref": args.ref, "test": args.test, "ids": args.ids,
                          "scene": scene, **result.to_dict()}, indent=2))
    else:
        print(f"ref:  {args.ref}\ntest: {args.test}")
        if args.ids or scene:
            print(f"ids:  {args.ids}" if args.ids else
                  f"ids:  rendered from {scene} at {result.width}x{result.height}")
        print(summary_table(result))
        if args.heatmap:
            print(f"heat map: {args.heatmap} (black 0, blue 1, green {VISIBLE_DE}, "
                  f"yellow {LARGE_DE:g}, red >= 10 dE00; grey masked)")
    return EXIT_PASS if result.passed else EXIT_FAIL


def main(argv: list[str] | None = None) -> int:
    """Stand-alone entry (`python -m renderer.compare_cli compare REF TEST`)."""
    parser = argparse.ArgumentParser(prog="whitted")
    sub = parser.add_subparsers(dest="command", required=True)
    register(sub)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
