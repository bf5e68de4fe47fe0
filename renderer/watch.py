"""`whitted watch FILE -o OUT [render options]`: one warm process that renders the scene
again whenever it, a file it includes, or an image it maps changes.

How a person edits a scene: save, look. The process keeps its kernels loaded, so a re-render
costs the parse and the render itself; errors are printed and the watch goes on; every image
is written atomically (lang.outfiles), so a viewer never sees half a file. Changes are seen
by polling the files' modification time and size every POLL_S (no watcher library: a few
files, and polling works the same on every filesystem, network mounts included).
"""

from __future__ import annotations

import os
import re
import sys
import time
from pathlib import Path

POLL_S = 0.02  # how often the watched files are looked at
SETTLE_S = 0.02  # after a change, wait this long for an editor's write to finish
_INCLUDE = re.compile(r'^\s*include\s+"([^"\n]+)"', re.M)


def register(subparsers) -> None:
    from renderer.cli import add_render_options
    p = subparsers.add_parser(
        "watch", help="render a scene again whenever it changes",
        description="Render the scene, then again whenever the scene, a file it includes or "
                    "an image it maps changes, until Ctrl-C. Errors are printed and the "
                    "watch goes on; each image is written atomically.")
    add_render_options(p)
    p.set_defaults(func=run, fast_exit=True)


def watched_files(path: Path, scene=None) -> set[Path]:
    """The scene file, every file it includes (followed through the include lines of the
    texts, so that a file that fails to parse is still watched), and its image maps."""
    files: set[Path] = set()
    todo = [path.resolve()]
    while todo:
        p = todo.pop()
        if p in files:
            continue
        files.add(p)
        try:
            text = p.read_text(encoding="utf-8", errors="replace")
        except OSError:
            continue  # missing now: watched, so that its creation is seen
        todo.extend((p.parent / m.group(1)).resolve() for m in _INCLUDE.finditer(text))
    if scene is not None:
        from lang.pov import image_files
        files.update(Path(f).resolve() for f in image_files(scene))
    return files


def _state(files: set[Path]) -> dict[Path, tuple]:
    out = {}
    for f in files:
        try:
            st = os.stat(f)
            out[f] = (st.st_mtime_ns, st.st_size)
        except OSError:
            out[f] = None
    return out


def run(args) -> int:
    from renderer.cli import validate_render_args
    problem = validate_render_args(args)
    if problem:
        print(f"whitted watch: error: {problem}", file=sys.stderr)
        return 2
    path = Path(args.file)
    print(f"watching {path} (Ctrl-C to stop)", file=sys.stderr, flush=True)
    files: set[Path] = set()
    t = None
    while True:
        # The state is taken before the render reads the files: a save made while it runs
        # (or between its write and the next poll) differs from it and renders again.
        before = _state(files | watched_files(path))
        scene = _render(args, t)
        files = watched_files(path, scene)
        seen = {f: before[f] if f in before else _state({f})[f] for f in files}
        while _state(files) == seen:
            time.sleep(POLL_S)
        time.sleep(SETTLE_S)
        t = time.perf_counter()


def _render(args, t0: float | None = None):
    """One render; prints one line (or the error) and returns the scene (None on error)."""
    from renderer.cli import render_once
    t0 = time.perf_counter() if t0 is None else t0
    code, scene, info = render_once(args, quiet=True, freeze=False)
    if code == 0:
        times = info["times"]
        parts = ", ".join(f"{k} {times[k]:.3f}" for k in ("parse", "compile", "render", "write")
                          if k in times)
        print(f"{time.strftime('%H:%M:%S')} wrote {args.output} in "
              f"{time.perf_counter() - t0:.3f} s ({parts})", file=sys.stderr, flush=True)
    return scene
