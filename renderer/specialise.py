"""Kernels specialised per scene: the features a scene uses become compile-time constants.

The package `renderer/kernel/` is the template. For a feature set, a copy of the whole
package with the flag block of its `flags.py` rewritten is written once into the kernel
cache (`$WHITTED_CACHE_DIR`, default `~/.cache/whitted`) and imported from there, so Numba's
`cache=True` keeps its machine code next to it and a second run starts fast. Closures over
jitted functions would never hit Numba's cache; a package per feature set does. The package
name carries a hash of the kernel's source files (every file of the package, found by
listing it, and the renderer modules they import) and Numba's version, so an edit never
reuses a stale kernel. The all-features kernel is the copy with every flag on.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

import numba
import numpy as np

from renderer import pack as P
from renderer import shapes

_HERE = Path(__file__).resolve().parent
_PACKAGE = _HERE / "kernel"
_FLAGS_FILE = "flags.py"  # the package's file whose flag block a copy rewrites
_BLOCK = re.compile(r"# --- FEATURE FLAGS BEGIN.*?# --- FEATURE FLAGS END ---", re.S)
_DISPATCH_FILE = "dispatch.py"  # generated from the shape registry (dispatch_source)
# One flag per primitive kind of the registry, then the flags of the template's block.
SHAPE_FLAGS = tuple(shapes.flag(s) for s in shapes.SHAPES)
FLAGS = SHAPE_FLAGS + tuple(re.findall(
    r"^(F_[A-Z_]+) = True$", _BLOCK.search((_PACKAGE / _FLAGS_FILE).read_text()).group(0),
    re.M))
_loaded: dict[str, object] = {}


def package_files() -> tuple[str, ...]:
    """Every file of the kernel package, by listing it."""
    return tuple(sorted(p.name for p in _PACKAGE.glob("*.py")))


def kernel_sources() -> tuple[str, ...]:
    """The files the kernel's machine code depends on (paths under renderer/): every file of
    the package, and the renderer modules they import (`from renderer.X import ...`, `from
    renderer import X`) followed to a fixed point; never a hand-kept list, so a new module
    of the package or one the kernel reaches goes into the hash by itself."""
    found, todo = set(), [f"kernel/{name}" for name in package_files()]
    while todo:
        name = todo.pop()
        path = _HERE / name
        if name in found or not path.is_file():
            continue
        found.add(name)
        for module, names in _imports(path.read_text()):
            if module.startswith("renderer."):
                sub = module.split(".", 1)[1]
                todo.append(_module_file(sub))
                if (_HERE / sub.replace(".", "/")).is_dir():  # names may be its modules
                    todo.extend(_module_file(f"{sub}.{n}") for n in names)
            elif module == "renderer":
                todo.extend(_module_file(n) for n in names)
    return tuple(sorted(found))


# `from X import a, b` (or a parenthesised list over lines) and `import X, Y`, at a line's
# start: scanned as text, since parsing every source with ast took 0.1 s of each start-up
# (tests/test_specialise.py checks the scan against ast).
_FROM_IMPORT = re.compile(r"^[ \t]*from[ \t]+([\w.]+)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)", re.M)
_PLAIN_IMPORT = re.compile(r"^[ \t]*import[ \t]+([\w., \t]+)", re.M)


def _imports(text: str):
    """(module, imported names) of every absolute import in a source text; relative ones are
    within the package, whose files are all listed anyway."""
    for m in _FROM_IMPORT.finditer(text):
        names = re.sub(r"#[^\n]*", "", m.group(2)).strip("() \t\n")
        yield m.group(1), [n.split()[0] for n in names.replace("\n", " ").split(",")
                            if n.strip()]
    for m in _PLAIN_IMPORT.finditer(text):
        for n in m.group(1).split(","):
            if n.strip():
                yield n.split()[0], []


def _module_file(dotted: str) -> str:
    """renderer-relative path of module `dotted` (a package: its __init__.py)."""
    rel = dotted.replace(".", "/")
    return f"{rel}/__init__.py" if (_HERE / rel).is_dir() else f"{rel}.py"


KERNEL_SOURCES = kernel_sources()  # the module hash covers their text


def cache_dir() -> Path:
    """$WHITTED_CACHE_DIR, else ~/.cache/whitted, else a per-user folder under /tmp."""
    d = Path(os.environ.get("WHITTED_CACHE_DIR") or Path.home() / ".cache" / "whitted")
    try:
        d.mkdir(parents=True, exist_ok=True)
        if not os.access(d, os.W_OK):
            raise PermissionError(d)
    except OSError:
        d = Path(tempfile.gettempdir()) / f"whitted-cache-{os.getuid()}"
        d.mkdir(parents=True, exist_ok=True)
    return d


def flags_for(S: P.Packed) -> dict[str, bool]:
    """The flags a packed scene needs: exact, from the arrays themselves."""
    kinds = set(np.unique(S.prim_i[:, P.I_KIND]).tolist())  # (a million rows: no Python loop)
    m = S.mat_f
    transparent = m[:, P.M_OPAQUE] == 0.0
    lk = set(int(k) for k in S.light_i[:, P.LI_KIND])
    lf = S.light_f
    area = S.light_i[:, P.LI_KIND] == P.L_AREA
    pk = set(np.unique(S.pig_i[:, 0]).tolist())
    f = {flag: code in kinds for code, flag in enumerate(SHAPE_FLAGS)}
    f.update({
        "F_CSG": bool(np.any(S.item_i[:, 0] == P.ITEM_CSG)),
        "F_TRANSFORM": bool(np.any(S.prim_i[:, P.I_HASX])),
        "F_BVH": S.bvh_i.shape[0] > 0,
        "F_INSTANCE": bool(np.any(S.item_i[:, 0] == P.ITEM_INSTANCE)),
        "F_GENERIC": S.unbounded.shape[0] > 0,  # items outside the BVH that are not direct
        "F_SPOT": P.L_SPOT in lk, "F_PARALLEL": P.L_PARALLEL in lk, "F_AREA": P.L_AREA in lk,
        "F_JITTER": bool(np.any(S.light_i[area, P.LI_JITTER])) if area.any() else False,
        "F_LIGHT_FADE": bool(np.any((lf[:, P.LF_FADE_POWER] > 0)
                                    & (np.abs(lf[:, P.LF_FADE_DIST]) > 1e-10))),
        "F_SHADOWLESS": bool(np.any(lf[:, P.LF_SHADOWLESS] != 0)),
        "F_NO_SHADOW": bool(np.any(S.item_i[:, 2] & P.FLAG_NO_SHADOW)),
        "F_EMISSION": bool(np.any(m[:, P.M_EMISSION:P.M_EMISSION + 3] != 0)),
        "F_BRILLIANCE": bool(np.any(m[:, P.M_BRILLIANCE] != 1.0)),
        "F_PHONG": bool(np.any(m[:, P.M_PHONG] > 0)),
        "F_SPECULAR": bool(np.any(m[:, P.M_SPECULAR] > 0)),
        "F_METALLIC": bool(np.any(m[:, P.M_METALLIC] > 0)),
        "F_REFLECTION": bool(np.any(m[:, P.M_REFL_MIN:P.M_REFL_MAX + 3] != 0)),
        "F_FRESNEL": bool(np.any(m[:, P.M_FRESNEL] != 0)),
        "F_TRANSPARENCY": bool(np.any(transparent)),
        "F_REFRACTION": bool(np.any(transparent)) and bool(np.any(S.interior_ior != 1.0)),
        "F_INTERIOR_FADE": bool(S.settings[P.S_ORDERED_SHADOWS]),  # (pack decides it)
        "F_CONSERVE": bool(np.any(transparent & (m[:, P.M_CONSERVE] != 0))),
        "F_CHECKER": P.P_CHECKER in pk, "F_GRADIENT": P.P_GRADIENT in pk,
        "F_IMAGE_MAP": P.P_IMAGE in pk,
    })
    assert set(f) == set(FLAGS), set(FLAGS) ^ set(f)
    return f


def feature_names(flags: dict[str, bool]) -> list[str]:
    return [k[2:].lower() for k in FLAGS if flags[k]]


@functools.lru_cache(maxsize=1)  # the sources do not change under a running process
def _sources_digest() -> str:
    h = hashlib.sha256(numba.__version__.encode())
    for name in KERNEL_SOURCES:
        h.update(name.encode())
        h.update((_HERE / name).read_bytes())
    return h.hexdigest()


KEEP_KERNELS = 32  # generated kernels kept in the cache, most recently used first


def _prune(d: Path) -> None:
    """Drop the least recently used generated kernels (their packages, with Numba's files
    inside, and their ready records)."""
    pkgs = sorted((p for p in d.glob("whitted_kernel_*") if p.is_dir()),
                  key=lambda p: p.stat().st_mtime, reverse=True)
    for old in pkgs[KEEP_KERNELS:]:
        shutil.rmtree(old, ignore_errors=True)  # another process may get there first
        for f in d.glob(old.name + ".*"):
            f.unlink(missing_ok=True)


ALL_FLAGS = {k: True for k in FLAGS}


def _kinds(flags: dict[str, bool]) -> list:
    return [s for s, f in zip(shapes.SHAPES, SHAPE_FLAGS) if flags[f]]


def _block(flags: dict[str, bool], python_calls: bool = False) -> str:
    kinds = tuple(s.NAME for s in _kinds(flags))
    return "# --- FEATURE FLAGS BEGIN (generated) ---\n" f"KINDS = {kinds!r}\n" + "".join(
        f"{k} = {bool(flags[k])}\n" for k in FLAGS if k not in SHAPE_FLAGS) + \
        f"PYTHON_CALLS = {python_calls}\n# --- FEATURE FLAGS END ---"


def dispatch_source(kinds=shapes.SHAPES) -> str:
    """The kernel's dispatch over primitive kinds (renderer/kernel/dispatch.py), for the
    shape modules `kinds` (their codes: positions in the registry): a branch per kind that
    calls its module's hooks. The template's file is this for every kind
    (tests/test_specialise.py checks it; `python -m renderer.regen` rewrites it)."""
    code = {s: k for k, s in enumerate(shapes.SHAPES)}
    names = sorted(s.NAME for s in kinds)
    out = ['"""The dispatch over the primitive kinds compiled in: a branch per kind, calling its',
           "module's hooks in renderer/shapes. Generated by renderer/specialise.py",
           "(dispatch_source) from the shape registry: do not edit; `python -m renderer.regen`",
           'rewrites it."""', "", "from __future__ import annotations", "", "import math", "",
           ]
    out += [f"from renderer.shapes import {n}" for n in names]
    out += ["", "from .flags import internal", "", "INF = math.inf", ""]

    def function(head, doc, branch, default):
        # Inlined into the kernel's primitives routines: as a call, the scenes with
        # transforms and a BVH rendered 15 % slower (finishes, lights), although some
        # rendered faster (primitives by 33 %: to be understood).
        out.extend(["", "@internal(inline='always')", f"def {head}:", f'    """{doc}"""'])
        for s in kinds:
            lines = branch(s)
            if lines:
                out.append(f"    if kind == {code[s]}:  # {s.NAME}")
                out.extend("        " + line for line in lines)
        out.extend([f"    return {default}", ""])

    function("object_hits(pf, kind, i, o, d)", "Every root of the object-space ray with "
             "primitive i: (n, t0, t1, t2, t3).",
             lambda s: [f"return {s.NAME}.hits(pf, i, o, d)"], "0, INF, INF, INF, INF")
    function("object_inside(pf, kind, i, x)", "Is the object-space point x inside "
             "primitive i?", lambda s: [f"return {s.NAME}.inside(pf, i, x)"], "False")
    function("object_normals(pf, kind, i, x)", "(geometric, shading) outward object-space "
             "normals of primitive i at x, not unit.",
             lambda s: [f"return {s.NAME}.normal(pf, i, x), {s.NAME}.shading_normal(pf, i, x)"]
             if hasattr(s, "shading_normal") else
             [f"n = {s.NAME}.normal(pf, i, x)", "return n, n"],
             "(0.0, 0.0, 1.0), (0.0, 0.0, 1.0)")
    function("offset_object(pf, kind, i)", "How far in its object space a hit on primitive i "
             "may be off beyond the rounding of world coordinates (its module's offset_size; "
             "0 for most kinds).",
             lambda s: [f"return {s.NAME}.offset_size(pf, i)"] if hasattr(s, "offset_size")
             else [], "0.0")
    return "\n".join(out).rstrip("\n") + "\n"


def kernel_name(flags: dict[str, bool] | None = None, python_calls: bool = False) -> str:
    """The module name of the kernel for `flags`: a hash of the sources and the flags."""
    block = _block(ALL_FLAGS if flags is None else flags, python_calls)
    return "whitted_kernel_" + hashlib.sha256((_sources_digest() + block).encode()
                                              ).hexdigest()[:20]


def kernel_module(flags: dict[str, bool] | None = None, python_calls: bool = False):
    """The kernel module for `flags` (None: every feature, the all-features kernel). It is
    always the generated copy, never `renderer.kernel` itself: Numba's cache of a static
    module would not notice a change in the constants it imports. With `python_calls`, a
    copy whose internal functions can also be called from Python (for tests; renders never
    use it)."""
    if flags is None:
        flags = ALL_FLAGS
    name = kernel_name(flags, python_calls)
    key = name.rsplit("_", 1)[1]
    if key in _loaded:
        return _loaded[key]
    texts = {f: (_PACKAGE / f).read_text() for f in package_files()}
    texts[_FLAGS_FILE] = _BLOCK.sub(_block(flags, python_calls), texts[_FLAGS_FILE], count=1)
    texts[_DISPATCH_FILE] = dispatch_source(_kinds(flags))
    path = cache_dir() / name
    if not all((path / f).is_file() and (path / f).read_text() == t for f, t in texts.items()):
        _write_package(path, texts)
        _prune(path.parent)
    else:
        os.utime(path)  # most recently used: kept by _prune
    spec = importlib.util.spec_from_file_location(name, path / "__init__.py",
                                                  submodule_search_locations=[str(path)])
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    _loaded[key] = mod
    return mod


def _write_package(path: Path, texts: dict[str, str]) -> None:
    """The package `path` with files `texts`, put in place by renaming a complete copy, so a
    concurrent run never imports a half-written one. A stale copy (an interrupted write, or
    a file removed) is moved aside first; if another run put its copy in place meanwhile,
    theirs is the same and stays."""
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    for f, t in texts.items():
        (tmp / f).write_text(t)
    if path.exists():
        old = path.with_name(f"{path.name}.{os.getpid()}.old")
        try:
            os.replace(path, old)
            shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass
    try:
        os.rename(tmp, path)
    except OSError:  # another run's copy arrived first
        shutil.rmtree(tmp, ignore_errors=True)


# ---------------------------------------------------------------------- serving a kernel
# A kernel compiled once is recorded as ready (`NAME.GROUP.ready`, beside its module) for
# its entry points: "rows" (render_rows: no anti-aliasing, grid, pov) or "adaptive"
# (corner_rows and adaptive_rows). A ready kernel whose flags include all of a scene's
# renders it with the same image bit for bit (every flag only adds code that the scene's
# data never reaches; tests/test_kernel_serving.py checks it), so a scene whose exact kernel
# is not compiled yet need not wait for it.
GROUPS = ("rows", "adaptive")
DEFAULT_COMPILE_S = 15.0  # a compile's cost before any has been measured on this machine


def group_of(method: str) -> str:
    return "adaptive" if method == "adaptive" else "rows"


def _ready_path(name: str, group: str) -> Path:
    return cache_dir() / f"{name}.{group}.ready"


def mark_ready(flags: dict[str, bool] | None, group: str, compile_s: float | None) -> None:
    """Record that the kernel for `flags` is compiled (in Numba's disk cache) for `group`;
    `compile_s`: how long its compile took, when it was compiled now."""
    import json
    flags = ALL_FLAGS if flags is None else flags
    path = _ready_path(kernel_name(flags), group)
    old = {}
    if path.exists():
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            pass
    info = {"flags": [k for k in FLAGS if flags[k]],
            "numba_cache_dir": os.environ.get("NUMBA_CACHE_DIR", ""),
            "compile_s": compile_s if compile_s is not None else old.get("compile_s")}
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    try:
        tmp.write_text(json.dumps(info))
        os.replace(tmp, path)
    except OSError:  # a read-only cache: the kernel is served, only not recorded
        tmp.unlink(missing_ok=True)


def _ready_kernels(group: str):
    """(name, flags, info) of every kernel recorded ready for `group` with today's sources
    and Numba cache folder; stale records (other sources) are dropped."""
    import json
    here = os.environ.get("NUMBA_CACHE_DIR", "")
    for path in cache_dir().glob(f"whitted_kernel_*.{group}.ready"):
        try:
            info = json.loads(path.read_text())
            flags = {k: k in info["flags"] for k in FLAGS}
        except (OSError, ValueError, KeyError, TypeError):
            continue
        name = path.name.split(".", 1)[0]
        if kernel_name(flags) != name or not (cache_dir() / name / "__init__.py").exists():
            path.unlink(missing_ok=True)  # compiled from other sources
            continue
        if info.get("numba_cache_dir", "") == here:
            yield name, flags, info


def is_ready(flags: dict[str, bool], group: str) -> bool:
    name = kernel_name(flags)
    return any(n == name for n, _, _ in _ready_kernels(group))


def ready_superset(flags: dict[str, bool], group: str) -> dict[str, bool] | None:
    """The flags of the smallest ready kernel that has every flag of `flags`, or None."""
    best = None
    for _, have, _ in _ready_kernels(group):
        if all(have[k] or not flags[k] for k in FLAGS):
            extra = sum(have.values())
            if best is None or extra < best[0]:
                best = (extra, have)
    return None if best is None else best[1]


def compile_estimate(group: str) -> float:
    """What compiling a new kernel will cost: the median of the compiles measured here (the
    all-features kernel's excluded), else DEFAULT_COMPILE_S."""
    times = sorted(info["compile_s"] for _, flags, info in _ready_kernels(group)
                   if info.get("compile_s") and not all(flags.values()))
    return times[len(times) // 2] if times else DEFAULT_COMPILE_S


def background_enabled() -> bool:
    return os.environ.get("WHITTED_BACKGROUND_COMPILE", "1") not in ("0", "", "no", "off")


LOCK_STALE_S = 900  # a compile lock older than this was left by a process that died


def compile_in_background(flags: dict[str, bool] | None, group: str) -> bool:
    """Compile the kernel for `flags` in a detached, low-priority process (for the next run),
    unless a background compile is running already: one at a time, so that they never take
    both cores from the renders (a kernel left out is asked for again by its next run).
    Returns whether one was started."""
    import json
    import time
    if not background_enabled():
        return False
    flags = ALL_FLAGS if flags is None else flags
    lock = cache_dir() / "background-compile.lock"
    try:
        if lock.exists() and time.time() - lock.stat().st_mtime > LOCK_STALE_S:
            lock.unlink(missing_ok=True)
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except OSError:
        return False  # being compiled, or an unwritable cache
    os.close(fd)
    _spawn_detached([sys.executable, "-m", "renderer.precompile", group,
                     json.dumps([k for k in FLAGS if flags[k]]), str(lock)])
    return True


def _spawn_detached(argv: list[str]) -> None:
    """Start argv as a daemon: forked twice, so it belongs to init (no zombie, nothing for
    this process to wait for), in a session of its own, at the lowest priority, stdio on
    null."""
    pid = os.fork()
    if pid == 0:  # child: never returns into the caller's code
        try:
            os.setsid()
            if os.fork() == 0:
                _lowest_priority()
                null = os.open(os.devnull, os.O_RDWR)
                for fd in (0, 1, 2):
                    os.dup2(null, fd)
                os.execv(argv[0], argv)
        finally:
            os._exit(0)
    os.waitpid(pid, 0)


def _lowest_priority() -> None:
    """Run this process only on a core nothing else wants (Linux's SCHED_IDLE), so that a
    background compile takes no time from the render that started it: at nice 10 it still
    had about a tenth of a core the render's threads wanted. Elsewhere, nice 19."""
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    except (AttributeError, OSError):
        os.nice(19)


def write_dispatch() -> Path:
    """Rewrite the template's dispatch.py from the registry (`python -m renderer.regen`)."""
    path = _PACKAGE / _DISPATCH_FILE
    path.write_text(dispatch_source())
    return path
