"""Render a scene with POV-Ray 3.7: translate (lang.pov), run `povray` headless in a private
temporary folder, read its linear output back, and write it like our own renders.

Anti-aliasing maps onto POV-Ray's command line (docs/pov-semantics.md section 8):
  none      -A
  grid n    -A at n times the size, box-downsampled: exactly a uniform n x n grid of
            samples at sub-pixel centres, our `grid` method
  pov n     +A0.0 +AM1 +R<n> -J: POV-Ray's method 1, (centre + n x n grid)/(n*n + 1) on
            every pixel (a threshold > 0 is inexact: see povray_image)
  adaptive  +A<threshold> +AM2 +R<depth> -J: POV-Ray's method 2
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from lang.errors import Diagnostic, SceneError
from lang.ir import Antialias, Scene
from lang.pov import image_files, translate
from lang.imagesize import image_size

POVRAY = "povray"
INSTALL_HINT = "apt-get install -y povray"
DEFAULT_TIMEOUT_S = 600.0
MAX_AA_DEPTH = 9  # POV-Ray clamps Antialias_Depth (+R) to 1..9
AA_GAMMA = 2.5  # POV-Ray's default Antialias_Gamma, pinned so no povray.ini can change it
ERROR_CONTEXT_LINES = 12  # stderr lines shown when POV-Ray fails without a recognisable error
SCENE_NAME = "scene.pov"

# Headless and deterministic: no display (-D), no pause (-P), no statistics or progress
# streams (-GS -GR), not verbose (-V); quality 9 (all features) pinned against povray.ini.
BASE_OPTIONS = ("-D", "-P", "-GS", "-GR", "-V", "+Q9")
# Linear 16-bit PNG: exact to 1/65535 in [0, 1] but clipped at 1 (docs/pov-semantics.md 7.2).
PNG16_OPTIONS = ("+FN16", "File_Gamma=1.0")
# OpenEXR half float: linear and unclipped, about 3 significant digits.
EXR_OPTIONS = ("+FE",)


class PovrayError(RuntimeError):
    """POV-Ray failed: missing, timed out, rejected the scene, or wrote no image."""


class PovrayNotFoundError(PovrayError):
    pass


class PovrayTimeoutError(PovrayError):
    pass


@dataclass(frozen=True)
class PovrayResult:
    image: object  # renderer.image.Image: linear premultiplied RGB, alpha, object ids -1
    # Every difference from our semantics: the translation's (approximate=True) and the
    # output's (alpha, grid samples clipped before averaging).
    warnings: tuple[Diagnostic, ...]
    pov_text: str  # the scene as POV-Ray read it
    log: str  # POV-Ray's stderr


def antialias_of(aa) -> Antialias:
    """None, an int n (a grid of n x n, 1 or less: none) or an Antialias."""
    if isinstance(aa, Antialias):
        return aa
    n = int(aa)
    return Antialias("grid", samples=n) if n > 1 else Antialias("none")


def aa_plan(aa: Antialias) -> tuple[int, tuple[str, ...]]:
    """(supersampling factor, POV-Ray options) for one of our anti-aliasing methods."""
    if aa.method == "none" or (aa.method == "grid" and aa.samples <= 1):
        return 1, ("-A",)
    if aa.method == "grid":
        return int(aa.samples), ("-A",)
    if aa.method in ("pov", "adaptive"):
        depth = int(aa.samples if aa.method == "pov" else aa.depth)
        if not 1 <= depth <= MAX_AA_DEPTH:
            raise PovrayError(f"POV-Ray anti-aliasing depth must be 1..{MAX_AA_DEPTH}, "
                              f"got {depth}")
        method = 1 if aa.method == "pov" else 2
        threshold = max(0.0, float(aa.threshold))  # 0: every pixel is supersampled
        # INI-style options: "+A0" alone is rejected, and +A<x> cannot take an exponent.
        return 1, ("Antialias=on", f"Sampling_Method={method}",
                   f"Antialias_Threshold={threshold!r}", f"Antialias_Depth={depth}",
                   "Jitter=off", f"Antialias_Gamma={AA_GAMMA!r}")
    raise ValueError(f"unknown anti-aliasing method {aa.method!r}")


def box_downsample(pixels: np.ndarray, n: int) -> np.ndarray:
    """Average n x n blocks: (n*H, n*W, C) -> (H, W, C)."""
    if n == 1:
        return pixels
    h, w = pixels.shape[0] // n, pixels.shape[1] // n
    return pixels.reshape(h, n, w, n, -1).mean(axis=(1, 3), dtype=np.float64)


def find_povray(executable: str = POVRAY) -> str:
    path = shutil.which(executable)
    if path is None:
        raise PovrayNotFoundError(
            f"POV-Ray ({executable!r}) is not installed or not on PATH; install POV-Ray 3.7, "
            f"e.g. `{INSTALL_HINT}` on Debian or Ubuntu")
    return path


def run_povray(pov_text: str, width: int, height: int, options=(), timeout=DEFAULT_TIMEOUT_S,
               files: dict[str, str] | None = None, hdr: bool = False, alpha: bool = False,
               executable: str = POVRAY, size_asked: str | None = None
               ) -> tuple[np.ndarray, str]:
    """Render SDL text; return linear pixels (H, W, 3, or 4 with alpha: premultiplied
    colour, as renderer.image.Image holds it) and POV-Ray's log.

    files: name -> source path, copied next to the scene (POV-Ray's I/O restrictions let it
    read the current folder and the temporary folder only).
    size_asked: the image size as the user asked for it, for messages (a supersampled grid
    renders width x height samples for a smaller image).
    """
    from renderer.image import load_image

    exe = find_povray(executable)
    out_name = "out.exr" if hdr else "out.png"
    with tempfile.TemporaryDirectory(prefix="whitted-povray-") as tmp:
        tmpdir = Path(tmp)
        (tmpdir / SCENE_NAME).write_text(pov_text, encoding="ascii", errors="replace")
        for name, source in (files or {}).items():
            try:
                shutil.copyfile(source, tmpdir / name)
            except OSError as e:
                raise PovrayError(f"cannot copy image {source!r} for POV-Ray: {e}") from None
        command = [exe, f"+I{SCENE_NAME}", f"+O{out_name}", f"+W{width}", f"+H{height}",
                   *BASE_OPTIONS, *(EXR_OPTIONS if hdr else PNG16_OPTIONS),
                   "+UA" if alpha else "-UA", *options]
        # A session of its own, so that every way out (a timeout, Ctrl-C, SIGTERM, an
        # error) can stop POV-Ray and anything it started: it ignores SIGTERM, so SIGKILL.
        proc = subprocess.Popen(command, cwd=tmpdir, stdin=subprocess.DEVNULL,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                start_new_session=True)
        try:
            stdout, stderr = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise PovrayTimeoutError(f"POV-Ray did not finish within {timeout:g} s "
                                     f"({size_asked or f'{width}x{height}'}); raise the "
                                     "timeout (--timeout S)") from None
        finally:
            _stop(proc)
        log = stderr.decode("utf-8", "replace") + stdout.decode("utf-8", "replace")
        out = tmpdir / out_name
        if proc.returncode != 0 or not out.is_file():
            raise PovrayError(f"POV-Ray failed (exit status {proc.returncode}):\n"
                              + povray_errors(log, pov_text))
        pixels, info = load_image(out)
    pixels = pixels.astype(np.float64)
    if pixels.shape[2] == 4 and not info["premultiplied"]:
        pixels[:, :, :3] *= pixels[:, :, 3:4]  # PNG holds straight colour
    return pixels, log


def _stop(proc: subprocess.Popen) -> None:
    """Kill POV-Ray's process group if it still runs, and reap it (so its temporary folder,
    with a render state file that can reach gigabytes, can be removed)."""
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    for stream in (proc.stdout, proc.stderr):
        if stream is not None:
            stream.close()
    proc.wait()


def povray_errors(log: str, pov_text: str = "") -> str:
    """The lines of POV-Ray's log that say what went wrong; a parse error is followed by
    the .pov line it names."""
    source = pov_text.splitlines()
    keep = []
    for line in log.splitlines():
        if "error" in line.lower() or "failed" in line.lower() or line.startswith("File '"):
            keep.append(line)
            where = re.match(r"File '[^']*' line (\d+):", line)
            if where and 1 <= int(where.group(1)) <= len(source):
                keep.append(f"    {where.group(1)} | {source[int(where.group(1)) - 1]}")
    if not keep:
        keep = log.splitlines()[-ERROR_CONTEXT_LINES:]
    return "\n".join("  " + line for line in keep)


def povray_image(scene: Scene, width: int | None = None, height: int | None = None, aa=None,
                 timeout: float = DEFAULT_TIMEOUT_S, approximate: bool = False,
                 alpha: bool = False, hdr: bool = False,
                 executable: str = POVRAY) -> PovrayResult:
    """Render `scene` with POV-Ray; the image as renderer.image.Image, not written anywhere.

    aa: None (the scene's antialias setting), an int n (an n x n grid), or an Antialias.
    hdr: read POV-Ray's OpenEXR output (unclipped, half float) instead of linear 16-bit
    PNG (clipped at 1, exact to 1/65535).
    alpha: POV-Ray's +UA with the background made fully transmitting, so that alpha is
    coverage as in our renders; where that differs, a warning says so.
    Raises SceneError (an untranslatable scene, unless approximate) or PovrayError.
    """
    from renderer.image import Image

    notes = []
    if alpha:
        scene, notes = _transparent_background(scene)
    width, height = image_size(scene.settings, width, height)
    antialias = antialias_of(scene.settings.antialias if aa is None else aa)
    factor, options = aa_plan(antialias)
    from renderer.memory import check_povray
    check_povray(width, height, factor)  # before POV-Ray starts: it would use it all
    if antialias.method == "pov" and antialias.threshold > 0.0:
        # POV-Ray compares a pixel with neighbours it may already have supersampled, and
        # only within its render block (TraceTask::NonAdaptiveSupersamplingM1).
        diagnostic = Diagnostic(antialias.pos, (
            "antialias pov with a threshold: POV-Ray decides which pixels to supersample "
            "from already supersampled neighbours and per 32-pixel block, not from centre "
            "samples; only threshold 0 (every pixel) matches exactly"))
        if not approximate:
            raise SceneError([diagnostic])
        notes.append(diagnostic)
    names = {path: f"image{i}{Path(path).suffix.lower()}"
             for i, path in enumerate(image_files(scene))}
    text, warnings = translate(scene, width * factor, height * factor, approximate,
                               image_path=lambda path: names[path])
    warnings += notes
    if any(light.kind == "area" and light.jitter for light in scene.lights):
        options = (*options, "+WT1")  # area-light jitter is reproducible on one thread only
    pixels, log = run_povray(text, width * factor, height * factor, options, timeout,
                             files={name: path for path, name in names.items()}, hdr=hdr,
                             alpha=alpha, executable=executable,
                             size_asked=f"{width}x{height}" + (
                                 f", {factor}x{factor} samples a pixel" if factor > 1 else ""))
    if factor > 1 and not hdr and np.any(pixels[:, :, :3] >= 1.0):
        warnings.append(Diagnostic(scene.settings.antialias.pos, (
            "grid anti-aliasing: some POV-Ray samples reached 1 and were clipped before "
            "averaging (16-bit PNG); write an .exr to average unclipped samples")))
    a = pixels[:, :, 3:4] if alpha else np.ones(pixels.shape[:2] + (1,))
    rgba = box_downsample(np.dstack([pixels[:, :, :3], a]), factor)
    image = Image(rgba[:, :, :3], rgba[:, :, 3], np.full(rgba.shape[:2], -1, np.int32),
                  stats={"renderer": "povray", "supersampling": factor})
    return PovrayResult(image, tuple(warnings), text, log)


def _transparent_background(scene: Scene) -> tuple[Scene, list[Diagnostic]]:
    """The scene with a fully transmitting background, for +UA (docs/pov-semantics.md 6), and the
    differences that makes: POV-Ray then shows the background through transparent
    surfaces as transparency, and reflections see its colour unattenuated."""
    settings = scene.settings
    notes = []
    if "transparency" in scene.features:
        notes.append(Diagnostic(settings.pos, "alpha: where the background is seen through "
                                "a transparent surface, POV-Ray makes the pixel transparent "
                                "instead of showing the background colour"))
    if settings.background.transmit > 0.0:
        notes.append(Diagnostic(settings.pos, "alpha: reflections see the background colour "
                                "without its transmit factor"))
    background = replace(settings.background, filter=0.0, transmit=1.0)
    return replace(scene, settings=replace(settings, background=background)), notes


def render_with_povray(scene: Scene, out_path=None, width: int | None = None,
                       height: int | None = None, aa=None, timeout: float = DEFAULT_TIMEOUT_S,
                       approximate: bool = False, bits: int | None = None,
                       float32: bool = False, alpha: bool = False, linear: bool = False,
                       hdr: bool = False, executable: str = POVRAY) -> PovrayResult:
    """Render `scene` with POV-Ray and write the image to `out_path` (if given) exactly as
    `whitted render` writes ours (renderer.image.Image.save: bits, float32, alpha, linear).

    HDR output (.exr, .hdr) reads POV-Ray's OpenEXR, so values above 1 survive.
    """
    if hdr is False and out_path is not None and Path(out_path).suffix.lower() in (".exr",
                                                                                   ".hdr"):
        hdr = True
    result = povray_image(scene, width, height, aa, timeout, approximate, alpha, hdr,
                          executable)
    if out_path is not None:
        result.image.save(out_path, bits=bits, float32=float32, alpha=alpha, linear=linear)
    return result
