"""The embedded demo: samples the project generates itself (no download), reconstructed.

- ``"branch"``: a tube that branches in two (a Y), 16 slices: one contour, then two.
- ``"ring"``: a ring (a torus) cut upright, 12 slices: one contour, then two, then one: genus 1.
- ``"hollow"``: a thick-walled cup cut flat, 10 slices: discs, then rings (a contour with a
  hole, nested at depth 2).
"""

from __future__ import annotations

import numpy as np

from .stack import ContourStack

__all__ = ["sample_stacks"]


def _circle(cx, cy, r, n=48):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[cx + r * np.cos(t), cy + r * np.sin(t)]


def sample_stacks() -> dict:
    """The demo's contour stacks (units: mm)."""
    out = {}
    zs = np.linspace(0, 30, 16)
    out["branch"] = ContourStack.from_slices(
        [(z, [_circle(0, 0, 4)] if z < 14 else [_circle(-3.5 - (z - 14) * 0.8, 0, 3), _circle(3.5 + (z - 14) * 0.8, 0, 3)])
         for z in zs], source={"sample": "branch"})
    R, r = 12.0, 4.0
    slices = []
    for x in np.linspace(-R - r + 0.6, R + r - 0.6, 12):
        # the torus (sqrt(x^2+y^2) - R)^2 + z^2 = r^2 cut by the plane x = const, in (y, z)
        ys, zz = np.meshgrid(np.linspace(-R - r, R + r, 241), np.linspace(-r, r, 81))
        inside = (np.sqrt(x * x + ys * ys) - R) ** 2 + zz ** 2 < r * r
        cols = inside.any(axis=0)
        runs, start = [], None
        for k, c in enumerate(list(cols) + [False]):
            if c and start is None:
                start = k
            elif not c and start is not None:
                runs.append((start, k - 1))
                start = None
        contours = []
        for a, b in runs:
            yc = 0.5 * (ys[0, a] + ys[0, b])
            ry = max(0.5 * (ys[0, b] - ys[0, a]), 0.5)
            contours.append(np.c_[yc + ry * np.cos(np.linspace(0, 2 * np.pi, 40, endpoint=False)),
                                  r * 0.9 * np.sin(np.linspace(0, 2 * np.pi, 40, endpoint=False))])
        slices.append((float(x), contours))
    out["ring"] = ContourStack.from_slices(slices, source={"sample": "ring"})
    out["hollow"] = ContourStack.from_slices(
        [(z, [_circle(0, 0, 10)] if z < 6 else [_circle(0, 0, 10), _circle(0, 0, 6)]) for z in np.linspace(0, 27, 10)],
        source={"sample": "hollow"})
    return out
