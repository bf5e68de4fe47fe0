"""Output files written whole or not at all, and output paths checked before any work.

Every file the commands write (images, id buffers, statistics, .pov text) goes through
`atomic_output`: the data is written under a hidden temporary name in the target's folder,
checked (every write, the flush to disk and the close; a format check where the library that
wrote it does not report errors), and only then renamed over the target. On any failure, or
an interruption (Ctrl-C, SIGTERM), the temporary file is removed and an existing file is left
as it was.

`output_problem` and `same_file_problem` are the usage checks the commands make before they
parse or render anything, so a bad path costs no render and is a usage error (exit 2).
"""

from __future__ import annotations

import contextlib
import os
import struct
import uuid
import zlib
from pathlib import Path
from typing import Callable, Iterator

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class OutputError(OSError):
    """An output file could not be written; no partial file was left behind."""


def temp_path_for(path: Path) -> Path:
    """A hidden name beside `path` (same folder, so the rename is atomic), keeping the real
    extension last because OpenImageIO picks the format from it."""
    return path.with_name(f".{path.stem}.{uuid.uuid4().hex[:12]}.tmp{path.suffix}")


def output_problem(path: str | os.PathLike, what: str = "output") -> str | None:
    """Why `path` cannot be written (a missing or unwritable folder, a folder in its place,
    a name the system refuses), or None. Checked before rendering."""
    try:
        p = Path(path)
        name = str(path)
        if not name or name.endswith(os.sep):
            return f"cannot write {what} {name!r}: it names a folder, not a file"
        if p.is_dir():
            return f"cannot write {what} {name!r}: it is a folder"
        parent = p.parent
        if not parent.exists():
            return f"cannot write {what} {name!r}: folder {str(parent)!r} does not exist"
        if not parent.is_dir():
            return f"cannot write {what} {name!r}: {str(parent)!r} is not a folder"
        if not os.access(parent, os.W_OK | os.X_OK):
            return f"cannot write {what} {name!r}: folder {str(parent)!r} is not writable"
        if len(os.fsencode(temp_path_for(p).name)) > os.pathconf(parent, "PC_NAME_MAX"):
            return f"cannot write {what} {name!r}: the file name is too long"
    except (OSError, ValueError) as e:  # a NUL in the name, a path too long, ...
        return f"cannot write {what} {str(path)!r}: {getattr(e, 'strerror', None) or e}"
    return None


def same_file_problem(outputs: dict[str, str | os.PathLike | None]) -> str | None:
    """Two options naming one file (the second write would replace the first): a usage
    error. `outputs` maps an option's name to its path (None where not given)."""
    seen: dict[str, str] = {}
    for option, path in outputs.items():
        if path is None or str(path) == "-":
            continue
        key = os.path.realpath(path)
        for other, other_key in seen.items():
            if key == other_key or _same_existing(key, other_key):
                return (f"{other} and {option} name the same file {str(path)!r}; "
                        "one would overwrite the other")
        seen[option] = key
    return None


def _same_existing(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)  # hard links
    except OSError:
        return False


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike, check: Callable[[Path], None] | None = None
                  ) -> Iterator[Path]:
    """Yield a temporary path beside `path` for the caller to write; when the block ends,
    `check(tmp)` (if given) verifies what was written, the file is flushed to disk, and it
    is renamed over `path`. Any exception (or interruption) removes the temporary file and
    leaves `path` untouched; OS errors come out as OutputError naming `path`."""
    path = Path(path)
    tmp = temp_path_for(path)
    try:
        yield tmp
        if check is not None:
            try:
                check(tmp)
            except OutputError as e:
                raise OutputError(f"cannot write {str(path)!r}: {e}") from None
        _flush_to_disk(tmp)
        os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(e, OSError) and not isinstance(e, OutputError):
            raise OutputError(f"cannot write {str(path)!r}: {e.strerror or e}") from None
        raise


def _flush_to_disk(path: Path) -> None:
    # A full disk may only show when the file's blocks are allocated at writeback.
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write `data` to `path` atomically, checking every write."""
    with atomic_output(path) as tmp:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        try:
            view = memoryview(data)
            while view:
                n = os.write(fd, view)
                view = view[n:]
        finally:
            os.close(fd)


def write_text(path: str | os.PathLike, text: str, encoding: str = "utf-8") -> None:
    write_bytes(path, text.encode(encoding))


PNG_CHECK_PIECE = 1 << 20  # bytes read at a time: a PNG of any size is checked in bounded memory


def check_png(path: Path) -> None:
    """Raise OutputError unless `path` is a whole PNG: the signature, then chunks whose
    lengths and CRCs are right, ending with IEND at the end of the file. libpng (through
    OpenImageIO) does not report a failed write, so a full disk would otherwise leave a
    truncated file that looks written."""
    size = os.path.getsize(path)
    with open(path, "rb") as f:
        if f.read(len(PNG_SIGNATURE)) != PNG_SIGNATURE:
            raise OutputError("the PNG written is incomplete (is the disk full?)")
        at = len(PNG_SIGNATURE)
        while at + 12 <= size:
            head = f.read(8)
            (length,) = struct.unpack(">I", head[:4])
            end = at + 12 + length
            if end > size:
                break
            kind = head[4:8]
            crc = zlib.crc32(kind)
            left = length
            while left:
                piece = f.read(min(left, PNG_CHECK_PIECE))
                if not piece:
                    break
                crc = zlib.crc32(piece, crc)
                left -= len(piece)
            (stored,) = struct.unpack(">I", f.read(4))
            if crc != stored:
                raise OutputError("the PNG written is incomplete or damaged (a chunk's CRC is wrong)")
            if kind == b"IEND":
                if end == size:
                    return
                break
            at = end
    raise OutputError("the PNG written is incomplete (is the disk full?)")
