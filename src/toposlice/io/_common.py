"""Shared pieces of the readers."""

from __future__ import annotations

import importlib
from dataclasses import dataclass

import numpy as np

from ..errors import MissingDependencyError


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
    return [(float(np.median([z for z, _ in g])), [p for _, p in g]) for g in groups]
