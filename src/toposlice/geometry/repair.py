"""Repairing invalid slices (``load(..., repair=True)``, the CLI's ``--repair``), with GEOS
through shapely.

A slice with a defect (a contour that crosses or runs back over itself, two contours that
cross or overlap) is rebuilt as a whole:

1. each contour is made valid (:func:`shapely.make_valid`, which keeps every part of the
   polygon's area: a figure of eight becomes its two loops);
2. the contours of the slice are combined by the **even-odd rule** (symmetric difference), as
   DICOM RTSTRUCT readers do for the contours of one structure: a contour drawn inside
   another is a hole, two contours that overlap leave their common part empty, and two
   pieces that touch along an edge (two bones in contact) become one;
3. the rings of the result are the slice's new contours (outer boundaries and holes; their
   tree follows by containment).

Each change is reported: the input contour, what was wrong, its area before and after being
made valid, and the slice's material area before and after.
"""

from __future__ import annotations

import numpy as np

from ..io._common import require
from .predicates import signed_area

__all__ = ["repair_slice"]


def _rings(geom) -> list[np.ndarray]:
    """Every ring (exterior and interiors) of the polygons of a geometry, without the closing
    point."""
    out = []
    polys = []
    stack = [geom]
    while stack:
        g = stack.pop()
        if g.is_empty:
            continue
        if g.geom_type == "Polygon":
            polys.append(g)
        elif hasattr(g, "geoms"):
            stack.extend(reversed(list(g.geoms)))
    for p in polys:
        for ring in [p.exterior, *p.interiors]:
            xy = np.asarray(ring.coords, dtype=np.float64)[:-1, :2]
            if len(xy) >= 3 and abs(signed_area(xy)) > 0:
                out.append(xy if signed_area(xy) > 0 else xy[::-1].copy())
    return out


def repair_slice(contours, origin, tol, i, z, repairs=None):
    """A valid version of one slice's contours.

    Parameters
    ----------
    contours : list of (n, 2) float64
        The slice's contours (counter-clockwise).
    origin : list of int
        Input position of each.
    tol : float
        The slice's distance tolerance (points closer than that are one).
    i, z : int, float
        The slice's index and height (for the report).
    repairs : list, optional
        Receives one dict per change.

    Returns
    -------
    (contours, origin)
        The new contours (each ring of the repaired region) and, for each, the input position
        of the contour that contributed most of it.
    """
    shapely = require("shapely", purpose="repairing invalid contours (repair=True, --repair)", extra="repair")
    polys = [shapely.Polygon(c) for c in contours]
    fixed = []
    for c, p, j in zip(contours, polys, origin):
        if p.is_valid:
            fixed.append(p)
            continue
        v = shapely.make_valid(p)
        v = shapely.unary_union([g for g in _polygons(v)]) if not v.is_empty else v
        fixed.append(v)
        if repairs is not None:
            repairs.append({"slice": i, "z": float(z), "contour": int(j), "change": "made valid",
                            "why": shapely.is_valid_reason(p), "area_before": float(abs(signed_area(c))),
                            "area_after": float(v.area)})
    region = None
    for g in fixed:
        region = g if region is None else shapely.symmetric_difference(region, g)
    before = float(sum(g.area for g in fixed))
    if region is None or region.is_empty:
        new = []
    else:
        region = shapely.make_valid(region)
        new = _rings(region)
    # drop rings smaller than the tolerance allows
    new = [c for c in new if abs(signed_area(c)) > tol * max(1.0, float(np.ptp(c, axis=0).max()))]
    new_origin = []
    for c in new:
        ring = shapely.Polygon(c)
        share = [ring.intersection(g).area if ring.intersects(g) else 0.0 for g in fixed]
        new_origin.append(int(origin[int(np.argmax(share))]) if share and max(share) > 0 else int(origin[0]))
    if repairs is not None:
        after = float(region.area) if region is not None and not region.is_empty else 0.0
        repairs.append({"slice": i, "z": float(z), "contour": None, "change": "even-odd rule",
                        "why": f"{len(contours)} contours in, {len(new)} out", "area_before": before,
                        "area_after": after})
    return new, new_origin


def _polygons(g):
    if g.geom_type == "Polygon":
        return [g]
    if hasattr(g, "geoms"):
        return [p for q in g.geoms for p in _polygons(q)]
    return []
