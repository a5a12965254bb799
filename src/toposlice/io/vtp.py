"""VTK XML PolyData (``.vtp``) planar contours, and multiblock files (``.vtm``) of them.

As SlicerRT writes planar contours: one line (or polyline) cell per contour, all points of a
cell in one axial plane. Cells are grouped into slices by z within ``z_tolerance``. Arrays may
be ``ascii`` or ``binary`` (base64, optionally zlib-compressed, UInt32 or UInt64 headers);
``appended`` data is supported for raw and base64 encodings.

A ``.vtm`` holds several structures (one ``.vtp`` each); choose one with ``structure=`` (its
``Segment_Name`` or its block index).
"""

from __future__ import annotations

import base64
import os
import struct
import xml.etree.ElementTree as ET
import zlib

import numpy as np

from ..errors import ContourError, FormatError, LimitError
from ..limits import MAX_INFLATED_BYTES, MAX_POINTS
from ..stack import ContourStack
from ._common import StructureInfo, check_tolerance, group_by_height, inside_folder

__all__ = ["load", "list_structures", "read_polydata"]

_TYPES = {
    "Int8": "i1", "UInt8": "u1", "Int16": "<i2", "UInt16": "<u2", "Int32": "<i4", "UInt32": "<u4",
    "Int64": "<i8", "UInt64": "<u8", "Float32": "<f4", "Float64": "<f8", "String": "u1", "Char": "u1",
}


class _Decoder:
    def __init__(self, root: ET.Element, path: str):
        self.path = path
        if root.get("byte_order", "LittleEndian") != "LittleEndian":
            raise FormatError(f"{path}: big-endian VTK files are not supported")
        self.header = "<u8" if root.get("header_type", "UInt32") == "UInt64" else "<u4"
        self.hsize = np.dtype(self.header).itemsize
        self.compressed = root.get("compressor") is not None
        self.inflated = 0
        if self.compressed and "ZLib" not in root.get("compressor", ""):
            raise FormatError(f"{path}: compressor {root.get('compressor')} is not supported (only zlib)")
        app = root.find("AppendedData")
        self.appended = None
        if app is not None:
            raw = (app.text or "")
            i = raw.find("_")
            body = raw[i + 1:] if i >= 0 else raw
            self.appended = (app.get("encoding", "raw"), body)

    def _blocks(self, data: bytes) -> bytes:
        """Decode a (possibly compressed) binary block with its header."""
        fmt = "Q" if self.hsize == 8 else "I"
        if not self.compressed:
            (n,) = struct.unpack_from("<" + fmt, data, 0)
            return data[self.hsize:self.hsize + n]
        nb, _, _ = struct.unpack_from("<3" + fmt, data, 0)
        sizes = struct.unpack_from(f"<{nb}{fmt}", data, 3 * self.hsize)
        pos = (3 + nb) * self.hsize
        out = []
        for s in sizes:
            out.append(self._inflate(data[pos:pos + s]))
            pos += s
        return b"".join(out)

    def _inflate(self, block: bytes) -> bytes:
        """zlib-inflate one block, refusing to grow past MAX_INFLATED_BYTES in all."""
        d = zlib.decompressobj()
        room = MAX_INFLATED_BYTES - self.inflated
        out = d.decompress(block, room + 1)
        if len(out) > room or d.unconsumed_tail:
            raise LimitError(f"{self.path}: compressed data inflates past {MAX_INFLATED_BYTES / 2**30:g} GiB "
                             "(toposlice.limits.MAX_INFLATED_BYTES)", limit="MAX_INFLATED_BYTES")
        self.inflated += len(out)
        return out

    def _binary_inline(self, text: str) -> bytes:
        text = "".join(text.split())
        if not self.compressed:
            return self._blocks(base64.b64decode(text))
        # header and data are base64-encoded separately
        fmt = "Q" if self.hsize == 8 else "I"
        first = base64.b64decode(text[:_b64len(3 * self.hsize)])
        nb = struct.unpack_from("<" + fmt, first, 0)[0]
        hlen = _b64len((3 + nb) * self.hsize)
        head = base64.b64decode(text[:hlen])
        sizes = struct.unpack_from(f"<{nb}{fmt}", head, 3 * self.hsize)
        body = base64.b64decode(text[hlen:])
        out, pos = [], 0
        for s in sizes:
            out.append(self._inflate(body[pos:pos + s]))
            pos += s
        return b"".join(out)

    def array(self, el: ET.Element) -> np.ndarray:
        typ = el.get("type")
        if typ not in _TYPES:
            raise FormatError(f"{self.path}: data array {el.get('Name')!r} has unsupported type {typ}")
        dt = np.dtype(_TYPES[typ])
        fmt = el.get("format", "ascii")
        try:
            if fmt == "ascii":
                return np.array((el.text or "").split(), dtype=dt)
            if fmt == "binary":
                return np.frombuffer(self._binary_inline(el.text or ""), dtype=dt)
            if fmt == "appended":
                if self.appended is None:
                    raise FormatError(f"{self.path}: appended array without AppendedData")
                enc, body = self.appended
                off = int(el.get("offset", "0"))
                if enc == "base64":
                    raise FormatError(f"{self.path}: base64-encoded appended data is not supported")
                raw = body.encode("latin-1")[off:]
                return np.frombuffer(self._blocks(raw), dtype=dt)
        except (ValueError, zlib.error, struct.error, base64.binascii.Error) as e:
            raise FormatError(f"{self.path}: cannot decode data array {el.get('Name')!r}: {e}") from None
        raise FormatError(f"{self.path}: data array format {fmt!r} is not supported")


def _b64len(nbytes: int) -> int:
    return 4 * ((nbytes + 2) // 3)


def _parse(path: str) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        raise FormatError(f"{path}: not a readable VTK XML file: {e}") from None


def read_polydata(path) -> tuple[np.ndarray, list[np.ndarray], dict]:
    """Points (n, 3), the point indices of every line cell, and string field data."""
    p = os.fspath(path)
    root = _parse(p)
    if root.get("type") != "PolyData":
        raise FormatError(f"{p}: a VTK {root.get('type')} file, not PolyData")
    dec = _Decoder(root, p)
    fields = {}
    fd = root.find("PolyData/FieldData")
    if fd is not None:
        for a in fd:
            if a.get("type") == "String":
                raw = dec.array(a).tobytes()
                fields[a.get("Name")] = raw.split(b"\0")[0].decode("utf-8", errors="replace")
    points, cells = [], []
    base = 0
    for piece in root.findall("PolyData/Piece"):
        try:
            npts = int(piece.get("NumberOfPoints", "0"))
        except ValueError:
            raise FormatError(f"{p}: NumberOfPoints is not an integer") from None
        if npts < 0 or base + npts > MAX_POINTS:
            raise LimitError(f"{p}: declares {npts} points, more than the limit of {MAX_POINTS} "
                             "(toposlice.limits.MAX_POINTS)", limit="MAX_POINTS")
        pts_el = piece.find("Points/DataArray")
        pts = dec.array(pts_el).astype(np.float64).reshape(-1, int(pts_el.get("NumberOfComponents", "3"))) \
            if pts_el is not None else np.zeros((0, 3))
        if len(pts) != npts:
            raise FormatError(f"{p}: a piece declares {npts} points but holds {len(pts)}")
        if int(piece.get("NumberOfPolys", "0")) or int(piece.get("NumberOfStrips", "0")):
            raise FormatError(f"{p}: holds polygons or strips (a surface); planar contours are line cells")
        lines = piece.find("Lines")
        if lines is not None:
            arrs = {a.get("Name"): dec.array(a) for a in lines.findall("DataArray")}
            conn, offs = arrs.get("connectivity"), arrs.get("offsets")
            if conn is None or offs is None:
                raise FormatError(f"{p}: Lines without connectivity and offsets")
            start = 0
            for end in offs.astype(np.int64):
                if end < start or end > len(conn):
                    raise FormatError(f"{p}: line offsets out of range")
                cells.append(conn[start:end].astype(np.int64) + base)
                start = end
        points.append(pts)
        base += npts
    pts = np.vstack(points) if points else np.zeros((0, 3))
    return pts, cells, fields


def _blocks_of(path: str, allow_external: bool = False):
    root = _parse(path)
    if root.get("type") != "vtkMultiBlockDataSet":
        raise FormatError(f"{path}: not a vtkMultiBlockDataSet")
    here = os.path.dirname(path)
    out = []
    for ds in root.iter("DataSet"):
        f = ds.get("file")
        if not f:
            continue
        if not allow_external and (os.path.isabs(f) or not inside_folder(path, f)):
            raise FormatError(f"{path}: block {ds.get('index')} names {f!r}, outside the .vtm's own folder; "
                              "refused (allow_external=True to read it)")
        cand = os.path.join(here, f)
        if not os.path.exists(cand):
            cand = os.path.join(here, os.path.basename(f))
        if not os.path.exists(cand):
            raise FormatError(f"{path}: block {ds.get('index')} refers to {f}, which is missing")
        out.append((int(ds.get("index", len(out))), cand))
    return out


def list_structures(path, *, allow_external: bool = False) -> list[StructureInfo]:
    """The structures of a ``.vtm`` (or the one of a ``.vtp``)."""
    p = os.fspath(path)
    files = _blocks_of(p, allow_external) if p.lower().endswith(".vtm") else [(0, p)]
    out = []
    for idx, f in files:
        pts, cells, fields = read_polydata(f)
        zs = {round(float(np.median(pts[c, 2])), 2) for c in cells if len(c)}
        out.append(StructureInfo(number=idx, name=fields.get("Segment_Name", os.path.basename(f)),
                                 slices=len(zs), contours=len(cells)))
    return out


def load(path, *, structure=None, z_tolerance: float = 0.01, repair: bool = False,
         allow_external: bool = False) -> ContourStack:
    """Read planar contours from a ``.vtp`` (or one structure of a ``.vtm``).

    A ``.vtm`` may name only files in its own folder or below it (``allow_external=True``
    lifts that); XML entities are never expanded from outside the file.
    """
    p = os.fspath(path)
    check_tolerance(z_tolerance, "z_tolerance")
    if p.lower().endswith(".vtm"):
        blocks = _blocks_of(p, allow_external)
        infos = list_structures(p, allow_external=allow_external)
        listing = ", ".join(f"{i.number} {i.name!r}" for i in infos)
        if structure is None:
            if len(blocks) != 1:
                raise FormatError(f"{p}: holds {len(blocks)} structures; choose one with structure=NAME or NUMBER: {listing}")
            chosen = blocks[0][1]
        else:
            match = [f for (i, f), info in zip(blocks, infos)
                     if info.name == str(structure) or (str(structure).isdigit() and i == int(structure))]
            if not match:
                match = [f for (i, f), info in zip(blocks, infos) if info.name.lower() == str(structure).lower()]
            if not match:
                raise FormatError(f"{p}: no structure {structure!r}; the structures are: {listing}")
            chosen = match[0]
        return load(chosen, z_tolerance=z_tolerance, repair=repair)
    pts, cells, fields = read_polydata(p)
    name = fields.get("Segment_Name")
    planar = []
    for k, c in enumerate(cells):
        if len(c) == 0:
            continue
        if c.max() >= len(pts) or c.min() < 0:
            raise FormatError(f"{p}: line cell {k} refers to a point that does not exist")
        xyz = pts[c]
        if len(xyz) > 1 and np.array_equal(xyz[0], xyz[-1]):
            xyz = xyz[:-1]
        spread = float(np.ptp(xyz[:, 2]))
        if spread > z_tolerance:
            raise ContourError(f"{p}: line cell {k} is not in an axial plane (z spreads {spread:.3g} mm)", path=p)
        planar.append((float(np.median(xyz[:, 2])), (k, xyz)))
    slices, labels = [], []
    for z, group in group_by_height(planar, z_tolerance):
        slices.append((z, [xyz[:, :2] for _, xyz in group]))
        labels.append([f"line cell {k}" for k, _ in group])
    src = {"path": p, "format": "vtp"}
    if name:
        src["structure"] = name
    return ContourStack.from_slices(slices, units="mm", source=src, split_keyholes=True, labels=labels, repair=repair)
