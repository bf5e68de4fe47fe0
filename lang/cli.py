"""The `whitted` command line. Exit codes: 0 success, 1 scene error, 2 usage error."""

from __future__ import annotations

import argparse
import sys

from lang.errors import SceneError

# Subcommands that other packages add: (module, register function).
PLUGINS = (("renderer.cli", "register"), ("lang.pov_cli", "register"),
           ("renderer.compare_cli", "register"), ("lang.golden", "register"))


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # usage errors exit 2 with the usage line, as argparse does
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _load(path):
    from lang import parse_file
    return parse_file(path)


def cmd_check(args) -> int:
    from lang.summary import summarize
    print(summarize(_load(args.file)))
    return 0


def cmd_ir(args) -> int:
    from lang.irjson import to_json
    sys.stdout.write(to_json(_load(args.file)))
    return 0


def cmd_fmt(args) -> int:
    from lang.fmt import format_scene
    sys.stdout.write(format_scene(_load(args.file)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="whitted", description="Scene compiler and Whitted ray tracer, "
                     "validated against POV-Ray 3.7.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, func, text in (("check", cmd_check, "validate a scene and summarise it"),
                             ("ir", cmd_ir, "print the scene's IR as JSON"),
                             ("fmt", cmd_fmt, "print the scene in canonical form")):
        p = sub.add_parser(name, help=text, description=text)
        p.add_argument("file", metavar="FILE", help="a .scene file")
        p.set_defaults(func=func)
    import importlib
    for module, register in PLUGINS:
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name != module:
                raise
            continue
        getattr(mod, register)(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except SceneError as e:
        print(str(e), file=sys.stderr)
        return 1
    except BrokenPipeError:
        return 0
    except KeyboardInterrupt:
        print("whitted: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
