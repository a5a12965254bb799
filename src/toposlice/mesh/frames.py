"""The frame of each component of an interspace (SPEC §7), computed once for every consumer.

A component of a candidate joins lower contours to upper contours. Its frame holds, for each
side: the member contours, their vertex loops (material orientation), the slice's height, the
direction into the interspace, the members' depths, and the side's joins (e1 singular points)
in operator order with their SPEC §7 heights (spaced evenly from the slice toward the middle
of the interspace). The bridging (:func:`toposlice.mesh.parts._bridged`), the morph's
corridors (:func:`openings`) and the placed singular points
(:func:`toposlice.mesh.reconstruct.singular_point_places`) all read it.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SideFrame", "ComponentFrame", "component_frames", "e1_fraction", "e1_height", "e0_height", "openings"]


def e1_fraction(k: int, m: int) -> float:
    """SPEC §7: the k-th (from 1) of a side's m joins of one component lies this fraction of
    the spacing from its slice (evenly spaced between the slice and the middle)."""
    return 0.5 * k / (m + 1)


def e1_height(z0: float, sign: float, h: float, k: int, m: int) -> float:
    """The height of that join (``sign`` +1 upward from the lower slice, -1 downward from the
    upper one; ``h`` the spacing)."""
    return z0 + sign * h * e1_fraction(k, m)


def e0_height(z0: float, sign: float, h: float, below: int) -> float:
    """SPEC §7: a vanishing contour closes half the spacing from its slice; one nested
    ``below`` levels inside another vanishing contour closes nearer (E0 in operator order)."""
    return z0 + sign * 0.5 * h / (1 + below)


@dataclass(frozen=True)
class SideFrame:
    """One side of a component: ``members`` (contour indices of the slice, ascending),
    ``loops`` (their vertex ids, material orientation; None without a layout), ``z`` (the
    slice), ``sign`` (+1 lower, -1 upper: toward the interspace), ``depths`` (of the members),
    ``joins`` (the side's e1 singular points of this component, in operator order)."""

    side: str
    members: tuple
    loops: tuple | None
    z: float
    sign: float
    depths: tuple
    joins: tuple

    def join_height(self, k: int, h: float) -> float:
        """The SPEC §7 height of join ``k`` (from 1)."""
        return e1_height(self.z, self.sign, h, k, len(self.joins))


@dataclass(frozen=True)
class ComponentFrame:
    """A component of interspace ``interspace`` (spacing ``h``): its two sides; ``void`` when
    it bounds a hole (its lower members are holes)."""

    interspace: int
    h: float
    lower: SideFrame
    upper: SideFrame
    void: bool

    @property
    def is_band(self) -> bool:
        return len(self.lower.members) == 1 and len(self.upper.members) == 1


def component_frames(it, cand, loops=None, depths=None) -> list[ComponentFrame]:
    """The frames of ``cand``'s matched components (both sides non-empty) in interspace
    ``it``; ``loops``/``depths``: per slice of the layout (``loops[i]`` the lower slice's)."""
    i = it.index
    dep_lo = depths[i] if depths is not None else it.lower.depths()
    dep_up = depths[i + 1] if depths is not None else it.upper.depths()
    joins = {side: [p for p in cand.singular_points if p.side == side and p.kind != "e0"] for side in ("lower", "upper")}
    out = []
    for lower, upper in cand.components:
        if not lower or not upper:
            continue
        sides = []
        for side, members, z, sign, dep, row in (("lower", lower, it.lower.z, 1.0, dep_lo, i),
                                                ("upper", upper, it.upper.z, -1.0, dep_up, i + 1)):
            mine = tuple(p for p in joins[side] if p.joined[0][0] in members)
            lps = tuple(loops[row][j] for j in members) if loops is not None else None
            sides.append(SideFrame(side, tuple(members), lps, z, sign, tuple(dep[j] for j in members), mine))
        out.append(ComponentFrame(i, it.spacing, sides[0], sides[1], min(sides[0].depths) % 2 == 0))
    return out


def openings(it, frame: ComponentFrame) -> list:
    """The ``e1_pc`` joins of a component for :func:`toposlice.mesh.morph.morph_part`:
    ``(side, child, parent, t, void)`` with indices into the component's contour lists and
    ``t`` the SPEC §7 height as a fraction of the interspace from the lower slice."""
    out = []
    for sf, sl in ((frame.lower, it.lower), (frame.upper, it.upper)):
        parents = sl.contour_tree()
        members = list(sf.members)
        for k, p in enumerate(sf.joins, start=1):
            if p.kind != "e1_pc":
                continue
            x, y = p.joined
            pair = next(((a, c) for xs, ys in ((x, y), (y, x)) for a in xs for c in ys
                         if parents[a] == c and a in members and c in members), None)
            if pair is None:
                continue
            t = e1_fraction(k, len(sf.joins))
            out.append((sf.side, members.index(pair[0]), members.index(pair[1]), t if sf.side == "lower" else 1 - t,
                        sf.depths[members.index(pair[0])] % 2 == 0))
    return out
