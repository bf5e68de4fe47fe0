"""Mesh files: Wavefront OBJ, and PLY (ascii, binary little and big endian; `face` and
`tristrips` elements), read into arrays.

`load(path)` gives a `MeshData` (vertices, triangles, and normals with their own per-corner
indices when the file has them) or raises `MeshFileError`, whose message names the file and
the line (OBJ) or the element and its index (PLY). Polygons are split into fans, strips
into triangles of alternating winding, and triangles whose corners coincide are dropped (as
POV-Ray drops them); a file without a triangle left is an error. The builder calls this once
per file (so `whitted check` rejects what `render` would), and the renderer and the POV-Ray
translation use the same result (`load` keeps the last files read).
"""

from __future__ import annotations

import functools
import os
import re
import warnings
from dataclasses import dataclass

import numpy as np

MESH_SUFFIXES = (".obj", ".ply")


class MeshFileError(Exception):
    """A mesh file that cannot be used; str() is the whole message, file and place included."""


@dataclass(frozen=True, eq=False)
class MeshData:
    vertices: np.ndarray                  # (n, 3) float64
    faces: np.ndarray                     # (m, 3) int64 vertex indices, counter-clockwise
    normals: np.ndarray | None = None     # (k, 3) float64 unit normals from the file
    normal_faces: np.ndarray | None = None  # (m, 3) int64 indices into normals, per corner
    dropped: int = 0                      # degenerate triangles left out


def load(path: str) -> MeshData:
    """The mesh in the file at `path` (its format from its suffix)."""
    st = os.stat(path)
    return _load(os.path.realpath(path), st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=4)  # the builder, the packer and the translator read it once
def _load(path: str, mtime_ns: int, size: int) -> MeshData:
    name = os.path.basename(path)
    reader = {".obj": _read_obj, ".ply": _read_ply}.get(os.path.splitext(path)[1].lower())
    if reader is None:
        raise MeshFileError(f"mesh file '{name}': unknown format (expected one of "
                            f"{', '.join(MESH_SUFFIXES)})")
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise MeshFileError(f"cannot read mesh file '{name}': {e.strerror}") from None
    v, faces, n, nf = reader(data, name)
    if not np.all(np.isfinite(v)):
        k = int(np.argmax(~np.all(np.isfinite(v), axis=1)))
        raise MeshFileError(f"mesh file '{name}': vertex {k + 1} has a coordinate that is not "
                            "a finite number")
    keep = ~_degenerate(v, faces)
    dropped = int(len(faces) - keep.sum())
    faces = faces[keep]
    if nf is not None:
        nf = nf[keep]
    if len(faces) == 0:
        raise MeshFileError(f"mesh file '{name}' has no triangles"
                            + (f" ({dropped} degenerate ones dropped)" if dropped else ""))
    if n is not None:
        length = np.linalg.norm(n, axis=1)
        bad = ~(np.isfinite(length) & (length > 0))
        used = np.zeros(len(n), bool)
        used[nf.reshape(-1)] = True
        if np.any(bad & used):
            k = int(np.argmax(bad & used))
            raise MeshFileError(f"mesh file '{name}': normal {k + 1} is zero or not finite")
        n = n / np.where(length > 0, length, 1.0)[:, None]
    return MeshData(v, faces, n, nf, dropped)


_CHUNK = 1 << 16  # triangles a step: the temporaries stay in cache and are not fresh memory


def _face_cross(v, faces):
    """Per triangle, the cross product of its edges from the first corner, (b - a) x
    (c - a), as three columns: np.cross's products and differences, so the same floats,
    found in chunks of _CHUNK (np.cross of a million rows took 0.12 s)."""
    n = len(faces)
    out = np.empty((3, n))
    vx, vy, vz = (np.ascontiguousarray(v[:, k]) for k in range(3))
    with np.errstate(over="ignore", invalid="ignore"):  # (inf or NaN: the callers' concern)
        for lo in range(0, n, _CHUNK):
            f = faces[lo:lo + _CHUNK]
            i, j, k = f[:, 0], f[:, 1], f[:, 2]
            ax, ay, az = vx[i], vy[i], vz[i]
            ux, uy, uz = vx[j] - ax, vy[j] - ay, vz[j] - az
            wx, wy, wz = vx[k] - ax, vy[k] - ay, vz[k] - az
            out[0, lo:lo + _CHUNK] = uy * wz - uz * wy
            out[1, lo:lo + _CHUNK] = uz * wx - ux * wz
            out[2, lo:lo + _CHUNK] = ux * wy - uy * wx
    return out


def _degenerate(v, faces) -> np.ndarray:
    """Triangles with a repeated corner, or of zero area (all corners on one line): the
    squared length of the edges' cross product (np.linalg.norm's sum, so the same floats
    as before) is not above 0 (inf or NaN: not above 0, dropped)."""
    cx, cy, cz = _face_cross(v, faces)
    with np.errstate(over="ignore", invalid="ignore"):
        area2 = cx * cx + cy * cy + cz * cz
    return ((faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2])
            | (faces[:, 0] == faces[:, 2]) | ~(area2 > 0))


def vertex_normals(v: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Smooth unit normals per vertex: the sum of the normals of the triangles around it,
    each weighted by its area (a vertex on no triangle gets +y, never used)."""
    fn = _face_cross(v, faces)
    # Corner k of every face, then k + 1: one bincount a component sums in the order
    # np.add.at would, corner by corner (the same floats), several times faster.
    corners = faces.T.reshape(-1)
    acc = np.stack([np.bincount(corners, np.tile(fn[c], 3), minlength=len(v))
                    for c in range(3)], axis=1)
    length = np.linalg.norm(acc, axis=1)
    acc[length == 0] = (0.0, 1.0, 0.0)
    return acc / np.where(length > 0, length, 1.0)[:, None]


# -------------------------------------------------------------------------------- OBJ
def _read_obj(data: bytes, name: str):
    # (A carriage return not before a newline ends a line for the line reader, as
    # str.splitlines says, and is a blank for the fast readers: such files go to the first.)
    fast = ((_read_obj_blocks(data) or _read_obj_plain(data))
            if data.isascii() and data.count(b"\r") == data.count(b"\r\n") else None)
    if fast is not None:
        return fast
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data[:e.start].count(b"\n") + 1
        raise MeshFileError(f"{name}:{line}: not a text OBJ file (invalid UTF-8)") from None
    return _read_obj_lines(text, name)


# The OBJ most scanners write: `v x y z` lines, then `f i j k` triangles of plain indices,
# with comments, blank lines and groups, nothing else. Read with numpy over the bytes (line
# kinds from each line's first byte, numbers by numpy's parser, whose float64 is correctly
# rounded like Python's float()): a million triangles in a fraction of the line by line
# reader's time. Anything else (polygons, slashes, negative indices, normals, a vertex after
# a face, leading blanks, an index out of range, a line either reader might split
# differently) goes to that reader, which reads every OBJ and gives every error.
_SKIP_WORDS = (b"o", b"g", b"s", b"usemtl", b"mtllib")
_MAX_SKIPPED = 10_000  # group and material lines checked one by one; more: the line reader


def _read_obj_plain(data: bytes):
    """(vertices, faces, None, None) of an ASCII OBJ of the plain kind, or None."""
    if not data.endswith(b"\n"):
        data += b"\n"
    b = np.frombuffer(data, np.uint8)
    if np.any((b == 11) | (b == 12) | ((b >= 28) & (b <= 30))):
        return None  # line breaks of str.splitlines' that the line reader would split at
    newline = b == 10
    ends = np.flatnonzero(newline)                   # each line's newline
    starts = np.concatenate([[0], ends[:-1] + 1])
    space = (b == 32) | (b == 9) | (b == 13)
    token = ~space & ~newline
    token_start = token.copy()
    token_start[1:] &= ~token[:-1]
    at = np.flatnonzero(token_start)
    tokens = np.searchsorted(at, ends) - np.searchsorted(at, starts)  # per line
    first, second = b[starts], b[np.minimum(starts + 1, len(b) - 1)]
    is_v = (first == ord("v")) & ((second == 32) | (second == 9))
    is_f = (first == ord("f")) & ((second == 32) | (second == 9))
    if np.any(space[starts] & (tokens > 0)):
        return None  # a statement after blanks
    other = ~(is_v | is_f | (tokens == 0) | (first == ord("#")))
    others = np.flatnonzero(other)
    if len(others) > _MAX_SKIPPED:
        return None
    for i in others:
        if data[starts[i]:ends[i]].split(None, 1)[0] not in _SKIP_WORDS:
            return None
    n_v, n_f = int(is_v.sum()), int(is_f.sum())
    if n_v == 0 or n_f == 0 or np.any(tokens[is_v] != 4) or np.any(tokens[is_f] != 4):
        return None  # each v and f line: its letter and three numbers
    if np.flatnonzero(is_v)[-1] > np.flatnonzero(is_f)[0]:
        return None  # a vertex after a face: indices count the vertices read so far
    kind = np.repeat((is_v + 2 * is_f).astype(np.uint8), ends - starts + 1)
    kind[starts] = 0  # the letters
    face_bytes = b[kind == 2]
    if np.any((face_bytes > 57) | ((face_bytes < 48) & ~(space | newline)[kind == 2])):
        return None  # not plain decimal indices
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy warns (and stops) at text it cannot read
        try:
            v = np.fromstring(b[kind == 1].tobytes(), sep=" ")
            f = np.fromstring(face_bytes.tobytes(), dtype=np.int64, sep=" ")
        except (ValueError, DeprecationWarning, OverflowError):
            return None
    if len(v) != 3 * n_v or len(f) != 3 * n_f:
        return None
    v, f = v.reshape(-1, 3), f.reshape(-1, 3) - 1
    if f.min() < 0 or f.max() >= len(v):
        return None
    return v, f, None, None


# The plainest OBJ of all, which most exporters and scanners write: a header, one block of
# `v x y z` lines and one of `f i j k` lines, one space between tokens. Each block is
# checked with bytes methods (C loops, no array per byte: the plain reader's masks over
# every byte are most of its time on a million triangles, and fresh memory is slow on these
# machines) and read by numpy's parser straight from the file's bytes (`_plain_block`
# says how a block's lines are known to be a letter and three tokens each). What is not
# of this form goes to the plain reader. The text around
# the blocks is held to the plain reader's rules (comments, blank lines, groups), so this
# reads a subset of what it reads, into the same arrays (tested).
_V_BYTES, _F_BYTES = b"0123456789.+-eE", b"0123456789"
_LETTER_TO_BLANK = {c: bytes.maketrans(c, b" ") for c in (b"v", b"f")}


def _block(data: bytes, letter: bytes, start: int):
    """(first, end) of the lines from the first one at or after `start` that begins with
    `letter` and a space to the end of the last such line in the file, or None."""
    prefix = letter + b" "
    if data.startswith(prefix, start):
        first = start
    else:
        first = data.find(b"\n" + prefix, start) + 1
        if first == 0:
            return None
    last = data.rfind(b"\n" + prefix, start) + 1
    return first, data.find(b"\n", max(first, last)) + 1


def _plain_block(block: bytes, letter: bytes, token_bytes: bytes) -> int:
    """The number of lines of `block` if each line is `letter`, a space, then nothing but
    spaces and runs of `token_bytes` characters, three spaces in all; else 0. (Such a line
    has three tokens exactly when it has no blank at its end and no two in a row, which the
    caller sees as three numbers a line: numpy reads a run as one number or fails.)"""
    lines = block.count(b"\n")
    if (block.translate(None, letter + token_bytes + b" \n")
            or block.count(letter) != lines or block.count(b"\n" + letter + b" ") != lines - 1
            or block.translate(None, letter + token_bytes) != b"   \n" * lines):
        return 0
    return lines


def _skippable(text: bytes) -> bool:
    """Whether every line of `text` is one the plain reader passes over: blank, a comment,
    or a group, object, smoothing or material statement."""
    if any(c in text for c in (b"\x0b", b"\x0c", b"\x1c", b"\x1d", b"\x1e")):
        return False
    lines = text.split(b"\n")
    if len(lines) > _MAX_SKIPPED:
        return False
    for line in lines:
        words = line.split(None, 1)
        if words and (line[:1] in (b" ", b"\t", b"\r")
                      or not (line.startswith(b"#") or words[0] in _SKIP_WORDS)):
            return False
    return True


def _read_obj_blocks(data: bytes):
    """(vertices, faces, None, None) of an ASCII OBJ of a header, a block of vertices and
    one of triangles, or None."""
    if not data.endswith(b"\n"):
        data += b"\n"
    vs = _block(data, b"v", 0)
    fs = vs and _block(data, b"f", vs[1])
    if not fs or not (_skippable(data[:vs[0]]) and _skippable(data[vs[1]:fs[0]])
                      and _skippable(data[fs[1]:])):
        return None
    vb, fb = data[vs[0]:vs[1]], data[fs[0]:fs[1]]
    n_v, n_f = _plain_block(vb, b"v", _V_BYTES), _plain_block(fb, b"f", _F_BYTES)
    if not (n_v and n_f):
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy warns (and stops) at text it cannot read
        try:
            v = np.fromstring(vb.translate(_LETTER_TO_BLANK[b"v"]), sep=" ")
            f = np.fromstring(fb.translate(_LETTER_TO_BLANK[b"f"]), dtype=np.int64, sep=" ")
        except (ValueError, DeprecationWarning, OverflowError):
            return None
    if len(v) != 3 * n_v or len(f) != 3 * n_f:
        return None  # fewer than three tokens on a line (see _plain_block)
    v, f = v.reshape(-1, 3), f.reshape(-1, 3) - 1
    if f.min() < 0 or f.max() >= len(v):
        return None
    return v, f, None, None


def _read_obj_lines(text: str, name: str):
    verts, norms = [], []
    faces, nfaces = [], []
    has_normals = True
    for lineno, line in enumerate(text.splitlines(), 1):
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        key = parts[0]
        if key == "v" or key == "vn":
            if len(parts) < 4:
                raise MeshFileError(f"{name}:{lineno}: '{key}' needs three coordinates")
            try:
                xyz = (float(parts[1]), float(parts[2]), float(parts[3]))
            except ValueError:
                raise MeshFileError(f"{name}:{lineno}: '{key}' coordinates must be numbers, "
                                    f"got '{' '.join(parts[1:4])}'") from None
            (verts if key == "v" else norms).append(xyz)
        elif key == "f":
            corners = parts[1:]
            if len(corners) < 3:
                raise MeshFileError(f"{name}:{lineno}: a face needs at least three vertices")
            vi, ni = [], []
            for c in corners:
                fields = c.split("/")
                vi.append(_obj_index(fields[0], len(verts), name, lineno, "vertex"))
                if len(fields) >= 3 and fields[2]:
                    ni.append(_obj_index(fields[2], len(norms), name, lineno, "normal"))
            if len(ni) != len(vi):
                has_normals = False
            for k in range(1, len(vi) - 1):  # a fan around the first corner
                faces.append((vi[0], vi[k], vi[k + 1]))
                if has_normals:
                    nfaces.append((ni[0], ni[k], ni[k + 1]))
        elif key in ("vt", "vp", "o", "g", "s", "usemtl", "mtllib", "l", "p"):
            continue  # texture coordinates, groups, materials, lines, points: not surfaces
        elif not re.fullmatch(r"[A-Za-z_]+", key):
            raise MeshFileError(f"{name}:{lineno}: not an OBJ statement: '{line.strip()[:40]}'")
    if not verts:
        raise MeshFileError(f"mesh file '{name}' has no vertices (is it an OBJ file?)")
    if not faces:
        raise MeshFileError(f"mesh file '{name}' has no faces")
    v = np.array(verts, np.float64)
    f = np.array(faces, np.int64)
    if has_normals and norms and len(nfaces) == len(faces):
        return v, f, np.array(norms, np.float64), np.array(nfaces, np.int64)
    return v, f, None, None


def _obj_index(token: str, count: int, name: str, lineno: int, what: str) -> int:
    """A 1-based OBJ index (negative: counted back from the last one read) as 0-based."""
    try:
        k = int(token)
    except ValueError:
        raise MeshFileError(f"{name}:{lineno}: a face {what} index must be an integer, got "
                            f"'{token}'") from None
    i = k - 1 if k > 0 else count + k
    if k == 0 or not 0 <= i < count:
        plural = {"vertex": "vertices", "normal": "normals"}[what] if count != 1 else what
        raise MeshFileError(f"{name}:{lineno}: face {what} index {k} is out of range "
                            f"({count} {plural} so far)")
    return i


# -------------------------------------------------------------------------------- PLY
_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4",
              "double": "f8", "float64": "f8"}


def _read_ply(data: bytes, name: str):
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise MeshFileError(f"mesh file '{name}' is not a PLY file (no 'ply' ... "
                            "'end_header' header)")
    body_start = data.find(b"\n", end) + 1
    if body_start == 0:
        body_start = len(data)
    header = data[:end].decode("ascii", "replace").splitlines()
    fmt, elements = None, []
    for k, line in enumerate(header[1:], 2):
        p = line.split()
        if not p or p[0] in ("comment", "obj_info"):
            continue
        if p[0] == "format" and len(p) >= 2:
            fmt = p[1]
        elif p[0] == "element" and len(p) == 3 and p[2].isdigit():
            elements.append((p[1], int(p[2]), []))
        elif p[0] == "property" and elements:
            if len(p) == 5 and p[1] == "list" and p[2] in _PLY_TYPES and p[3] in _PLY_TYPES:
                elements[-1][2].append((p[4], _PLY_TYPES[p[2]], _PLY_TYPES[p[3]]))
            elif len(p) == 3 and p[1] in _PLY_TYPES:
                elements[-1][2].append((p[2], _PLY_TYPES[p[1]], None))
            else:
                raise MeshFileError(f"{name}:{k}: a PLY property this reader does not know: "
                                    f"'{line.strip()}'")
        else:
            raise MeshFileError(f"{name}:{k}: not a PLY header line: '{line.strip()[:40]}'")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise MeshFileError(f"mesh file '{name}': unknown PLY format '{fmt}'")
    reader = _PlyAscii(data[body_start:], name) if fmt == "ascii" else \
        _PlyBinary(data[body_start:], name, "<" if fmt == "binary_little_endian" else ">")
    verts = norms = None
    faces = []
    for ename, count, props in elements:
        rows = reader.element(ename, count, props)
        if ename == "vertex":
            names = [p[0] for p in props]
            if not all(c in names for c in "xyz"):
                raise MeshFileError(f"mesh file '{name}': the vertex element has no x, y, z")
            verts = np.stack([rows[c] for c in "xyz"], axis=1).astype(np.float64)
            if all(c in names for c in ("nx", "ny", "nz")):
                norms = np.stack([rows[c] for c in ("nx", "ny", "nz")], axis=1).astype(
                    np.float64)
        elif ename in ("face", "tristrips"):
            lists = [p[0] for p in props if p[2] is not None]
            key = next((c for c in ("vertex_indices", "vertex_index") if c in lists), None)
            if key is None:
                raise MeshFileError(f"mesh file '{name}': the {ename} element has no "
                                    "vertex_indices list")
            if verts is None:
                raise MeshFileError(f"mesh file '{name}': {ename} before the vertices")
            tri = _fans(rows[key], ename, name) if ename == "face" else _strips(rows[key])
            if len(tri):
                bad = (tri < 0) | (tri >= len(verts))
                if np.any(bad):
                    k = int(np.argmax(np.any(bad, axis=1)))
                    raise MeshFileError(f"mesh file '{name}': {ename} {k}: vertex index "
                                        f"{int(tri[k][np.argmax(bad[k])])} is out of range "
                                        f"({len(verts)} vertices)")
            faces.append(tri)
    if verts is None or len(verts) == 0:
        raise MeshFileError(f"mesh file '{name}' has no vertices")
    f = np.concatenate(faces) if faces else np.zeros((0, 3), np.int64)
    if len(f) == 0:
        raise MeshFileError(f"mesh file '{name}' has no faces")
    return verts, f, norms, (f.copy() if norms is not None else None)


def _fans(lists, ename: str, name: str) -> np.ndarray:
    out = []
    for k, idx in enumerate(lists):
        if len(idx) < 3:
            raise MeshFileError(f"mesh file '{name}': {ename} {k} has {len(idx)} vertices "
                                "(a face needs three)")
        for j in range(1, len(idx) - 1):
            out.append((idx[0], idx[j], idx[j + 1]))
    return np.array(out, np.int64).reshape(-1, 3)


def _strips(lists) -> np.ndarray:
    """Triangle strips (-1 ends a strip): every three consecutive indices, the winding
    flipped on every other one so that all face the same way."""
    out = []
    for strip in lists:
        strip = np.asarray(strip, np.int64)
        cuts = np.flatnonzero(strip < 0)
        for s in np.split(strip, cuts):
            s = s[s >= 0]
            if len(s) < 3:
                continue
            a, b, c = s[:-2], s[1:-1], s[2:]
            odd = (np.arange(len(a)) % 2) == 1
            out.append(np.stack([np.where(odd, b, a), np.where(odd, a, b), c], axis=1))
    return np.concatenate(out) if out else np.zeros((0, 3), np.int64)


class _PlyAscii:
    def __init__(self, body: bytes, name: str):
        self.tokens = body.decode("ascii", "replace").split()
        self.pos, self.name = 0, name

    def _take(self, n: int, ename: str, k: int):
        if self.pos + n > len(self.tokens):
            raise MeshFileError(f"mesh file '{self.name}': {ename} {k}: the file ends early")
        t = self.tokens[self.pos:self.pos + n]
        self.pos += n
        return t

    def element(self, ename, count, props):
        cols = {p[0]: [] for p in props}
        for k in range(count):
            for pname, t, it in props:
                try:
                    if it is None:
                        cols[pname].append(float(self._take(1, ename, k)[0]))
                    else:
                        n = int(self._take(1, ename, k)[0])
                        cols[pname].append([int(x) for x in self._take(n, ename, k)])
                except ValueError:
                    raise MeshFileError(f"mesh file '{self.name}': {ename} {k}: '{pname}' "
                                        "is not a number") from None
        # scalar columns as arrays (as the binary reader gives them), lists as they are
        return {pname: np.array(cols[pname]) if it is None else cols[pname]
                for pname, _, it in props}


class _PlyBinary:
    def __init__(self, body: bytes, name: str, order: str):
        self.body, self.pos, self.name, self.order = body, 0, name, order

    def element(self, ename, count, props):
        if all(it is None for _, _, it in props):  # fixed rows: one structured read
            dt = np.dtype([(p, self.order + t) for p, t, _ in props])
            size = dt.itemsize * count
            if self.pos + size > len(self.body):
                raise MeshFileError(f"mesh file '{self.name}': {ename} data is truncated "
                                    f"({count} expected)")
            rows = np.frombuffer(self.body, dt, count, self.pos)
            self.pos += size
            return {p: rows[p] for p, _, _ in props}
        cols = {p[0]: [] for p in props}
        for k in range(count):
            for pname, t, it in props:
                if it is None:
                    cols[pname].append(self._read(t, 1, ename, k)[0])
                else:
                    n = int(self._read(t, 1, ename, k)[0])
                    if n < 0:
                        raise MeshFileError(f"mesh file '{self.name}': {ename} {k}: a list "
                                            f"of {n} items")
                    cols[pname].append(self._read(it, n, ename, k))
        return cols

    def _read(self, t: str, n: int, ename: str, k: int):
        dt = np.dtype(self.order + t)
        size = dt.itemsize * n
        if self.pos + size > len(self.body):
            raise MeshFileError(f"mesh file '{self.name}': {ename} {k}: the data is truncated")
        out = np.frombuffer(self.body, dt, n, self.pos)
        self.pos += size
        return out


def triangles(mesh) -> tuple:
    """(vertices (n, 3), faces (m, 3), normals (k, 3) or None, normal faces (m, 3) or None)
    of an `ir.Mesh`, inline or from its file: the shading normals are the file's, else
    computed per vertex (smooth), and none when the mesh is `flat`."""
    if mesh.file is None:
        v = np.array(mesh.vertices, np.float64).reshape(-1, 3)
        f = np.array(mesh.faces, np.int64).reshape(-1, 3)
        if mesh.normals and not mesh.flat:
            return v, f, np.array(mesh.normals, np.float64).reshape(-1, 3), f
        return v, f, None, None
    m = load(mesh.file)
    if mesh.flat:
        return m.vertices, m.faces, None, None
    if m.normals is not None:
        return m.vertices, m.faces, m.normals, m.normal_faces
    return m.vertices, m.faces, vertex_normals(m.vertices, m.faces), m.faces


__all__ = ["MESH_SUFFIXES", "MeshData", "MeshFileError", "load", "triangles", "vertex_normals"]
