"""A fast reader for the plain OBJ files Texgen is mostly sent: ``v``, ``vt``, ``vn`` and
triangle ``f`` lines, each kind in one run of lines, at most one material. It gives exactly
what trimesh's reader gives (``trimesh.load(..., process=False)``, trimesh 4–5): the same
positions, uvs, normals and triangles in the same order, so DESIGN §4's rule (a vertex per
distinct v/vt/vn triple, in trimesh's order) holds whichever reader ran. Anything else —
several materials, quads, comments or groups inside a run, ``\r``, line continuations, odd
exponents — is left to trimesh (``read`` answers None), and so is any file this reader fails
on, so trimesh's own errors stay the errors a bad file gets.

Why it is faster: trimesh splits the text into Python strings per line (three passes over
100k lines for the job's sphere); this reader cuts each run out of the bytes whole, drops
the line prefixes with one ``bytes.replace`` and parses the numbers with the numpy call
trimesh uses (``np.fromstring``), so every number is the same double. Nor does it import
trimesh (≈ 0.4–1 s of start-up). The vertex split is trimesh's ``unmerge_faces`` step by
step: rows (v, vt[, vn]) packed as ``grouping.hashable_rows`` packs them, ``np.unique``,
then the unique rows ordered by their v index with the same ``argsort``; equal inputs to
the same numpy calls give equal orders. tests/unit/test_objfile.py checks every asset in
shared/assets, the test meshes and the edge cases against trimesh itself."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

_V, _VT, _VN, _F, _OTHER = 0, 1, 2, 3, 4
# lines outside the runs that change nothing trimesh loads from bytes: comments, objects,
# groups, smoothing, and materials (no resolver reads a material file for bytes: ``{}``)
_ALLOWED_OTHER = (b"#", b"o ", b"g ", b"s ", b"mtllib ", b"usemtl ")
_FALLBACK = (b"\r", b"\\", b"\t", b"+e", b"-e")
_STR_SPACE = b"\x1c\x1d\x1e\x1f"  # ASCII whitespace to str.strip(), not to bytes.strip()


@dataclass(frozen=True)
class ObjArrays:
    """What trimesh would have loaded: positions (n, 3), triangles (m, 3) int64, uvs (n, 2)
    or None, the file's normals (n, 3) or None."""

    positions: F64
    faces: I64
    uvs: F64 | None
    normals: F64 | None


def _runs(body: bytes) -> dict[int, tuple[int, int, int]] | None:
    """Each data kind's run in ``body`` (which starts and ends with a newline): byte start,
    byte end, line count; None where a kind's lines are not one run or a line is of a kind
    this reader leaves to trimesh."""
    buf = np.frombuffer(body, dtype=np.uint8)
    nl = np.flatnonzero(buf == 10)
    starts, ends = nl[:-1] + 1, nl[1:]
    # each line's first 8 bytes (past a short line's newline: the next line's, which no
    # prefix matches through that newline; clipped at the end of the buffer)
    head = buf[np.minimum(starts[:, None] + np.arange(8), len(buf) - 1)]
    b0, b1, b2 = head[:, 0], head[:, 1], head[:, 2]
    space, v = ord(" "), ord("v")
    kind = np.full(len(starts), -1, dtype=np.int64)
    kind[(b0 == v) & (b1 == space)] = _V
    kind[(b0 == v) & (b1 == ord("t")) & (b2 == space)] = _VT
    kind[(b0 == v) & (b1 == ord("n")) & (b2 == space)] = _VN
    kind[(b0 == ord("f")) & (b1 == space)] = _F
    other = (ends == starts) | (b0 == ord("#"))
    for prefix in _ALLOWED_OTHER[1:]:
        other |= (head[:, : len(prefix)] == np.frombuffer(prefix, np.uint8)).all(axis=1)
    kind[(kind < 0) & other] = _OTHER
    if (kind < 0).any():
        return None
    runs = {}
    for k in (_V, _VT, _VN, _F):
        lines = np.flatnonzero(kind == k)
        if len(lines) == 0:
            continue
        if lines[-1] - lines[0] + 1 != len(lines):
            return None
        runs[k] = (int(starts[lines[0]]), int(ends[lines[-1]]), len(lines))
    return runs


def _first_line(body: bytes, run: tuple[int, int, int]) -> bytes:
    return body[run[0] : body.find(b"\n", run[0])]


def _numbers(body: bytes, run: tuple[int, int, int], prefix: bytes, dtype: type) -> NDArray[Any]:
    """The numbers of one run's lines, their ``prefix`` dropped ('/' a separator in face
    lines), parsed as trimesh parses them."""
    start, end, _ = run
    text = (b"\n" + body[start:end]).replace(b"\n" + prefix, b"\n")
    if dtype is np.int64:
        text = text.replace(b"/", b" ")
    return np.fromstring(text.decode("ascii"), sep=" ", dtype=dtype)


def _vectors(body: bytes, run: tuple[int, int, int], prefix: bytes) -> F64 | None:
    """A run of v, vt or vn lines as an (n, per-row) array, per-row counted on the first
    line (trimesh's rule); None where the lines do not all hold that many."""
    values = _numbers(body, run, prefix, np.float64)
    per_row = len(_first_line(body, run).split()) - 1
    if per_row <= 0 or len(values) != run[2] * per_row:
        return None
    return np.asarray(values, dtype=np.float64).reshape(run[2], per_row)


def _token_counts(body: bytes, run: tuple[int, int, int]) -> I64:
    """Tokens per face line, '/' counted as a separator (trimesh's ``replace("/", " ")``):
    the token starts (a blank, then not) before each line's start, differenced."""
    start, end, _ = run
    buf = np.frombuffer(body[start:end].replace(b"/", b" "), dtype=np.uint8)
    blank = (buf == 32) | (buf == 10)
    begins = np.flatnonzero(blank[:-1] > blank[1:]) + 1  # buf[0] is the "f" of a line
    lines = np.flatnonzero(buf == 10) + 1
    before = np.concatenate([[0], np.searchsorted(begins, lines) + 1, [len(begins) + 1]])
    return np.diff(before) - 1  # less the "f"


def _hashable(stack: I64) -> NDArray[np.generic]:
    """Rows of small integers as trimesh's ``grouping.hashable_rows`` packs them."""
    precision = int(np.floor(64 / stack.shape[1]))
    threshold = (2 ** (precision - 1)) - 1
    if stack.max() < threshold and stack.min() > -threshold:
        hashable = np.zeros(len(stack), dtype=np.uint64)
        bitbang = (stack.T + (threshold + 1)).astype(np.uint64)
        for offset, column in enumerate(bitbang):
            np.bitwise_xor(hashable, column << (offset * precision), out=hashable)
        return hashable
    dtype = np.dtype((np.void, stack.dtype.itemsize * stack.shape[1]))
    return np.ascontiguousarray(stack).view(dtype).reshape(-1)


def _unmerge(faces: I64, *refs: I64) -> list[I64]:
    """trimesh's ``visual.texture.unmerge_faces``: new faces, then one index array per input
    (v, then each of ``refs``) for the unique corners, ordered by v index."""
    stack = np.column_stack([faces.reshape(-1), *(r.reshape(-1) for r in refs)])
    unique, inverse = np.unique(_hashable(stack), return_index=True, return_inverse=True)[1:]
    pairs = stack[unique]
    order = pairs[:, 0].argsort()
    pairs = pairs[order]
    remap = np.zeros(len(order), dtype=np.int64)
    remap[order] = np.arange(len(order))
    return [remap[inverse].reshape((-1, faces.shape[1])), *pairs.T]


def read(data: bytes) -> ObjArrays | None:
    """The arrays of an OBJ file, or None where this reader leaves it to trimesh."""
    if any(token in data for token in _FALLBACK) or data.count(b"usemtl") > 1:
        return None  # several materials: trimesh splits the mesh by them
    if not data.isascii():
        return None
    stripped = data.strip()
    if stripped[:1] in _STR_SPACE or stripped[-1:] in _STR_SPACE:
        return None  # trimesh's str.strip() takes these too; bytes.strip() does not
    try:
        body = b"\n" + stripped + b"\n"
        runs = _runs(body)
        if runs is None or _V not in runs or _F not in runs:
            return None
        return _arrays(body, runs)
    except (ValueError, IndexError, UnicodeDecodeError, DeprecationWarning):
        return None


def _arrays(body: bytes, runs: dict[int, tuple[int, int, int]]) -> ObjArrays | None:
    v = _vectors(body, runs[_V], b"v ")
    vt = _vectors(body, runs[_VT], b"vt ") if _VT in runs else None
    vn = _vectors(body, runs[_VN], b"vn ") if _VN in runs else None
    if v is None or v.shape[1] < 3 or (_VT in runs and vt is None) or (_VN in runs and vn is None):
        return None
    v = v[:, :3]
    if vt is not None:
        vt = vt[:, :2]
    if vn is not None and vn.shape[1] != 3:
        return None
    f_run = runs[_F]
    array = _numbers(body, f_run, b"f ", np.int64)
    sample = _first_line(body, f_run)[2:].decode("ascii")
    groups = len(sample.split())
    counts = _token_counts(body, f_run)
    columns = int(counts[0])
    if groups != 3 or columns % 3 or not (counts == columns).all():
        return None  # quads, polygons, mixed lines: trimesh's
    array = np.asarray(array, dtype=np.int64)
    array[array > 0] -= 1
    array = array.reshape((-1, columns))
    per_ref = columns // groups
    index = np.arange(groups) * per_ref
    faces = array[:, index]
    tex = norm = None
    if per_ref == 2:
        count = "".join(i.strip("/") for i in sample.split()).count("/")
        if count == columns:
            norm = array[:, index + 1]
        elif count == columns // 2:
            tex = array[:, index + 1]
    elif per_ref == 3:
        tex, norm = array[:, index + 1], array[:, index + 2]
    elif per_ref != 1:
        return None
    mask_vn: I64 | None = None
    uv: F64 | None = None
    if tex is not None:
        if norm is not None:
            new_faces, mask_v, mask_vt, mask_vn = _unmerge(faces, tex, norm)
        else:
            new_faces, mask_v, mask_vt = _unmerge(faces, tex)
        if vt is None:
            return None  # trimesh's "index failed on UV coordinates": its path
        uv = vt[mask_vt]
    elif vn is not None and norm is not None:
        new_faces, mask_v, mask_vn = _unmerge(faces, norm)
    else:
        used = np.zeros(len(v), dtype=bool)
        used[faces] = True
        inverse = np.zeros(len(v), dtype=np.int64)
        inverse[used] = np.arange(used.sum())
        new_faces, positions = inverse[faces], v[used]
        return ObjArrays(positions, new_faces, None, None)
    positions = v[mask_v]
    normals = None
    if mask_vn is not None and vn is not None:
        normals = vn[mask_vn]
    if uv is not None and len(uv) != len(positions):
        uv = None
    return ObjArrays(positions, new_faces, uv, normals)
