"""What a render will need in memory, checked before anything is allocated.

A 100000 x 100000 image used to end in NumPy's allocation traceback after the scene was
parsed and the kernel compiled; now the size is refused at once with what it would need.
The figures are the buffers `renderer.render` and the writers hold at their peak, per pixel.
"""

from __future__ import annotations

import os

# render(): rgb float64 (24) + alpha float64 (8) + ids int32 (4), then the float32 Image (16)
# while those are still alive.
RENDER_BYTES_PER_PIXEL = 52
# Adaptive anti-aliasing also keeps its corner samples: (H+1)(W+1) x 4 float64.
ADAPTIVE_BYTES_PER_PIXEL = 32
# The Image itself: rgb float32 (12), alpha float32 (4), ids int32 (4).
IMAGE_BYTES_PER_PIXEL = 20
# The writers' peak beside the Image: the 16-bit and alpha paths encode through float64
# temporaries (about 4 of 24 bytes); 8-bit PNG and EXR need far less.
WRITE_BYTES_PER_PIXEL = 100
# whitted povray, per POV-Ray sample (supersampled grids count every sample): POV-Ray's own
# image (RGBFT float, 20), our read-back as float32 RGBA (16), float64 RGBA (32), and the
# box-downsampled copy (32).
POVRAY_BYTES_PER_SAMPLE = 100
# Leave this share of the available memory to everything else.
HEADROOM = 0.9
# An image too large for memory is rendered in bands, each this share of what is available
# (small enough that the file's encoder and the rest of the process have room).
BAND_SHARE = 0.25
BAND_OVERLAP_ROWS = 2  # a band's neighbour rows that method 1 anti-aliasing traces again


class ImageTooLarge(MemoryError):
    """An image that cannot fit in this machine's memory; the message says what it needs."""


def available_bytes() -> int:
    """Memory available to a new allocation: WHITTED_MEMORY_AVAILABLE (bytes) where set (to
    keep renders within a share of a shared machine), else Linux's MemAvailable (page cache
    counts as free), else the free physical pages."""
    asked = os.environ.get(MEMORY_ENV)
    if asked and env_problem() is None:
        return int(float(asked))
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):
        return 1 << 62  # unknown: do not refuse


MEMORY_ENV = "WHITTED_MEMORY_AVAILABLE"


def env_problem() -> str | None:
    """What is wrong with WHITTED_MEMORY_AVAILABLE, or None (the CLI refuses to start)."""
    asked = os.environ.get(MEMORY_ENV)
    if not asked:
        return None
    try:
        value = float(asked)
    except ValueError:
        value = -1.0
    if not (0.0 <= value < 1e30):
        return f"{MEMORY_ENV} must be a number of bytes, got {asked!r}"
    return None


def render_bytes(width: int, height: int, adaptive: bool = False) -> int:
    """The peak of a render and of its write, in bytes."""
    render = RENDER_BYTES_PER_PIXEL + (ADAPTIVE_BYTES_PER_PIXEL if adaptive else 0)
    write = IMAGE_BYTES_PER_PIXEL + WRITE_BYTES_PER_PIXEL
    return max(render, write) * width * height


def _size(n: float) -> str:
    for unit, scale in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n / 1e3:.0f} kB"


def check_fits(what: str, need: int, available: int | None = None) -> None:
    """Raise ImageTooLarge when `need` bytes exceed what this machine has to give."""
    have = available_bytes() if available is None else available
    if need > HEADROOM * have:
        raise ImageTooLarge(f"cannot render {what}: it needs about {_size(need)} of memory "
                            f"and {_size(have)} are available")


def check_render(width: int, height: int, adaptive: bool = False,
                 available: int | None = None) -> None:
    check_fits(f"{width}x{height}", render_bytes(width, height, adaptive), available)


def check_band(width: int, height: int, rows: int, adaptive: bool = False,
                available: int | None = None) -> None:
    """A render of width x height streamed in bands of `rows` rows holds one band (and the
    rows around it that anti-aliasing compares with) at a time."""
    need = render_bytes(width, min(height, rows + BAND_OVERLAP_ROWS), adaptive)
    check_fits(f"{width}x{height} in bands of {rows} row{'s' if rows != 1 else ''}", need,
               available)


def band_rows_for(width: int, height: int, adaptive: bool = False,
                  available: int | None = None) -> int | None:
    """None where the whole image fits in memory; else the rows of a band that fits in
    BAND_SHARE of what is available (at least 1: check_band refuses what cannot fit even
    so)."""
    have = available_bytes() if available is None else available
    if render_bytes(width, height, adaptive) <= HEADROOM * have:
        return None
    per_row = render_bytes(width, 1, adaptive)
    return max(1, min(height, int(BAND_SHARE * have // per_row) - BAND_OVERLAP_ROWS))


def check_povray(width: int, height: int, factor: int = 1,
                 available: int | None = None) -> None:
    """POV-Ray renders width*factor x height*factor samples; name the size asked for."""
    need = POVRAY_BYTES_PER_SAMPLE * width * factor * height * factor
    what = f"{width}x{height}" + (f" ({factor}x{factor} samples a pixel)" if factor > 1 else "")
    check_fits(what + " with POV-Ray", need, available)
