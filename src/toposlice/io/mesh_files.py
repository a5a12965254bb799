"""Writing triangle meshes, chosen by extension: STL (binary), OBJ, PLY (binary) and VTK
PolyData (.vtp, binary).

Every format stores the coordinates as float32 (STL can hold nothing else), so the mesh a
reader of any of these files sees is the one :class:`~toposlice.mesh.check.MeshReport`
describes: its checks are made on the float32-rounded mesh. OBJ, PLY and VTP carry
per-vertex normals too (:func:`vertex_normals`); STL carries a normal per face.
"""

from __future__ import annotations

import base64
import os

import numpy as np

from ..errors import FormatError
from ._common import atomic_output

__all__ = ["write_mesh", "vertex_normals", "face_normals", "MESH_FORMATS"]

MESH_FORMATS = (".stl", ".obj", ".ply", ".vtp")


def face_normals(vertices, faces) -> np.ndarray:
    """(F, 3) float64: unit normals of the faces (zero for a face of zero area), outward for
    an outward-oriented mesh (counter-clockwise seen from outside)."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)


def vertex_normals(vertices, faces) -> np.ndarray:
    """(V, 3) float64: unit normals of the vertices, the mean of their faces' normals weighted
    by each face's angle at the vertex (independent of how a region is triangulated); zero
    for a vertex that no face uses.

    Examples
    --------
    >>> import numpy as np
    >>> v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    >>> f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    >>> np.round(vertex_normals(v, f)[0], 3).tolist()  # the corner at the origin
    [-0.577, -0.577, -0.577]
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    fn = face_normals(v, f)
    out = np.zeros((len(v), 3))
    tri = v[f]
    for c in range(3):
        a = tri[:, (c + 1) % 3] - tri[:, c]
        b = tri[:, (c + 2) % 3] - tri[:, c]
        na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
        cos = np.einsum("ij,ij->i", a, b) / np.maximum(na * nb, 1e-300)
        w = np.arccos(np.clip(cos, -1.0, 1.0))
        for k in range(3):
            out[:, k] += np.bincount(f[:, c], weights=w * fn[:, k], minlength=len(v))
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    return np.divide(out, norm, out=np.zeros_like(out), where=norm > 0)


def write_mesh(path, vertices, faces, *, normals: bool = True) -> None:
    """Write a mesh atomically (a temporary file in the same directory, then renamed); the
    format follows the extension (.stl, .obj, .ply, .vtp).

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int
        Outward: counter-clockwise seen from outside.
    normals : bool
        Write per-vertex normals (OBJ, PLY, VTP); STL always has its face normals.

    Notes
    -----
    Coordinates are written as float32 in every format (OBJ with 9 significant digits, which
    read back as the same float32).
    """
    p = os.fspath(path)
    ext = os.path.splitext(p)[1].lower()
    if ext not in MESH_FORMATS:
        raise FormatError(f"{p}: unknown mesh format; use one of {', '.join(MESH_FORMATS)}")
    v = np.ascontiguousarray(vertices, dtype=np.float64).reshape(-1, 3)
    f = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
    v32 = v.astype(np.float32)
    if ext == ".stl":
        rec = np.zeros(len(f), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
        rec["n"], rec["v"] = face_normals(v32, f), v32[f]
        with atomic_output(p, "wb") as fh:
            fh.write(b"toposlice binary STL".ljust(80, b" "))
            fh.write(np.uint32(len(f)).tobytes())
            fh.write(rec.tobytes())
        return
    vn = vertex_normals(v32, f).astype(np.float32) if normals else None
    if ext == ".obj":
        with atomic_output(p, "w") as fh:
            fh.write("# toposlice\n")
            np.savetxt(fh, v32.astype(np.float64), fmt="v %.9g %.9g %.9g")
            if vn is not None:
                np.savetxt(fh, vn.astype(np.float64), fmt="vn %.7g %.7g %.7g")
                g = np.repeat(f + 1, 2, axis=1)
                np.savetxt(fh, g, fmt="f %d//%d %d//%d %d//%d")
            else:
                np.savetxt(fh, f + 1, fmt="f %d %d %d")
    elif ext == ".ply":
        props = "property float x\nproperty float y\nproperty float z\n"
        if vn is not None:
            props += "property float nx\nproperty float ny\nproperty float nz\n"
        with atomic_output(p, "wb") as fh:
            fh.write((f"ply\nformat binary_little_endian 1.0\ncomment toposlice\nelement vertex {len(v)}\n{props}"
                      f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n").encode())
            fh.write((np.hstack([v32, vn]) if vn is not None else v32).astype("<f4").tobytes())
            rec = np.zeros(len(f), dtype=[("n", "u1"), ("i", "<i4", 3)])
            rec["n"], rec["i"] = 3, f
            fh.write(rec.tobytes())
    else:
        _write_vtp(p, v32, f, vn)


def _b64(a: np.ndarray) -> str:
    """A VTK XML inline binary block: base64 of a UInt64 byte count, then the bytes."""
    raw = np.ascontiguousarray(a).tobytes()
    return base64.b64encode(np.uint64(len(raw)).tobytes() + raw).decode("ascii")


def _write_vtp(p: str, v32: np.ndarray, f: np.ndarray, vn) -> None:
    normals = "" if vn is None else (
        '   <PointData Normals="Normals">\n'
        '    <DataArray type="Float32" Name="Normals" NumberOfComponents="3" format="binary">'
        f"{_b64(vn.astype('<f4'))}</DataArray>\n   </PointData>\n")
    doc = ('<?xml version="1.0"?>\n'
           '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n'
           ' <PolyData>\n'
           f'  <Piece NumberOfPoints="{len(v32)}" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" '
           f'NumberOfPolys="{len(f)}">\n'
           f"{normals}"
           '   <Points>\n'
           f'    <DataArray type="Float32" NumberOfComponents="3" format="binary">{_b64(v32.astype("<f4"))}'
           '</DataArray>\n   </Points>\n'
           '   <Polys>\n'
           f'    <DataArray type="Int64" Name="connectivity" format="binary">{_b64(f.astype("<i8").reshape(-1))}'
           '</DataArray>\n'
           f'    <DataArray type="Int64" Name="offsets" format="binary">'
           f'{_b64(3 * np.arange(1, len(f) + 1, dtype="<i8"))}</DataArray>\n'
           '   </Polys>\n  </Piece>\n </PolyData>\n</VTKFile>\n')
    with atomic_output(p, "w") as fh:
        fh.write(doc)
