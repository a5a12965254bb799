"""Writing triangle meshes: STL (binary), OBJ and PLY (binary), chosen by extension."""

from __future__ import annotations

import os

import numpy as np

from ..errors import FormatError
from ._common import atomic_output

__all__ = ["write_mesh", "MESH_FORMATS"]

MESH_FORMATS = (".stl", ".obj", ".ply")


def write_mesh(path, vertices, faces) -> None:
    """Write a mesh atomically (a temporary file in the same directory, then renamed); the
    format follows the extension (.stl, .obj, .ply).

    Parameters
    ----------
    vertices : (V, 3) float64
    faces : (F, 3) int
    """
    p = os.fspath(path)
    ext = os.path.splitext(p)[1].lower()
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    if ext == ".stl":
        tri = v[f]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        norm = np.linalg.norm(n, axis=1, keepdims=True)
        n = np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)
        rec = np.zeros(len(f), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
        rec["n"], rec["v"] = n, tri
        with atomic_output(p, "wb") as fh:
            fh.write(b"toposlice binary STL".ljust(80, b" "))
            fh.write(np.uint32(len(f)).tobytes())
            fh.write(rec.tobytes())
    elif ext == ".obj":
        with atomic_output(p, "w") as fh:
            fh.write("# toposlice\n")
            np.savetxt(fh, v, fmt="v %.9g %.9g %.9g")
            np.savetxt(fh, f + 1, fmt="f %d %d %d")
    elif ext == ".ply":
        with atomic_output(p, "wb") as fh:
            fh.write((f"ply\nformat binary_little_endian 1.0\ncomment toposlice\nelement vertex {len(v)}\n"
                      "property double x\nproperty double y\nproperty double z\n"
                      f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n").encode())
            fh.write(v.astype("<f8").tobytes())
            rec = np.zeros(len(f), dtype=[("n", "u1"), ("i", "<i4", 3)])
            rec["n"], rec["i"] = 3, f
            fh.write(rec.tobytes())
    else:
        raise FormatError(f"{p}: unknown mesh format; use one of {', '.join(MESH_FORMATS)}")
