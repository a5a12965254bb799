"""CSL cross-section files (the format of the OReX and Ctr2Suf benchmarks).

Layout (whitespace-separated tokens; blank lines are free)::

    CSLC
    <planes> <labels>
    <plane index> <vertices> <components> A B C D     # the plane A x + B y + C z + D = 0
    x y z                                            # <vertices> lines
    <n>[h<parent>] <label> i_1 ... i_n               # <components> lines: a contour by vertex index

Only parallel planes are supported: every plane's normal must be parallel to the first one's.
The stack's z is the signed distance along that normal; in-plane coordinates are taken in an
orthonormal frame of the plane (x and y themselves when the normal is the z axis). The ``h``
mark of holes is not needed: holes are found by containment.
"""

from __future__ import annotations

import os

import numpy as np

from ..errors import FormatError
from ..stack import ContourStack

__all__ = ["load"]


class _Tokens:
    def __init__(self, text: str, path: str):
        self.lines = text.splitlines()
        self.path = path
        self.line = 0
        self.buf: list[str] = []

    def next_line(self) -> list[str]:
        while self.line < len(self.lines):
            parts = self.lines[self.line].split()
            self.line += 1
            if parts:
                return parts
        raise FormatError(f"{self.path}: unexpected end of file")

    def fail(self, what: str):
        raise FormatError(f"{self.path}, line {self.line}: {what}")


def _frame(n: np.ndarray):
    n = n / np.linalg.norm(n)
    if abs(n[2]) > 1 - 1e-12:
        return np.array([1.0, 0, 0]), np.array([0, 1.0, 0]) * np.sign(n[2]), n
    u = np.cross([0.0, 0.0, 1.0], n)
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    return u, v, n


def load(path, *, plane_tolerance: float | None = None, repair: bool = False) -> ContourStack:
    """Read a CSL file (parallel planes) as a contour stack."""
    from ._common import read_text

    p = os.fspath(path)
    if plane_tolerance is not None:
        from ._common import check_tolerance

        check_tolerance(plane_tolerance, "plane_tolerance")
    try:
        text = read_text(p, what="CSL file")
    except FormatError as e:
        if "not UTF-8" not in str(e):
            raise
        with open(p, encoding="utf-8", errors="replace") as f:
            text = f.read()
    t = _Tokens(text, p)
    head = t.next_line()
    if head[0] != "CSLC":
        t.fail("a CSL file starts with CSLC")
    try:
        counts = [int(v) for v in t.next_line()[:2]]
        n_planes = counts[0]
    except (ValueError, IndexError):
        t.fail("expected '<planes> <labels>'")
    if n_planes < 0 or n_planes > len(t.lines):
        t.fail(f"declares {n_planes} planes, more than the file has lines")
    planes = []
    normal0 = None
    for k in range(n_planes):
        hdr = t.next_line()
        try:
            _, nv, nc = int(hdr[0]), int(hdr[1]), int(hdr[2])
            abcd = np.array([float(v) for v in hdr[3:7]])
        except (ValueError, IndexError):
            t.fail(f"plane {k + 1}: expected '<index> <vertices> <components> A B C D'")
        left = len(t.lines) - t.line
        if nv < 0 or nc < 0 or nv + nc > left:
            t.fail(f"plane {k + 1} declares {nv} vertices and {nc} components, but the file has only {left} "
                   "lines left")
        if len(abcd) != 4 or not np.all(np.isfinite(abcd)) or np.linalg.norm(abcd[:3]) == 0:
            t.fail(f"plane {k + 1}: the plane's normal (A, B, C) is missing or zero")
        verts = np.zeros((nv, 3))
        for i in range(nv):
            row = t.next_line()
            try:
                verts[i] = [float(v) for v in row[:3]]
            except (ValueError, IndexError):
                t.fail(f"plane {k + 1}: vertex {i} must be 'x y z'")
        comps = []
        for c in range(nc):
            row = t.next_line()
            try:
                n = int(row[0].split("h")[0])
                idx = [int(v) for v in row[2:2 + n]]
            except (ValueError, IndexError):
                t.fail(f"plane {k + 1}: component {c} must be '<n>[h<parent>] <label> i_1 ... i_n'")
            if len(idx) != n or any(i < 0 or i >= nv for i in idx):
                t.fail(f"plane {k + 1}: component {c} lists vertex indices outside 0..{nv - 1} or too few")
            comps.append(idx)
        n = abcd[:3] / np.linalg.norm(abcd[:3])
        d = abcd[3] / np.linalg.norm(abcd[:3])
        if normal0 is None:
            normal0 = n
        elif abs(abs(float(np.dot(n, normal0))) - 1.0) > 1e-9:
            raise FormatError(f"{p}: plane {k + 1} is not parallel to plane 1 (normals {n.round(6).tolist()} "
                              f"and {normal0.round(6).tolist()}); only parallel planes are supported")
        if np.dot(n, normal0) < 0:
            n, d = -n, -d
        planes.append((-d, verts, comps))
    if normal0 is None:
        return ContourStack.from_slices([], units="", source={"path": p, "format": "csl"})
    u, v, nrm = _frame(normal0)
    slices = []
    tol = plane_tolerance if plane_tolerance is not None else 1e-6 * max(1.0, float(np.abs([pl[0] for pl in planes]).max()))
    for k, (z, verts, comps) in enumerate(planes):
        if len(verts) and np.abs(verts @ nrm - z).max() > tol:
            j = int(np.argmax(np.abs(verts @ nrm - z)))
            raise FormatError(f"{p}: plane {k + 1}: vertex {j} is {abs(verts[j] @ nrm - z):.3g} off its plane")
        uv = np.stack([verts @ u, verts @ v], axis=1) if len(verts) else np.zeros((0, 2))
        slices.append((float(z), [uv[idx] for idx in comps]))
    return ContourStack.from_slices(slices, units="", source={"path": p, "format": "csl",
                                    "normal": nrm.tolist()}, split_keyholes=True, repair=repair)
