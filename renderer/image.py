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

import functools
import os
import tempfile
from pathlib import Path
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
            pixels, channels = self._png_pixels(bits, alpha, linear)
            colorspace = "lin_rec709" if linear else "sRGB"
            _write_atomic(path, pixels, "uint8" if bits == 8 else "uint16", colorspace,
                          channels)
        elif ext in (".exr", ".hdr"):
            if bits is not None or linear:
                raise ValueError(f"bits/linear apply to integer formats only; {ext} is "
                                 "always linear float")
            if ext == ".hdr" and (alpha or float32):
                raise ValueError("Radiance .hdr is RGBE: no alpha, no float32 option")
            pixels = self.rgb
            if ext == ".exr" and not float32 and self.count_over(HALF_MAX):
                pixels = np.clip(pixels, -HALF_MAX, HALF_MAX)  # half float would store inf
            channels = ("R", "G", "B")
            if alpha:
                pixels = np.dstack([pixels, self.alpha])
                channels = ("R", "G", "B", "A")
            _write_atomic(path, pixels, "float" if float32 or ext == ".hdr" else "half",
                          "lin_rec709", channels)
        else:
            raise ValueError(
                f"cannot write {path.name!r}: unsupported extension {ext or '(none)'!r}; "
                f"supported: {', '.join(SUPPORTED_EXTENSIONS)}")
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
        _write_atomic(path, self.object_ids.astype(np.float32)[:, :, None], "float",
                      "", ("id",))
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
        _check_room_for_jpeg(path, pixels)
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


def _check_room_for_jpeg(path: Path, pixels: np.ndarray) -> None:
    import resource
    need = pixels.shape[0] * pixels.shape[1] * 3 + JPEG_WORST_CASE_OVERHEAD
    st = os.statvfs(path.parent)
    room = st.f_bavail * st.f_frsize
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if limit != resource.RLIM_INFINITY:
        room = min(room, limit)
    if room < need:
        raise ImageWriteError(f"cannot write image {str(path)!r}: a JPEG of this size needs "
                              f"up to {need:,} bytes and only {room:,} can be written there")


def _check_readable(path: Path) -> None:
    """Read the file just written back whole: not every OpenImageIO writer reports a failed
    write (libpng does not; PNG has its own, cheaper check)."""
    try:
        load_image(path)
    except ImageReadError as e:
        raise OutputError(f"the file written is incomplete or unreadable ({e})") from None


def _write_file(path: Path, pixels: np.ndarray, pixel_type: str, colorspace: str,
                channels: tuple[str, ...], target: Path | None = None) -> None:
    """Write one image file with OpenImageIO (not atomic; `_write_atomic` wraps it).

    target: the file the user asked for, named in errors instead of the temporary path.
    """
    import OpenImageIO as oiio

    formats = {"uint8": oiio.UINT8, "uint16": oiio.UINT16, "half": oiio.HALF,
               "float": oiio.FLOAT}
    buf = oiio.ImageBuf(np.ascontiguousarray(pixels))
    spec = buf.specmod()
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
    if not buf.write(str(path), formats[pixel_type]):
        message = _one_line(buf.geterror() or oiio.geterror()) or "unknown OpenImageIO error"
        message = message.replace(str(path), str(target or path))
        raise ImageWriteError(f"cannot write image {str(target or path)!r}: {message}")


def _one_line(message: str) -> str:
    # OpenImageIO stacks several lines per error; one line reads better in a CLI message.
    return "; ".join(line.strip() for line in message.splitlines() if line.strip())


# ---------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------


# image_map pictures: larger ones are refused from the file's header, before decoding. A
# texel costs about 45 bytes at the decoder's peak (float32 RGBA kept, float64 temporaries
# for the sRGB curve), so 2^26 texels (8192 x 8192) peak near 3 GB; a 30000 x 30000 PNG of
# 876 kB used to take 23 GB before it was killed.
MAX_TEXTURE_TEXELS = 1 << 26
TEXTURE_DECODE_BYTES_PER_TEXEL = 45


def load_image(path: str | os.PathLike, max_pixels: int | None = None
               ) -> tuple[np.ndarray, dict[str, Any]]:
    """Load any OpenImageIO-readable image as linear float32 (H, W, C).

    Colour channels are decoded from sRGB only when OpenImageIO tags the file so
    (``oiio:ColorSpace`` starting with ``srgb``, as 8/16-bit PNG with an sRGB chunk or no
    colour chunk at all are tagged); an alpha channel is never decoded. Any other file is
    returned as stored: EXR and linear PNG are linear already. Alpha stays as stored:
    straight for PNG, premultiplied for EXR (``info["premultiplied"]`` says which).

    info: ``colorspace`` (OpenImageIO's tag), ``decoded_srgb``, ``channels`` (names),
    ``alpha_channel`` (index or -1), ``premultiplied``, ``format`` (stored pixel type),
    ``width``, ``height``.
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
        pixels = inp.read_image(0, 0, 0, nchannels, oiio.FLOAT)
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
    pixels = np.asarray(pixels, dtype=np.float32).reshape(height, width, nchannels)
    # Netpbm files carry no colour tag (OpenImageIO calls them Rec709); ours, like
    # POV-Ray's, hold sRGB-encoded values.
    decode = (colorspace.lower().startswith("srgb")
              or Path(name).suffix.lower() in (".ppm", ".pgm", ".pnm"))
    if decode:
        colour = [c for c in range(nchannels) if c != info["alpha_channel"]]
        pixels = pixels.copy()
        pixels[:, :, colour] = srgb_decode(pixels[:, :, colour]).astype(np.float32)
    info["decoded_srgb"] = decode
    return pixels, info


def load_texture(path: str | os.PathLike) -> np.ndarray:
    """Load an image_map picture as linear float32 (H, W, 4) RGBA, rows top to bottom.

    Grey images are replicated to RGB; alpha is 1 where the file has none. Alpha is as
    stored (straight for PNG). Pictures over MAX_TEXTURE_TEXELS are refused from the header.
    """
    pixels, info = load_image(path, max_pixels=MAX_TEXTURE_TEXELS)
    height, width, nchannels = pixels.shape
    alpha_index = info["alpha_channel"]
    if alpha_index < 0 and nchannels in (2, 4):
        alpha_index = nchannels - 1  # grey+alpha / RGBA files missing the tag
    colour = [c for c in range(nchannels) if c != alpha_index]
    if len(colour) == 1:
        rgb = np.repeat(pixels[:, :, colour], 3, axis=2)
    elif len(colour) >= 3:
        rgb = pixels[:, :, colour[:3]]
    else:
        raise ImageReadError(
            f"cannot use {str(path)!r} as a texture: {nchannels} channels "
            f"{info['channels']} are neither grey nor RGB")
    alpha = pixels[:, :, alpha_index] if alpha_index >= 0 else np.ones((height, width),
                                                                        np.float32)
    return np.ascontiguousarray(np.dstack([rgb, alpha]), dtype=np.float32)
