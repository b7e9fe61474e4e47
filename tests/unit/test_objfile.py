"""renderer/objfile.py gives exactly trimesh's mesh (DESIGN §4's vertex split): every OBJ in
shared/assets, the test meshes, the job's sphere and the edge cases, loaded through
``mesh_from_bytes`` with the fast reader and with trimesh alone — equal arrays in the same
order, or the same error; and the files the fast reader is for do take it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from renderer import objfile
from renderer.meshes import Mesh, builtin_mesh, mesh_from_bytes
from schemas import DEFAULT_LIMITS, SceneError
from schemas.mesh import BuiltinMesh

TRI = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n"
UV = b"vt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n"
VN = b"vn 0 0 1\nvn 0 0 -1\nvn 0 1 0\n"

# (name, bytes, whether the fast reader takes it)
CASES: list[tuple[str, bytes, bool]] = [
    ("positions only", TRI + b"f 1 2 3\nf 2 4 3\n", True),
    ("test_generate_uvs", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n", True),
    (
        "a tetrahedron",
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
        True,
    ),
    ("v/vt, a seam", TRI + UV + b"f 1/1 2/2 3/3\nf 2/4 4/2 3/1\n", True),
    ("v//vn", TRI + VN + b"f 1//1 2//2 3//1\nf 2//3 4//1 3//2\n", True),
    (
        "v/vt/vn",
        TRI + UV + VN + b"f 1/1/1 2/2/2 3/3/1\nf 2/4/3 4/2/1 3/1/1\nf 1/2/2 2/2/2 4/4/3\n",
        True,
    ),
    ("negative indices", TRI + b"f -4 -3 -2\nf -3 -1 -2\n", True),
    ("unreferenced vertices", TRI + b"v 5 5 5\nf 1 2 4\n", True),
    ("vertex colours", b"v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n", True),
    (
        "w and uvw",
        b"v 0 0 0 1\nv 1 0 0 1\nv 0 1 0 1\nvt 0 0 0\nvt 1 0 0\nvt 0 1 0\nf 1/1 2/2 3/3\n",
        True,
    ),
    (
        "a header, o, g, s",
        b"# made by hand\n\no thing\n" + TRI + UV + b"g part\ns 1\n"
        b"f 1/1 2/2 3/3\nf 2/2 4/4 3/3\n\n",
        True,
    ),
    ("spaces and no last newline", b"  v 0 0 0\nv 1  0 0 \nv 0 1 0\nf 1 2 3  ", True),
    ("exponents", b"v 1e-3 2.5E+2 -0\nv 1 0 0\nv 0 1e1 0\nf 1 2 3\n", True),
    ("vt missing", TRI + b"vt 0 0\nf 1/1 2/2 3/3\n", False),
    ("a comment among the faces", TRI + b"f 1 2 3\n# two\nf 2 4 3\n", False),
    ("quads", TRI + b"f 1 2 4 3\n", False),
    ("mixed faces", TRI + b"f 1 2 3\nf 1 2 4 3\n", False),
    ("uneven faces, 9 numbers", TRI + b"f 1 2 3\nf 1 2 4 3\nf 2 4\n", False),
    ("crlf", TRI.replace(b"\n", b"\r\n") + b"f 1 2 3\r\n", False),
    ("an inline comment", TRI + b"f 1 2 3 # the first\n", False),
    (
        "one material",
        b"mtllib a.mtl\nusemtl a\n" + TRI + UV + b"f 1/1 2/2 3/3\nf 2/2 4/4 3/3\n",
        True,
    ),
    ("one material after the vertices", b"mtllib a.mtl\n" + TRI + b"usemtl a\nf 1 2 3\n", True),
    ("materials", b"mtllib a.mtl\n" + TRI + b"usemtl a\nf 1 2 3\nusemtl b\nf 2 4 3\n", False),
    ("two materials apart", b"usemtl a\n" + TRI + b"usemtl b\nf 1 2 3\nf 2 4 3\n", False),
    ("odd exponent", b"v 1+e3 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", False),
    ("an index out of range", TRI + b"f 1 2 9\n", False),
    ("no faces", TRI, False),
    ("a truncated face", b"v 0 0 0\nv 1 0 0\nf 1 2", False),
    ("not an OBJ", b"\x00\x01binary", False),
    ("a UTF-8 comment", "# café\n".encode() + TRI + b"f 1 2 3\n", False),
    ("a separator at the end", TRI + b"f 1 2 3\n\x1c", False),
]


def sphere_obj(subdivisions: int) -> bytes:
    """The job's inline OBJ (bench/peers.py): trimesh's export of the builtin sphere."""
    import trimesh

    m = builtin_mesh(BuiltinMesh(builtin="sphere", subdivisions=subdivisions))
    tm = trimesh.Trimesh(
        m.positions, m.indices, vertex_normals=m.normals,
        visual=trimesh.visual.TextureVisuals(uv=m.uvs), process=False,
    )  # fmt: skip
    text = trimesh.exchange.obj.export_obj(tm, include_normals=True, include_texture=True)
    return str(text).encode()


def load(data: bytes, fast: bool) -> Mesh | tuple[str, str]:
    try:
        return mesh_from_bytes(data, "obj", "/mesh/data", DEFAULT_LIMITS, fast_obj=fast)
    except SceneError as e:
        return e.errors[0].pointer, e.errors[0].message


def assert_same(data: bytes) -> None:
    fast, slow = load(data, True), load(data, False)
    if isinstance(slow, tuple) or isinstance(fast, tuple):
        assert fast == slow
        return
    assert fast.normals_computed == slow.normals_computed
    for name in ("positions", "normals", "uvs", "indices"):
        a, b = getattr(fast, name), getattr(slow, name)
        assert (a is None) == (b is None), name
        if a is not None:
            assert a.dtype == b.dtype and a.shape == b.shape, name
            assert np.array_equal(a, b), name  # bit for bit, in the same order


@pytest.mark.parametrize(("name", "data", "fast"), CASES, ids=[c[0] for c in CASES])
def test_the_edge_cases(name: str, data: bytes, fast: bool) -> None:
    assert (objfile.read(data) is not None) == fast
    assert_same(data)


@pytest.mark.parametrize("subdivisions", [1, 3, 12])
def test_the_jobs_sphere(subdivisions: int) -> None:
    data = sphere_obj(subdivisions)
    assert objfile.read(data) is not None
    assert_same(data)


@pytest.mark.parametrize(
    ("name", "fast"),
    [("fandisk", True), ("spot", True), ("stanford-bunny", True), ("suzanne", False),
     ("teapot", True)],
)  # fmt: skip
def test_every_asset(assets: Path, name: str, fast: bool) -> None:
    data = (assets / "meshes" / f"{name}.obj").read_bytes()
    assert (objfile.read(data) is not None) == fast
    assert_same(data)


def test_every_asset_is_listed(assets: Path) -> None:
    names = {p.stem for p in (assets / "meshes").glob("*.obj")}
    assert names == {"fandisk", "spot", "stanford-bunny", "suzanne", "teapot"}


def test_the_split_keeps_trimeshs_order_with_large_indices() -> None:
    """v/vt/vn indices past 2²⁰ take trimesh's other hash (rows viewed as bytes)."""
    n = (1 << 20) + 8
    v = b"v 0 0 0\n" * n
    vt = b"vt 0 0\nvt 1 0\nvt 0 1\n"
    vn = b"vn 0 0 1\nvn 0 1 0\n"
    f = b"f %d/1/1 %d/2/2 1/3/1\nf %d/2/1 2/3/2 1/1/1\nf %d/3/2 %d/1/1 2/3/2\n" % (
        n, n - 1, n, n - 1, n
    )  # fmt: skip
    assert objfile.read(v + vt + vn + f) is not None
    assert_same(v + vt + vn + f)
