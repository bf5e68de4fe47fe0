"""The `whitted` command line. Exit codes: 0 success, 1 scene error, 2 usage error."""

from __future__ import annotations

import argparse
import os
import signal
import sys

# OpenBLAS (numpy's, and scipy's, which Numba imports) starts a pool of threads that spin
# while the process starts up, taking cores from it; whitted's kernels make no BLAS calls.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _small_pages() -> None:
    """numpy asks Linux for huge pages for every array of 4 MiB or more (madvise). Where the
    kernel has none free, as on the machines whitted is measured on (2 cores, 24 GiB; no
    huge page in use: /proc/meminfo's AnonHugePages 0 kB), each fault of such an array first
    tries to compact memory: 400 MB of fresh np.zeros filled in 0.8-2.4 s, against 0.2 s
    without the request, and a million-triangle mesh (344 MB of primitive rows) rendered
    1.36 times as long (whole process, median of 5 pairs; system time 2.2 s against 0.9 s).
    So whitted's commands do not ask, unless NUMPY_MADVISE_HUGEPAGE (numpy's own setting,
    read when numpy loads) says otherwise."""
    if "NUMPY_MADVISE_HUGEPAGE" in os.environ:
        return
    import numpy as np
    core = getattr(np, "_core", None) or np.core  # (numpy 2; 1.26 names it np.core)
    set_madvise = getattr(core.multiarray, "_set_madvise_hugepage", None)
    if set_madvise is not None:
        set_madvise(False)


# Subcommands that other modules add: command -> module with a `register(subparsers)`.
# Only the module of the command being run is imported, so `whitted render` does not pay
# for scipy (compare) or POV-Ray's translator.
PLUGINS = {"render": "renderer.cli", "pov": "lang.pov_cli", "povray": "renderer.povray_cli",
           "compare": "renderer.compare_cli", "golden": "renderer.golden",
           "watch": "renderer.watch"}


LANG_COMMANDS = ("check", "ir", "fmt")


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # usage errors exit 2 with the usage line, as argparse does
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _load(path):
    from lang import parse_file
    return parse_file(path)


def warm() -> None:
    """What a warm server (lang/warm.py) loads for the language's own commands."""
    import lang.build  # noqa: F401
    import lang.fmt  # noqa: F401
    import lang.irjson  # noqa: F401
    import lang.lint  # noqa: F401
    import lang.summary  # noqa: F401


def cmd_check(args) -> int:
    from lang.lint import lint
    from lang.summary import summarize
    scene = _load(args.file)
    print(summarize(scene))
    for warning in lint(scene):
        print(f"warning: {warning}", file=sys.stderr)
    return 0


def cmd_ir(args) -> int:
    from lang.irjson import to_json
    sys.stdout.write(to_json(_load(args.file)))
    return 0


def cmd_fmt(args) -> int:
    from lang.fmt import format_scene
    sys.stdout.write(format_scene(_load(args.file)))
    return 0


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser; with `command`, only that command's plugin is loaded."""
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
    # The language's own commands (check, ir, fmt) load no plugin: `lang` stands alone, and
    # they run where Numba is missing. Without a command (--help) every plugin is listed.
    if command in PLUGINS:
        modules = [PLUGINS[command]]
    elif command in LANG_COMMANDS:
        modules = []
    else:
        modules = list(dict.fromkeys(PLUGINS.values()))
    for module in modules:
        importlib.import_module(module).register(sub)
    return parser


class Terminated(BaseException):
    """SIGTERM or SIGHUP, raised in the main thread like KeyboardInterrupt for SIGINT, so
    that every writer's clean-up runs (temporary files removed, POV-Ray stopped)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _terminate(signum, frame):
    raise Terminated(signum)


def main(argv=None) -> int:
    return _main(argv)[0]


def _main(argv):
    """(exit code, whether the process may end without the interpreter's teardown)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    _small_pages()
    command = (argv[0] if argv and (argv[0] in PLUGINS or argv[0] in LANG_COMMANDS)
               else None)
    parser = build_parser(command)
    args = parser.parse_args(argv)
    fast = getattr(args, "fast_exit", False)
    from lang.errors import SceneError
    handlers = {}
    try:
        for sig in (signal.SIGTERM, signal.SIGHUP):
            handlers[sig] = signal.signal(sig, _terminate)
    except ValueError:  # not the main thread (main() called from a worker): leave them
        pass
    try:
        return args.func(args), fast
    except SceneError as e:
        print(str(e), file=sys.stderr)
        return 1, fast
    except BrokenPipeError:
        return 0, False
    except KeyboardInterrupt:
        print("whitted: interrupted", file=sys.stderr)
        return 130, True
    except Terminated as e:
        print(f"whitted: terminated ({signal.Signals(e.signum).name})", file=sys.stderr)
        return 128 + e.signum, True  # render threads may still run: do not wait for them
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)


def entry() -> None:
    """The `whitted` console script and `python -m lang.cli`. A command that closes all its
    outputs itself (`fast_exit`, the render command) ends the process with os._exit after
    flushing stdout and stderr: the interpreter's teardown (freeing every module, the image
    buffers and the JIT's memory) took 60-90 ms of a 1080p render and writes nothing.
    A command a warm server serves (lang/warm.py) runs there when one answers; else here,
    and then a server is started for the runs that follow."""
    from lang import warm
    argv = sys.argv[1:]
    key = warm.server_key() if argv and argv[0] in warm.SERVED and warm.enabled() else None
    if key is not None:
        code = warm.run_served(argv, key)
        if code is not None:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    code, fast = _main(None)
    if key is not None:
        warm.start_server(key)
    if fast:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
