"""Shared pieces of the readers."""

from __future__ import annotations

import contextlib
import errno
import importlib
import os
import tempfile
from dataclasses import dataclass

import numpy as np

from ..errors import FormatError, LimitError, MissingDependencyError, ToposliceError


@dataclass(frozen=True)
class StructureInfo:
    """One structure of a multi-structure file."""

    number: int
    name: str
    slices: int
    contours: int
    kinds: tuple[str, ...] = ()


def require(module: str, *, purpose: str, extra: str):
    """Import an optional dependency or raise a clear error."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingDependencyError(
            f"{purpose} needs the package '{module.split('.')[0]}': pip install 'toposlice[{extra}]'"
        ) from None


def group_by_height(items, tol: float):
    """Group (z, payload) items into slices whose heights lie within ``tol`` of each other.

    Returns a list of (z, payloads) sorted by z; z is the median of the group.
    """
    items = sorted(items, key=lambda t: t[0])
    groups: list[list] = []
    for z, payload in items:
        if groups and z - groups[-1][-1][0] <= tol:
            groups[-1].append((z, payload))
        else:
            groups.append([(z, payload)])
    return [(_median([z for z, _ in g]), [p for _, p in g]) for g in groups]


def _median(zs) -> float:
    """``np.median(zs)``, without its overhead when all are equal (one plane's contours)."""
    return float(zs[0]) if min(zs) == max(zs) else float(np.median(zs))


def check_tolerance(v, name: str) -> None:
    """A tolerance must be a non-negative finite number (NaN is never "no check")."""
    import math

    from ..errors import ArgumentError

    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) or not math.isfinite(v) or v < 0:
        raise ArgumentError(f"{name} must be a non-negative number, got {v!r}")


def read_text(path, *, what: str = "file", limit: int | None = None) -> str:
    """A text file read whole as UTF-8, refused past ``limit`` bytes (read in chunks, so an
    endless stream is refused after ``limit`` bytes) or when it is not UTF-8."""
    from ..limits import MAX_TEXT_BYTES

    p = os.fspath(path)
    limit = MAX_TEXT_BYTES if limit is None else limit
    chunks, n = [], 0
    try:
        with open(p, "rb") as f:
            while True:
                b = f.read(1 << 20)
                if not b:
                    break
                n += len(b)
                if n > limit:
                    raise LimitError(f"{p}: more than {limit} bytes; a {what} is read whole and is limited to "
                                     f"{limit // 2**20} MiB (toposlice.limits.MAX_TEXT_BYTES)",
                                     limit="MAX_TEXT_BYTES")
                chunks.append(b)
    except OSError as e:
        raise FormatError(f"{p}: cannot read: {e.strerror or e}") from None
    try:
        return b"".join(chunks).decode("utf-8")
    except UnicodeDecodeError as e:
        raise FormatError(f"{p}: not UTF-8 text (byte {e.start}); a {what} is UTF-8 JSON") from None


def inside_folder(base_file: str, target: str) -> bool:
    """Whether ``target`` (a path named inside ``base_file``) lies in ``base_file``'s folder or
    below it, once symbolic links and ``..`` are resolved."""
    here = os.path.realpath(os.path.dirname(os.path.abspath(base_file)))
    there = os.path.realpath(os.path.join(here, target))
    return os.path.commonpath([here, there]) == here


#: Extensions that each kind of output may have.
OUTPUT_KINDS = {
    "mesh": (".stl", ".obj", ".ply", ".vtp"),
    "json": (".json",),
    "mask": (".nii", ".nii.gz", ".nrrd", ".mha"),
}


def check_output(path, kind: str, *, inputs=(), option: str = "-o") -> str:
    """Check an output path before any work: known extension for ``kind``, an existing and
    writable directory, not a directory itself, not one of the ``inputs``."""
    p = os.fspath(path)
    exts = OUTPUT_KINDS[kind]
    if not p.lower().endswith(exts):
        raise ToposliceError(f"{option} {p}: the output must end in {', '.join(exts)}")
    if os.path.isdir(p):
        raise ToposliceError(f"{option} {p}: is a directory; give a file name")
    folder = os.path.dirname(os.path.abspath(p))
    if not os.path.isdir(folder):
        raise ToposliceError(f"{option} {p}: the directory {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ToposliceError(f"{option} {p}: the directory {folder} is not writable")
    if os.path.exists(p) and not os.access(p, os.W_OK):
        raise ToposliceError(f"{option} {p}: the file exists and is not writable")
    for q in inputs:
        if q is not None and os.path.exists(p) and os.path.exists(q) and os.path.samefile(p, q):
            raise ToposliceError(f"{option} {p}: is the input file; choose another output")
    return p


@contextlib.contextmanager
def atomic_output(path, mode: str = "wb"):
    """Write ``path`` atomically: into a temporary file in the same directory, renamed over
    ``path`` only when the block ends without an error (a failed write leaves nothing).
    Yields the open file; a full disk or any other OS error names ``path``."""
    with atomic_path(path) as tmp, open(tmp, mode) as f:
        yield f
        f.flush()
        os.fsync(f.fileno())


@contextlib.contextmanager
def atomic_path(path):
    """Like :func:`atomic_output` for writers that take a file name (nibabel): yields a
    temporary path with the same extension, renamed over ``path`` at the end."""
    p = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(p))
    try:
        fd, tmp = tempfile.mkstemp(prefix=".toposlice-", suffix="".join(_suffixes(p)), dir=folder)
        os.close(fd)
    except OSError as e:
        raise ToposliceError(f"{p}: cannot write: {e.strerror or e}") from None
    try:
        yield tmp
        os.replace(tmp, p)
    except OSError as e:
        _unlink(tmp)
        why = "the disk is full" if e.errno == errno.ENOSPC else (e.strerror or str(e))
        raise ToposliceError(f"{p}: cannot write: {why}") from None
    except BaseException:
        _unlink(tmp)
        raise


def _suffixes(p: str) -> list[str]:
    low = p.lower()
    return [".nii.gz"] if low.endswith(".nii.gz") else [os.path.splitext(p)[1]]


def _unlink(p: str) -> None:
    with contextlib.suppress(OSError):
        os.unlink(p)
