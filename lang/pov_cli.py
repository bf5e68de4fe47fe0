"""`whitted pov` (write POV-Ray SDL), and the option handling it shares with `whitted povray`
(renderer/povray_cli.py, which renders with POV-Ray and so lives beside the renderer).

`register(subparsers)` adds `pov` to the main CLI. `run_pov` returns the exit status: 0 ok;
1 a scene error, with the message on stderr and no traceback; 2 a usage error.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


def warm() -> None:
    """What a warm server (lang/warm.py) loads for `pov`."""
    import lang.build  # noqa: F401
    import lang.pov  # noqa: F401


def register(subparsers) -> None:
    pov = subparsers.add_parser(
        "pov", help="translate a scene to POV-Ray 3.7 SDL",
        description="Write the scene as a POV-Ray 3.7 .pov file. Constructs POV-Ray cannot "
                    "express exactly are errors unless --approximate.")
    pov.add_argument("file", help="the .scene file")
    pov.add_argument("-o", "--output", default="-",
                     help="the .pov file to write (default: standard output)")
    _common(pov)
    pov.set_defaults(func=run_pov)


def _common(parser) -> None:
    parser.add_argument("--width", type=int, help="image width in pixels (default: the scene's)")
    parser.add_argument("--height", type=int, help="image height in pixels")
    parser.add_argument("--approximate", action="store_true",
                        help="write the nearest POV-Ray equivalent, with a warning per difference")


def _usage_problem(args) -> str | None:
    from lang.outfiles import output_problem, same_file_problem
    for name in ("width", "height", "aa"):
        value = getattr(args, name, None)
        if value is not None and value < 1:
            return f"--{name} must be at least 1, got {value}"
    if getattr(args, "timeout", None) is not None and not args.timeout > 0:
        return f"--timeout must be positive, got {args.timeout:g}"
    if args.output != "-":  # checked before the translation and the render
        return (same_file_problem({"FILE": args.file, "-o": args.output})
                or output_problem(args.output))
    return None


def with_sources(diagnostics) -> list:
    """Diagnostics with their source lines filled in where the file is readable (the
    translator knows positions, not the text), so they print like parse errors."""
    from lang.errors import Diagnostic
    texts: dict[str, list[str] | None] = {}

    def line_of(pos):
        if pos.file not in texts:
            try:
                texts[pos.file] = Path(pos.file).read_text(encoding="utf-8").splitlines()
            except (OSError, UnicodeDecodeError, ValueError):
                texts[pos.file] = None
        lines = texts[pos.file]
        return lines[pos.line - 1] if lines and 1 <= pos.line <= len(lines) else None

    return [d if d.source_line is not None else Diagnostic(d.pos, d.message, line_of(d.pos))
            for d in diagnostics]


def _fail(error) -> int:
    from lang.errors import SceneError
    print(str(SceneError(with_sources(error.diagnostics))), file=sys.stderr)
    return EXIT_FAILED


def _warn(warnings) -> None:
    for w in with_sources(warnings):
        print(f"warning: {w}", file=sys.stderr)


def run_pov(args: argparse.Namespace) -> int:
    import lang
    from lang.pov import to_pov

    problem = _usage_problem(args)
    if problem:
        print(f"whitted pov: {problem}", file=sys.stderr)
        return EXIT_USAGE
    try:
        scene = lang.parse_file(args.file)
        text, warnings = to_pov(scene, args.width, args.height, args.approximate)
    except lang.SceneError as e:
        return _fail(e)
    except OSError as e:
        print(f"whitted pov: {e}", file=sys.stderr)
        return EXIT_FAILED
    _warn(warnings)
    if args.output == "-":
        sys.stdout.write(text)
        return EXIT_OK
    from lang.outfiles import write_text
    try:
        write_text(args.output, text)
    except OSError as e:
        print(f"whitted pov: {e}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
