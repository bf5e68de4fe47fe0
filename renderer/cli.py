"""`whitted render FILE -o OUT ...`: the render subcommand (registered by lang/cli.py)."""

from __future__ import annotations

import argparse
import gc
import sys
import time
from pathlib import Path

EXIT_OK, EXIT_SCENE, EXIT_USAGE = 0, 1, 2


def register(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "render", help="render a scene to an image",
        description="Render a scene file. The extension of OUT picks the format: .png, "
                    ".tif (8-bit sRGB; --bits 16 for 16-bit), .ppm (8 or 16), .jpg (8-bit), "
                    ".exr (linear half float; --float for 32-bit) or .hdr (Radiance RGBE).")
    add_render_options(p)
    p.set_defaults(func=run, fast_exit=True)  # every output is closed when run returns
    return p


def add_render_options(p) -> None:
    """The options of `render`, shared with `watch`."""
    p.add_argument("file", help="the .scene file")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="output image (.png .tif .ppm .jpg .exr .hdr)")
    p.add_argument("--width", type=int, help="image width (default: the scene's)")
    p.add_argument("--height", type=int, help="image height (default: the scene's)")
    p.add_argument("--aa", type=int, metavar="N",
                   help="an N x N grid of samples per pixel, box-filtered (overrides the "
                        "scene's antialias; 1: none)")
    p.add_argument("--threads", type=int, metavar="T", help="render threads (default: all)")
    p.add_argument("--bits", type=int, choices=(8, 16), help="PNG bits per channel")
    p.add_argument("--float", action="store_true", help="32-bit float EXR (default half)")
    p.add_argument("--alpha", action="store_true", help="write an alpha channel")
    p.add_argument("--stats", action="store_true", help="print render statistics")
    p.add_argument("--stats-json", metavar="PATH", help="write render statistics as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--ids", metavar="IDS.exr",
                   help="also write the object-id buffer (for `whitted compare --ids`)")
    p.add_argument("--band-rows", type=int, metavar="N",
                   help="render N rows at a time, streaming them to the file (default: the "
                        "whole image at once where it fits in memory, else bands that do)")
    p.add_argument("--kernel", choices=("auto", "exact", "all"), default="auto",
                   help="'auto' (default): the scene's own kernel, or a compiled one with "
                        "more features when compiling would not repay itself; 'exact': "
                        "always the scene's own; 'all': the all-features kernel")


def warm() -> None:
    """What a warm server (lang/warm.py) loads once for all the renders it serves: the
    modules a render imports, and Numba's typing and lowering registries, which it fills on
    the first call of any compiled function (0.15 s). Nothing here starts a thread or
    renders: the server forks its children after this."""
    import OpenImageIO  # noqa: F401
    from numba.core.registry import cpu_target

    import lang.build  # noqa: F401
    import lang.imagesize  # noqa: F401
    import lang.outfiles  # noqa: F401
    import renderer.image  # noqa: F401
    import renderer.memory  # noqa: F401
    import renderer.pack  # noqa: F401
    import renderer.render  # noqa: F401
    import renderer.specialise  # noqa: F401
    import renderer.stats  # noqa: F401
    cpu_target.target_context.refresh()
    cpu_target.typing_context.refresh()
    from renderer import bvh
    bvh.load_builders()  # (from Numba's cache only: nothing compiled, no thread started)
    # OpenImageIO reads its colour configuration on the first write that names a colour
    # space (30 ms); this reads it and starts no thread (an EXR output would start
    # OpenEXR's pool, which a fork must not inherit).
    OpenImageIO.equivalent_colorspace("sRGB", "lin_rec709")


def _usage(msg: str) -> int:
    print(f"whitted render: error: {msg}", file=sys.stderr)
    return EXIT_USAGE


def validate_render_args(args) -> str | None:
    """The usage problem of a render's options, or None; checked before anything runs."""
    from renderer.image import option_problem
    from renderer.memory import env_problem
    problem = option_problem(args.output, args.bits, args.float, args.alpha) or env_problem()
    if problem:
        return problem
    for name in ("width", "height", "threads", "band_rows"):
        v = getattr(args, name)
        if v is not None and v < 1:
            return f"--{name.replace('_', '-')} must be at least 1"
    if args.aa is not None and args.aa < 1:
        return "--aa must be at least 1"
    if args.ids is not None and Path(args.ids).suffix.lower() != ".exr":
        return "--ids must name an .exr file"
    # Every output is checked before the render, so a bad path costs no render, and no two
    # options may name one file (the second write would replace the first).
    from lang.outfiles import output_problem, same_file_problem
    problem = same_file_problem({"FILE": args.file, "-o": args.output, "--ids": args.ids,
                                 "--stats-json": args.stats_json})
    for what, path in (("image", args.output), ("id buffer", args.ids),
                       ("statistics", args.stats_json)):
        if problem is None and path is not None:
            problem = output_problem(path, what)
    return problem


def run(args) -> int:
    problem = validate_render_args(args)
    if problem:
        return _usage(problem)
    return render_once(args, quiet=args.quiet)[0]


def render_once(args, quiet: bool, freeze: bool = True):
    """Parse, render and write as the options say: (exit status, the scene or None, the
    statistics or None). Every problem is printed (one message, no traceback). `freeze`:
    the one-shot command's collector trick below (a long-running watch must not freeze the
    objects of every parse)."""
    out = Path(args.output)
    ext = out.suffix.lower()

    # Start-up (Numba's imports, lark's, the parse) makes some 90,000 container objects that
    # live to the end, and almost no garbage; the cyclic collector walked them again and
    # again (0.15-0.25 s of a run, measured). It is off until the scene is parsed, and what
    # exists then is frozen out of later collections (gc.freeze), which go on as usual.
    if freeze:
        gc.disable()
    try:
        import lang
        from lang.errors import SceneError
        from lang.ir import Antialias
        from renderer import stats as st
        from renderer.render import render

        t = time.perf_counter()
        try:
            scene = lang.parse_file(args.file)
        except SceneError as e:
            print(str(e), file=sys.stderr)
            return EXIT_SCENE, None, None
        except OSError as e:
            print(f"{args.file}: {e.strerror or e}", file=sys.stderr)
            return EXIT_SCENE, None, None
        parse_time = time.perf_counter() - t
    finally:
        if freeze:
            gc.freeze()
            gc.enable()
    if not scene.objects:  # an include library, or a scene still being written
        print(f"{args.file}: the file places no objects, so there is nothing to render "
              "(a file of definitions is meant to be included)", file=sys.stderr)
        return EXIT_SCENE, None, None

    aa = scene.settings.antialias
    if args.aa is not None:  # as `whitted povray --aa N`: an N x N grid, 1 for none
        aa = Antialias("grid", args.aa) if args.aa > 1 else Antialias("none")
    options = dict(width=args.width, height=args.height, antialias=aa, threads=args.threads,
                   alpha=args.alpha, kernel=args.kernel,
                   progress=(not quiet) and sys.stderr.isatty())
    from lang.imagesize import image_size
    from renderer import memory
    width, height = image_size(scene.settings, args.width, args.height)
    rows = getattr(args, "band_rows", None) or memory.band_rows_for(
        width, height, aa.method == "adaptive")
    from lang.outfiles import write_text
    from renderer.image import HALF_MAX
    half = ext == ".exr" and not args.float
    try:
        if rows is None or rows >= height:
            img = render(scene, **options)
            over = img.count_over(HALF_MAX) if half else 0
            t = time.perf_counter()
            img.save(out, **_save_options(args, ext))
            if args.ids is not None:
                img.save_ids(args.ids)
            info = dict(img.stats)
            written = time.perf_counter() - t
        else:
            info, over, written = _render_streamed(scene, options, rows, out, args, width,
                                                   height, half)
        info["times"] = {"parse": parse_time, **info["times"], "write": written}
        from lang import warm
        info["process"] = "warm server" if warm.SERVING else "own"
        _warn(info, over, HALF_MAX)
        if args.stats_json:
            write_text(args.stats_json, st.to_json(info) + "\n")
    except SceneError as e:
        print(str(e), file=sys.stderr)
        return EXIT_SCENE, None, None
    except MemoryError as e:  # ImageTooLarge (checked first), or an allocation that failed
        print(f"whitted render: {e or 'out of memory'}", file=sys.stderr)
        return EXIT_SCENE, None, None
    except OSError as e:  # each writer names its file; a file written before stays whole
        print(f"whitted render: {e}", file=sys.stderr)
        return EXIT_SCENE, None, None
    if args.stats:
        print(st.format_table(info))
    return EXIT_OK, scene, info


def _render_streamed(scene, options, rows, out, args, width, height, half):
    """Render in bands of `rows` rows, each written to the image (and ids) file as it comes:
    (statistics, values over half float's range, seconds spent writing)."""
    import contextlib
    from renderer.image import HALF_MAX, IDS_FORMAT, file_format, image_stream
    from renderer.render import render_bands
    fmt = file_format(out, **_save_options(args, out.suffix.lower()))
    bands = render_bands(scene, rows, **options)  # (errors in the scene come out here)
    over, written = 0, 0.0
    t = time.perf_counter()
    with contextlib.ExitStack() as files:
        write = files.enter_context(image_stream(out, width, height, fmt))
        write_ids = (files.enter_context(image_stream(args.ids, width, height, IDS_FORMAT))
                     if args.ids is not None else None)
        written += time.perf_counter() - t
        for band in bands:
            over += band.count_over(HALF_MAX) if half else 0
            t = time.perf_counter()
            write(band)
            if write_ids is not None:
                write_ids(band)
            written += time.perf_counter() - t
        t = time.perf_counter()
    return dict(band.stats), over, written + time.perf_counter() - t


def _save_options(args, ext: str) -> dict:
    """The keywords of Image.save (and image.file_format) the options ask for."""
    from renderer.image import INTEGER_FORMATS
    if ext in INTEGER_FORMATS:
        return dict(bits=args.bits or 8, alpha=args.alpha)
    return dict(float32=args.float, alpha=args.alpha)


def _warn(info, over, half_max) -> None:
    if info.get("unresolved_objects"):
        from renderer.pack import RESOLVE_REL
        print(f"warning: {info['unresolved_objects']:,} objects are smaller than "
              f"{RESOLVE_REL:g} of their distance from the origin (the smallest "
              f"{info['unresolved_ratio']:.1e} of it): float64 cannot place their surfaces "
              "that finely, so they may render wrong; move the scene nearer the origin",
              file=sys.stderr)
    if over:
        print(f"warning: {over:,} values exceed half float's largest "
              f"({half_max:g}) and are clamped to it; --float writes 32-bit floats",
              file=sys.stderr)
    for key, what in (("nonfinite_values", "non-finite"), ("clamped_values",
                                                           "beyond float32's range")):
        if info.get(key):
            print(f"warning: {info[key]:,} pixel values were {what} and are clamped",
                  file=sys.stderr)
