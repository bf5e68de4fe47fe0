"""`whitted povray`: translate a scene, render it with POV-Ray 3.7 and write the image as
`whitted render` does. A driver of both halves (the translator in lang, the image writer and
the POV-Ray runner here), so it lives beside the renderer, not in lang.

Exit status: 0 ok; 1 a scene error or a POV-Ray failure, with the message on stderr and no
traceback; 2 a usage error.
"""

from __future__ import annotations

import argparse
import sys

from lang.pov_cli import EXIT_FAILED, EXIT_OK, EXIT_USAGE, _common, _fail, _usage_problem, _warn


def register(subparsers) -> None:
    povray = subparsers.add_parser(
        "povray", help="render a scene with POV-Ray 3.7",
        description="Translate the scene, render it with POV-Ray (headless, deterministic) "
                    "and write the image like `whitted render` does.")
    povray.add_argument("file", help="the .scene file")
    povray.add_argument("-o", "--output", required=True, help="the image to write (.png .tif .ppm .jpg .exr .hdr)")
    _common(povray)
    povray.add_argument("--aa", type=int, metavar="N",
                        help="an N x N grid of samples per pixel (overrides the scene's "
                             "antialias; 1: none)")
    povray.add_argument("--bits", type=int, choices=(8, 16), help="PNG bits per channel")
    povray.add_argument("--float", action="store_true", dest="float32",
                        help="32-bit float EXR (default: half)")
    povray.add_argument("--alpha", action="store_true", help="write an alpha channel")
    povray.add_argument("--timeout", type=float, default=None, metavar="S",
                        help="give up after S seconds")
    povray.set_defaults(func=run_povray)


def run_povray(args: argparse.Namespace) -> int:
    import lang
    from renderer.povray import DEFAULT_TIMEOUT_S, PovrayError, render_with_povray

    from renderer.image import option_problem
    problem = (option_problem(args.output, args.bits, args.float32, args.alpha)
               or _usage_problem(args))
    if problem:
        print(f"whitted povray: {problem}", file=sys.stderr)
        return EXIT_USAGE
    try:
        scene = lang.parse_file(args.file)
        result = render_with_povray(
            scene, args.output, width=args.width, height=args.height, aa=args.aa,
            timeout=args.timeout or DEFAULT_TIMEOUT_S, approximate=args.approximate,
            bits=args.bits, float32=args.float32, alpha=args.alpha)
    except lang.SceneError as e:
        return _fail(e)
    except (PovrayError, OSError, ValueError, MemoryError) as e:
        print(f"whitted povray: {e or 'out of memory'}", file=sys.stderr)
        return EXIT_FAILED
    _warn(result.warnings)
    return EXIT_OK
