"""Rendered images: the `Image` result type, atomic writing, and loading as linear light.

Conventions
-----------
* Pixel values are **linear** light, rows top to bottom (row 0 is the top of the picture,
  as POV-Ray and image files store it).
* `Image.rgb` is **premultiplied** by `Image.alpha` (what averaging samples over a
  transparent-black background gives, and what POV-Ray holds internally).
* 8- and 16-bit PNG are sRGB-encoded exactly as POV-Ray 3.7 encodes them:
  ``floor(clip(srgb(x), 0, 1) * (2**bits - 1) + 0.5)``, no dithering
  (`docs/pov-semantics.md` section 7.2). Linear 16-bit PNG matches ``+FN16 File_Gamma=1.0``.
* OpenEXR is linear and unclipped (half float by default, like ``+FE``).

OpenImageIO objects (ImageBuf, ImageSpec, ImageInput) are created inside functions only:
one left alive in a module global makes the wheel print ``nanobind: leaked ...`` at exit.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import os
import tempfile
from pathlib import Path
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from lang.outfiles import OutputError, atomic_output, check_png, output_problem
from renderer.config import jit

# Integer formats: extension -> (name, bit depths, alpha channel). All sRGB-encoded as PNG.
INTEGER_FORMATS = {".png": ("PNG", (8, 16), True), ".tif": ("TIFF", (8, 16), True),
                   ".tiff": ("TIFF", (8, 16), True), ".ppm": ("PPM", (8, 16), False),
                   ".jpg": ("JPEG", (8,), False), ".jpeg": ("JPEG", (8,), False)}
SUPPORTED_EXTENSIONS = (*INTEGER_FORMATS, ".exr", ".hdr")
JPEG_QUALITY = 95


def option_problem(path: str | os.PathLike, bits: int | None, float32: bool,
                   alpha: bool) -> str | None:
    """Why the output options do not fit the format `path`'s extension picks, or None: the
    usage check of `whitted render` and `whitted povray`."""
    ext = Path(path).suffix.lower()
    if ext not in SUPPORTED_EXTENSIONS:
        return (f"cannot write {Path(path).name!r}: the output must end in "
                f"{', '.join(SUPPORTED_EXTENSIONS)}")
    integer = INTEGER_FORMATS.get(ext)
    if float32 and ext != ".exr":
        return "--float applies to .exr output only"
    if bits is not None and (integer is None or bits not in integer[1]):
        return f"--bits {bits} does not apply to {ext} output"
    if alpha and not (integer[2] if integer else ext == ".exr"):
        return f"{ext} output has no alpha channel; write .png, .tif or .exr"
    return None
HALF_MAX = 65504.0  # the largest finite half float: larger values would be written as inf
PNG_FILTER_SUB = 16  # libpng's PNG_FILTER_SUB, as OpenImageIO's "png:filter" takes it

# sRGB transfer function constants (IEC 61966-2-1), as POV-Ray's SRGBGammaCurve uses them.
SRGB_ENCODE_KNEE = 0.0031308  # linear value below which the curve is a straight line
SRGB_DECODE_KNEE = 0.04045  # the same knee on the encoded side (12.92 * 0.0031308)
SRGB_LINEAR_SLOPE = 12.92
SRGB_GAMMA = 2.4
SRGB_OFFSET = 0.055


class ImageReadError(OSError):
    """An image file could not be read (missing, unreadable, or not an image)."""


class ImageWriteError(OutputError):
    """An image file could not be written; no partial file is left behind."""


# ---------------------------------------------------------------------------------------
# Transfer functions
# ---------------------------------------------------------------------------------------


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """Linear -> sRGB-encoded values (float64; not clipped, negatives map linearly)."""
    x = np.asarray(linear, dtype=np.float64)
    # The power branch is evaluated on a clipped copy so negatives never reach x**(1/2.4).
    power = (1.0 + SRGB_OFFSET) * np.maximum(x, SRGB_ENCODE_KNEE) ** (1.0 / SRGB_GAMMA)
    return np.where(x <= SRGB_ENCODE_KNEE, SRGB_LINEAR_SLOPE * x, power - SRGB_OFFSET)


def srgb_decode(encoded: np.ndarray) -> np.ndarray:
    """sRGB-encoded -> linear values (float64); the exact inverse of `srgb_encode`."""
    v = np.asarray(encoded, dtype=np.float64)
    power = ((np.maximum(v, SRGB_DECODE_KNEE) + SRGB_OFFSET) / (1.0 + SRGB_OFFSET)) ** SRGB_GAMMA
    return np.where(v <= SRGB_DECODE_KNEE, v / SRGB_LINEAR_SLOPE, power)


def quantize(values: np.ndarray, bits: int) -> np.ndarray:
    """POV-Ray's integer encoding: ``floor(clip(v, 0, 1) * (2**bits - 1) + 0.5)``.

    `values` are already encoded (sRGB or linear). NaN becomes 0: a NaN pixel is a renderer
    bug and must not turn into an arbitrary integer.
    """
    top = (1 << bits) - 1
    v = np.nan_to_num(np.asarray(values, dtype=np.float64), nan=0.0, posinf=1.0, neginf=0.0)
    q = np.floor(np.clip(v, 0.0, 1.0) * top + 0.5)
    return q.astype(np.uint8 if bits == 8 else np.uint16)


_LUT_SHIFT = 15  # 8-bit codes: float32 patterns >> 15 (8 mantissa bits) make the buckets


@functools.lru_cache(maxsize=1)
def _srgb8_table() -> tuple[np.ndarray, np.ndarray]:
    """For 8-bit sRGB codes: per bucket of float32 bit patterns in [0, 1], the code at the
    bucket's start and the one threshold inside it (the smallest x whose code is one more),
    found by bisection over float32 patterns with the float64 formula itself, so
    `encode_srgb8` gives quantize(srgb_encode(x), 8) bit for bit."""
    top = 255
    k = np.arange(1, top + 1, dtype=np.float64)
    lo = np.zeros(top, np.int64)                                  # code(lo) < k
    hi = np.full(top, np.float32(1.0).view(np.int32), np.int64)  # code(hi) >= k
    while np.any(hi - lo > 1):
        mid = (lo + hi) // 2
        x = mid.astype(np.int32).view(np.float32).astype(np.float64)
        ok = np.floor(np.clip(srgb_encode(x), 0.0, 1.0) * top + 0.5) >= k
        hi, lo = np.where(ok, mid, hi), np.where(ok, lo, mid)
    thresholds = hi.astype(np.int32).view(np.float32)            # ascending
    n = (int(np.float32(1.0).view(np.int32)) >> _LUT_SHIFT) + 1
    start = (np.arange(n, dtype=np.int64) << _LUT_SHIFT).astype(np.int32).view(np.float32)
    base = np.searchsorted(thresholds, start, side="right")
    last = (((np.arange(n, dtype=np.int64) + 1) << _LUT_SHIFT) - 1).astype(np.int32)
    assert np.all(np.searchsorted(thresholds, last.view(np.float32), side="right") - base
                  <= 1), "a bucket holds two thresholds"
    nxt = np.append(thresholds, np.float32(np.inf))[base]
    return base.astype(np.uint8), nxt


def encode_srgb8(linear: np.ndarray) -> np.ndarray:
    """quantize(srgb_encode(x), 8) for float32 x, bit for bit, from a table indexed by the
    float32 bit pattern (see `_srgb8_table`): several times faster than the power curve,
    and in one pass (a 1080p image in ~18 ms; numpy's eight passes took 0.1-0.25 s)."""
    base, nxt = _srgb8_table()
    x = np.ascontiguousarray(linear, dtype=np.float32).reshape(-1)
    out = np.empty(x.shape, np.uint8)
    _encode_by_table(x, x.view(np.int32), base, nxt, out)
    return out.reshape(np.shape(linear))


@jit
def _encode_by_table(x, bits, base, nxt, out):
    """`encode_srgb8` over flat x; `bits` is x's memory read as int32."""
    for k in range(x.shape[0]):
        v = x[k]
        if v >= 1.0:
            out[k] = 255
        elif v > 0.0:
            b = bits[k] >> _LUT_SHIFT
            out[k] = base[b] + (1 if v >= nxt[b] else 0)
        else:  # zero (either sign), negative or NaN: as quantize, 0
            out[k] = 0


# ---------------------------------------------------------------------------------------
# Image
# ---------------------------------------------------------------------------------------


class Image:
    """A rendered image: linear premultiplied RGB, coverage alpha, and object ids.

    rgb: float32 (H, W, 3), linear light, premultiplied by alpha.
    alpha: float32 (H, W), 1 where the pixel is covered by geometry.
    object_ids: int32 (H, W), the id of the object seen through the pixel centre, -1 for
        background. `renderer.compare` masks silhouettes with it.
    stats: optional render statistics (rays traced, timings, ...).
    """

    def __init__(self, rgb: np.ndarray, alpha: np.ndarray, object_ids: np.ndarray,
                 stats: dict[str, Any] | None = None):
        rgb = np.ascontiguousarray(rgb, dtype=np.float32)
        alpha = np.ascontiguousarray(alpha, dtype=np.float32)
        object_ids = np.ascontiguousarray(object_ids, dtype=np.int32)
        if rgb.ndim != 3 or rgb.shape[2] != 3:
            raise ValueError(f"rgb must have shape (H, W, 3), got {rgb.shape}")
        if alpha.shape != rgb.shape[:2]:
            raise ValueError(f"alpha must have shape {rgb.shape[:2]}, got {alpha.shape}")
        if object_ids.shape != rgb.shape[:2]:
            raise ValueError(
                f"object_ids must have shape {rgb.shape[:2]}, got {object_ids.shape}")
        self.rgb = rgb
        self.alpha = alpha
        self.object_ids = object_ids
        self.stats = dict(stats) if stats else {}

    @property
    def width(self) -> int:
        return self.rgb.shape[1]

    @property
    def height(self) -> int:
        return self.rgb.shape[0]

    def __repr__(self) -> str:
        return f"Image({self.width}x{self.height})"

    def save(self, path: str | os.PathLike, bits: int | None = None, float32: bool = False,
             alpha: bool = False, linear: bool = False) -> Path:
        """Write the image; the extension picks the format. Returns the path written.

        ``.png``: sRGB-encoded, 8-bit (default) or ``bits=16``; ``linear=True`` writes linear
            16-bit PNG instead (what ``+FN16 File_Gamma=1.0`` writes). With ``alpha=True``
            the PNG holds **straight** (un-premultiplied) colour plus alpha, as PNG requires.
        ``.tif``/``.tiff``: as PNG (8- or 16-bit sRGB, straight alpha). ``.ppm``: binary
            PPM, 8- or 16-bit sRGB, no alpha. ``.jpg``/``.jpeg``: 8-bit sRGB, quality 95,
            no alpha.
        ``.exr``: linear, unclipped, half float (``float32=True`` for 32-bit float). With
            ``alpha=True`` the EXR holds **premultiplied** RGBA, as OpenEXR requires.
        ``.hdr``: Radiance RGBE, linear, unclipped, no alpha.

        Without ``alpha`` the colour is written as is, i.e. composited over black.
        Writing is atomic: a complete file replaces `path`, or nothing changes.
        """
        path = Path(path)
        fmt = file_format(path, bits, float32, alpha, linear)
        _write_atomic(path, fmt.pixels(self), fmt.pixel_type, fmt.colorspace, fmt.channels)
        return path

    def count_over(self, limit: float) -> int:
        """How many colour values exceed `limit` in magnitude (HALF_MAX: what a half-float
        EXR cannot hold, so `save` clamps them; callers warn)."""
        return int(np.count_nonzero(np.abs(self.rgb) > limit))

    def save_ids(self, path: str | os.PathLike) -> Path:
        """Write `object_ids` as a one-channel 32-bit float EXR (exact up to 2**24 ids).

        This is the ``--ids`` input of ``whitted compare``.
        """
        path = Path(path)
        if path.suffix.lower() != ".exr":
            raise ValueError(f"object ids are written as .exr only, got {path.name!r}")
        _write_atomic(path, IDS_FORMAT.pixels(self), "float", "", ("id",))
        return path

    def _png_pixels(self, bits: int, alpha: bool, linear: bool):
        if alpha:
            rgb = self.rgb.astype(np.float64)
            a = self.alpha.astype(np.float64)[:, :, None]
            # Un-premultiply for PNG; uncovered pixels have no colour to recover.
            rgb = np.divide(rgb, a, out=np.zeros_like(rgb), where=a > 0.0)
            q = quantize(rgb if linear else srgb_encode(rgb), bits)
        else:
            q = (encode_srgb8(self.rgb) if bits == 8 and not linear else
                 quantize(self.rgb if linear else srgb_encode(self.rgb), bits))
        if alpha:
            # Alpha is coverage, never gamma-encoded.
            q = np.dstack([q, quantize(self.alpha, bits)])
            return q, ("R", "G", "B", "A")
        return q, ("R", "G", "B")

    def _repr_png_(self) -> bytes:
        """8-bit sRGB PNG bytes, for Jupyter."""
        with tempfile.TemporaryDirectory(prefix="whitted-png-") as tmp:
            path = Path(tmp) / "image.png"
            self.save(path)
            return path.read_bytes()


@dataclasses.dataclass(frozen=True)
class FileFormat:
    """How an Image becomes a file's pixels: `pixels(img)` (H, W, C) of `pixel_type`
    ("uint8", "uint16", "half", "float"), tagged `colorspace`, with `channels`."""

    pixel_type: str
    colorspace: str
    channels: tuple[str, ...]
    pixels: Callable[[Image], np.ndarray]


def file_format(path: Path, bits: int | None = None, float32: bool = False,
                alpha: bool = False, linear: bool = False) -> FileFormat:
    """The format `Image.save` writes `path` in (its extension picks it; see `save`)."""
    ext = path.suffix.lower()
    if ext in INTEGER_FORMATS:
        name, depths, with_alpha = INTEGER_FORMATS[ext]
        if float32:
            raise ValueError(f"float32=True applies to .exr only; {name} is integer")
        if bits is None:
            bits = 16 if linear else 8
        if bits not in depths:
            raise ValueError(f"{name} bits must be {' or '.join(map(str, depths))}, "
                             f"got {bits}")
        if linear and (bits != 16 or ext != ".png"):
            # 8-bit linear bands visibly in the darks; POV-Ray comparisons use 16.
            raise ValueError("linear output is 16-bit PNG only (pass bits=16 or omit bits)")
        if alpha and not with_alpha:
            raise ValueError(f"{name} has no alpha channel; write .png, .tif or .exr")
        channels = ("R", "G", "B", "A") if alpha else ("R", "G", "B")
        return FileFormat("uint8" if bits == 8 else "uint16",
                          "lin_rec709" if linear else "sRGB", channels,
                          lambda img: img._png_pixels(bits, alpha, linear)[0])
    if ext in (".exr", ".hdr"):
        if bits is not None or linear:
            raise ValueError(f"bits/linear apply to integer formats only; {ext} is "
                             "always linear float")
        if ext == ".hdr" and (alpha or float32):
            raise ValueError("Radiance .hdr is RGBE: no alpha, no float32 option")
        half = ext == ".exr" and not float32

        def pixels(img):
            rgb = img.rgb
            if half and img.count_over(HALF_MAX):
                rgb = np.clip(rgb, -HALF_MAX, HALF_MAX)  # half float would store inf
            return np.dstack([rgb, img.alpha]) if alpha else rgb

        return FileFormat("half" if half else "float", "lin_rec709",
                          ("R", "G", "B", "A") if alpha else ("R", "G", "B"), pixels)
    raise ValueError(
        f"cannot write {path.name!r}: unsupported extension {ext or '(none)'!r}; "
        f"supported: {', '.join(SUPPORTED_EXTENSIONS)}")


# `Image.save_ids`: the object ids as one float32 channel (exact up to 2**24 ids).
IDS_FORMAT = FileFormat("float", "", ("id",),
                        lambda img: img.object_ids.astype(np.float32)[:, :, None])


# ---------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------


def save_display_png(path: str | os.PathLike, display_rgb: np.ndarray) -> Path:
    """Write display values (H, W, 3) in [0, 1], already encoded (a heat map, a chart),
    as an 8-bit sRGB-tagged PNG, atomically. No transfer function is applied."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise ValueError(f"display images are written as .png, got {path.name!r}")
    rgb = np.asarray(display_rgb, dtype=np.float64)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"display_rgb must have shape (H, W, 3), got {rgb.shape}")
    _write_atomic(path, quantize(rgb, 8), "uint8", "sRGB", ("R", "G", "B"))
    return path



def _write_atomic(path: Path, pixels: np.ndarray, pixel_type: str, colorspace: str,
                  channels: tuple[str, ...]) -> None:
    """Write `pixels` (H, W, C) to a temporary file next to `path`, check it, then rename it
    over (`lang.outfiles.atomic_output`): a full disk or an interruption leaves `path` as
    it was. libpng reports no failed write through OpenImageIO, so PNGs are checked chunk by
    chunk; OpenEXR's writer reports its own errors."""
    problem = output_problem(path, "image")
    if problem:
        raise ImageWriteError(problem)
    if path.suffix.lower() in (".jpg", ".jpeg"):
        _check_room_for_jpeg(path, pixels.shape[1], pixels.shape[0])
    check = check_png if path.suffix.lower() == ".png" else _check_readable
    try:
        with atomic_output(path, check) as tmp:
            _write_file(tmp, pixels, pixel_type, colorspace, channels, path)
    except ImageWriteError:
        raise
    except OutputError as e:
        raise ImageWriteError(str(e)) from None


# libjpeg ends the whole process on a failed write ("Output file write error --- out of disk
# space?"), before any clean-up can run, so a JPEG is written only where its worst case
# fits: the raw pixels plus headers (quality 95 never comes near that).
JPEG_WORST_CASE_OVERHEAD = 1 << 16


def _check_room_for_jpeg(path: Path, width: int, height: int) -> None:
    import resource
    need = width * height * 3 + JPEG_WORST_CASE_OVERHEAD
    st = os.statvfs(path.parent)
    room = st.f_bavail * st.f_frsize
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if limit != resource.RLIM_INFINITY:
        room = min(room, limit)
    if room < need:
        raise ImageWriteError(f"cannot write image {str(path)!r}: a JPEG of this size needs "
                              f"up to {need:,} bytes and only {room:,} can be written there")


CHECK_ROWS = 256  # rows read back at a time by _check_readable


def _check_readable(path: Path) -> None:
    """Read the file just written back, every row, a few at a time (memory stays bounded
    for any size): not every OpenImageIO writer reports a failed write (libpng does not;
    PNG has its own, cheaper check)."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise OutputError(f"the file written is unreadable ({_one_line(oiio.geterror())})")
    try:
        spec = inp.spec()
        for y in range(spec.y, spec.y + spec.height, CHECK_ROWS):
            rows = inp.read_scanlines(0, 0, y, min(spec.y + spec.height, y + CHECK_ROWS), 0,
                                      0, spec.nchannels, oiio.UNKNOWN)
            if rows is None:
                raise OutputError(f"the file written is incomplete or unreadable "
                                  f"({_one_line(inp.geterror())})")
    finally:
        inp.close()


def _write_file(path: Path, pixels: np.ndarray, pixel_type: str, colorspace: str,
                channels: tuple[str, ...], target: Path | None = None) -> None:
    """Write one image file with OpenImageIO (not atomic; `_write_atomic` wraps it).

    target: the file the user asked for, named in errors instead of the temporary path.
    """
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(np.ascontiguousarray(pixels))
    spec = buf.specmod()
    _describe(spec, path, pixel_type, colorspace, channels)
    if not buf.write(str(path), _OIIO_TYPES(oiio)[pixel_type]):
        message = _one_line(buf.geterror() or oiio.geterror()) or "unknown OpenImageIO error"
        message = message.replace(str(path), str(target or path))
        raise ImageWriteError(f"cannot write image {str(target or path)!r}: {message}")


def _OIIO_TYPES(oiio) -> dict:
    return {"uint8": oiio.UINT8, "uint16": oiio.UINT16, "half": oiio.HALF, "float": oiio.FLOAT}


def _describe(spec, path: Path, pixel_type: str, colorspace: str,
              channels: tuple[str, ...]) -> None:
    """The channel names, alpha, colour space and format options of a file we write."""
    spec.channelnames = channels
    spec.alpha_channel = channels.index("A") if "A" in channels else -1
    if pixel_type in ("uint8", "uint16") and "A" in channels:
        # Our PNG pixels are straight already; without this OpenImageIO divides by alpha.
        spec.attribute("oiio:UnassociatedAlpha", 1)
    if colorspace:
        spec.attribute("oiio:ColorSpace", colorspace)
    if colorspace == "lin_rec709":
        # PNG's gAMA chunk: 1.0 marks linear data, as POV-Ray's File_Gamma=1.0 writes.
        spec.attribute("oiio:Gamma", 1.0)
    if path.suffix.lower() in (".jpg", ".jpeg"):
        spec.attribute("Compression", f"jpeg:{JPEG_QUALITY}")
        spec.attribute("jpeg:subsampling", "4:4:4")  # renders have sharp colour edges
    if path.suffix.lower() == ".png":
        # libpng's default tries all five row filters on every row and keeps the best; the
        # Sub filter alone writes a 1080p render 25-45 % faster, and the file comes out 6 %
        # smaller to 10 % larger on our examples (rendered images are smooth along rows).
        spec.attribute("png:filter", PNG_FILTER_SUB)


@contextlib.contextmanager
def image_stream(path: str | os.PathLike, width: int, height: int, fmt: FileFormat
                 ) -> Iterator[Callable[[Image], None]]:
    """Write `path` band by band: the block gets `write(band)`, to call with Images of
    consecutive rows, top to bottom, `height` rows in all. The file is what `Image.save`
    (or `save_ids`, with IDS_FORMAT) of the whole image would hold, written as atomically
    and checked as well: a failure or an interruption leaves `path` as it was."""
    import OpenImageIO as oiio

    path = Path(path)
    problem = output_problem(path, "image")
    if problem:
        raise ImageWriteError(problem)
    if path.suffix.lower() in (".jpg", ".jpeg"):
        _check_room_for_jpeg(path, width, height)
    check = check_png if path.suffix.lower() == ".png" else _check_readable
    try:
        with atomic_output(path, check) as tmp:
            out = oiio.ImageOutput.create(str(path))  # (by the name asked for: its format)
            if out is None:
                raise ImageWriteError(f"cannot write image {str(path)!r}: "
                                      f"{_one_line(oiio.geterror())}")
            spec = oiio.ImageSpec(width, height, len(fmt.channels),
                                  _OIIO_TYPES(oiio)[fmt.pixel_type])
            _describe(spec, path, fmt.pixel_type, fmt.colorspace, fmt.channels)
            done = [0]

            def fail():
                message = _one_line(out.geterror() or oiio.geterror()) or "unknown error"
                raise ImageWriteError(f"cannot write image {str(path)!r}: "
                                      f"{message.replace(str(tmp), str(path))}")

            def write(band: Image) -> None:
                y = done[0]
                if y + band.height > height or band.width != width:
                    raise ValueError(f"a band of {band.width}x{band.height} at row {y} does "
                                     f"not fit a {width}x{height} image")
                pixels = np.ascontiguousarray(fmt.pixels(band))
                if not out.write_scanlines(y, y + band.height, 0, pixels):
                    fail()
                done[0] = y + band.height

            if not out.open(str(tmp), spec):
                fail()
            try:
                yield write
            finally:
                closed = out.close()
            if not closed:
                fail()
            if done[0] != height:
                raise ImageWriteError(f"cannot write image {str(path)!r}: only {done[0]} of "
                                      f"{height} rows were given")
    except ImageWriteError:
        raise
    except OutputError as e:
        raise ImageWriteError(str(e)) from None


def _one_line(message: str) -> str:
    # OpenImageIO stacks several lines per error; one line reads better in a CLI message.
    return "; ".join(line.strip() for line in message.splitlines() if line.strip())


# ---------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------


# image_map pictures: larger ones are refused from the file's header, before decoding. An
# 8-bit picture is kept as it is stored (4 bytes a texel, RGBA) and decoded by table as it is
# sampled; other pictures are kept as float32 RGBA (16 bytes), decoded whole. Measured with
# an 8192 x 8192 8-bit PNG (the limit), whole `whitted render`: peak 0.67 GB and 2.1 s; when
# every picture was decoded to float32 it was 8.2 GB and 10.5 s. A 30000 x 30000 PNG of
# 876 kB used to take 23 GB before it was killed.
MAX_TEXTURE_TEXELS = 1 << 26

# How a texture's stored values become linear light (pack's tex_info column 3, patterns.texel).
TEX_FLOAT = 0    # float32 RGBA, linear already
TEX_SRGB8 = 1    # uint8 RGBA, colour sRGB-encoded (TEXEL_TABLES row 0), alpha linear (row 1)
TEX_LINEAR8 = 2  # uint8 RGBA, all linear (row 1)


@functools.lru_cache(maxsize=None)
def texel_tables() -> np.ndarray:
    """(2, 256) float32: what the float path gives for each 8-bit value, sRGB-decoded (row 0)
    and as is (row 1): OpenImageIO's own uint8 -> float conversion, then `srgb_decode`, so
    that a texture sampled through the table is bit for bit the one decoded whole."""
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(oiio.ImageSpec(256, 1, 1, oiio.UINT8))
    buf.set_pixels(oiio.ROI(0, 256, 0, 1, 0, 1, 0, 1), np.arange(256, dtype=np.uint8))
    linear = np.asarray(buf.get_pixels(oiio.FLOAT), np.float32).reshape(256)
    del buf
    tables = np.stack([srgb_decode(linear).astype(np.float32), linear])
    tables.setflags(write=False)
    return tables


def load_image(path: str | os.PathLike, max_pixels: int | None = None,
               keep_8bit: bool = False) -> tuple[np.ndarray, dict[str, Any]]:
    """Load any OpenImageIO-readable image as linear float32 (H, W, C).

    Colour channels are decoded from sRGB only when OpenImageIO tags the file so
    (``oiio:ColorSpace`` starting with ``srgb``, as 8/16-bit PNG with an sRGB chunk or no
    colour chunk at all are tagged); an alpha channel is never decoded. Any other file is
    returned as stored: EXR and linear PNG are linear already. Alpha stays as stored:
    straight for PNG, premultiplied for EXR (``info["premultiplied"]`` says which).

    info: ``colorspace`` (OpenImageIO's tag), ``decoded_srgb``, ``channels`` (names),
    ``alpha_channel`` (index or -1), ``premultiplied``, ``format`` (stored pixel type),
    ``width``, ``height``.
    keep_8bit: an 8-bit file comes back as stored (uint8, nothing decoded; ``decoded_srgb``
    then says whether its colour channels are sRGB-encoded).
    Raises ImageReadError when the file cannot be read.
    """
    import OpenImageIO as oiio

    name = str(path)
    if not os.path.isfile(name):
        raise ImageReadError(f"cannot read image {name!r}: no such file")
    config = oiio.ImageSpec()
    # Keep PNG alpha straight: OpenImageIO would premultiply it in encoded (sRGB) space.
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(name, config)
    if inp is None:
        reason = _one_line(oiio.geterror()) or "unknown format"
        raise ImageReadError(f"cannot read image {name!r}: {reason}")
    try:
        spec = inp.spec()
        width, height, nchannels = spec.width, spec.height, spec.nchannels
        if max_pixels is not None and width * height > max_pixels:
            raise ImageReadError(
                f"image {name!r} is {width}x{height} ({width * height:,} pixels); the limit "
                f"is {max_pixels:,} pixels (8192x8192)")
        as_stored = keep_8bit and spec.format == oiio.UINT8
        pixels = inp.read_image(0, 0, 0, nchannels, oiio.UINT8 if as_stored else oiio.FLOAT)
        if pixels is None:
            raise ImageReadError(f"cannot read image {name!r}: {_one_line(inp.geterror())}")
        colorspace = spec.get_string_attribute("oiio:ColorSpace")
        info = {
            "colorspace": colorspace,
            "channels": tuple(spec.channelnames),
            "alpha_channel": int(spec.alpha_channel),
            "premultiplied": (spec.alpha_channel >= 0
                              and not spec.get_int_attribute("oiio:UnassociatedAlpha", 0)),
            "format": str(spec.format),
            "width": width,
            "height": height,
        }
    finally:
        inp.close()
    pixels = np.asarray(pixels, dtype=np.uint8 if as_stored else np.float32).reshape(
        height, width, nchannels)
    # Netpbm files carry no colour tag (OpenImageIO calls them Rec709); ours, like
    # POV-Ray's, hold sRGB-encoded values.
    decode = (colorspace.lower().startswith("srgb")
              or Path(name).suffix.lower() in (".ppm", ".pgm", ".pnm"))
    if decode and not as_stored:
        colour = [c for c in range(nchannels) if c != info["alpha_channel"]]
        pixels = pixels.copy()
        pixels[:, :, colour] = srgb_decode(pixels[:, :, colour]).astype(np.float32)
    info["decoded_srgb"] = decode
    return pixels, info


def read_texture(path: str | os.PathLike) -> tuple[np.ndarray, int]:
    """An image_map picture as (H, W, 4) RGBA, rows top to bottom, in its own form: uint8 as
    stored where the file is 8-bit (encoding TEX_SRGB8 or TEX_LINEAR8), else linear float32
    (TEX_FLOAT). Grey images are replicated to RGB; alpha is opaque where the file has
    none, as stored otherwise (straight for PNG). Pictures over MAX_TEXTURE_TEXELS are
    refused from the header."""
    pixels, info = load_image(path, max_pixels=MAX_TEXTURE_TEXELS, keep_8bit=True)
    height, width, nchannels = pixels.shape
    alpha_index = info["alpha_channel"]
    if alpha_index < 0 and nchannels in (2, 4):
        alpha_index = nchannels - 1  # grey+alpha / RGBA files missing the tag
    colour = [c for c in range(nchannels) if c != alpha_index]
    if len(colour) in (0, 2):
        raise ImageReadError(
            f"cannot use {str(path)!r} as a texture: {nchannels} channels "
            f"{info['channels']} are neither grey nor RGB")
    out = np.empty((height, width, 4), pixels.dtype)
    for c in range(3):  # channel by channel: no full-size temporaries
        out[:, :, c] = pixels[:, :, colour[0] if len(colour) == 1 else colour[c]]
    if alpha_index >= 0:
        out[:, :, 3] = pixels[:, :, alpha_index]
    else:
        out[:, :, 3] = 255 if pixels.dtype == np.uint8 else 1.0
    if pixels.dtype != np.uint8:
        return out, TEX_FLOAT
    return out, TEX_SRGB8 if info["decoded_srgb"] else TEX_LINEAR8


def texture_linear(texels: np.ndarray, encoding: int) -> np.ndarray:
    """`read_texture`'s texels as linear float32 RGBA (what the renderer samples)."""
    if encoding == TEX_FLOAT:
        return texels
    tables = texel_tables()
    out = tables[1][texels]
    if encoding == TEX_SRGB8:
        out[:, :, :3] = tables[0][texels[:, :, :3]]
    return out


def load_texture(path: str | os.PathLike) -> np.ndarray:
    """An image_map picture as linear float32 (H, W, 4) RGBA, rows top to bottom (see
    `read_texture`, which keeps 8-bit pictures as they are stored)."""
    return texture_linear(*read_texture(path))
