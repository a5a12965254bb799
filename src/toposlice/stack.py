"""Contour stacks (SPEC §1): validated slices of contours, with their contour trees (SPEC §2).

Every reader builds its stack through :meth:`ContourStack.from_slices`, so that the same rules
and the same messages apply to every input.

What is repaired, silently and always:

- a repeated closing point (the closing edge is implied) is dropped;
- consecutive duplicate points (closer than the slice's tolerance) are merged;
- orientation: every contour is stored counter-clockwise (positive signed area); whether a
  contour bounds material or a hole follows from its depth in the contour tree;
- slices given out of order are sorted by ``z``.

What is repaired on request (``split_keyholes=True``; the RTSTRUCT, CSL and VTP readers ask for
it): a contour that touches itself, such as a *keyhole* (a hole joined to its outer contour by
a zero-width channel), is split into simple contours; the pieces take the place of the input
contour, in order, and ``Slice.origin`` gives the input position of each.

What is refused, with a :class:`~toposlice.errors.ContourError` naming file, slice and contour:
non-finite coordinates; fewer than 3 distinct points; zero area; a contour that intersects or
touches itself; two contours of one slice that cross or overlap along an edge; two contours
that coincide; two slices at the same ``z``; a contour whose points leave the slice's plane.
Two contours that merely touch at a point are accepted; where they share a point, the smaller
contour's point is moved a thousandth of an edge into its own region
(:func:`~toposlice.geometry.predicates.separate_touching`), so that the surface does not pinch
there.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import _core
from .errors import ContourError, LimitError
from .limits import MAX_CONTOUR_POINTS, MAX_SLICE_CONTOURS
from .geometry.predicates import (
    REL_TOL,
    containment_parents,
    contour_defects,
    separate_touching,
    signed_area,
    split_self_touching,
    successors,
    tolerance_for,
)

__all__ = ["Slice", "ContourStack", "Interspace", "GAP_FACTOR"]

#: An interspace more than this many times the stack's median spacing is a gap
#: (:meth:`ContourStack.gaps`).
GAP_FACTOR = 1.8


def _fmt(v: float) -> str:
    return f"{v:.6g}"


@dataclass(frozen=True, eq=False)
class Slice:
    """One slice: its height and its contours.

    Attributes
    ----------
    z : float
        Height of the slice's plane, in the stack's units.
    contours : tuple of (n, 2) float64 arrays
        The contours, counter-clockwise, without a repeated closing point (read-only arrays).
    origin : tuple of int
        For each contour, its position in the input (differs from its index only where a
        self-touching contour was split).
    """

    z: float
    contours: tuple[np.ndarray, ...]
    origin: tuple[int, ...]
    _parents: tuple[int, ...] = field(repr=False)

    def __len__(self) -> int:
        return len(self.contours)

    def contour_tree(self) -> list[int]:
        """The contour tree as a parent list: entry ``j`` is the index of the smallest contour
        containing contour ``j``, ``-1`` for the VHC (SPEC §2).

        Examples
        --------
        >>> sq = lambda x, s: [[x, x], [x + s, x], [x + s, x + s], [x, x + s]]
        >>> st = ContourStack.from_slices([(0.0, [sq(0, 10), sq(2, 4), sq(3, 1)])])
        >>> st.slices[0].contour_tree()
        [-1, 0, 1]
        """
        return list(self._parents)

    def depths(self) -> list[int]:
        """Depth of each contour: 1 for outer boundaries, 2 for holes, 3 for islands, ..."""
        cached = self.__dict__.get("_depths")
        if cached is None:
            d: list[int] = []
            for j in range(len(self._parents)):
                k, p = 1, self._parents[j]
                while p >= 0:
                    k, p = k + 1, self._parents[p]
                d.append(k)
            cached = tuple(d)
            object.__setattr__(self, "_depths", cached)  # (a cache: the dataclass is frozen)
        return list(cached)

    def _packed(self) -> tuple[np.ndarray, list[int]]:
        """The contours as the core takes them (:func:`toposlice.geometry.predicates._pack`),
        made once: ``(points (N, 2) float64, read-only; offsets)``. The offsets list is shared:
        callers must not change it."""
        cached = self.__dict__.get("_packed_contours")
        if cached is None:
            from .geometry.predicates import _pack

            pts, off = _pack(self.contours)
            pts.setflags(write=False)
            cached = (pts, off)
            object.__setattr__(self, "_packed_contours", cached)
        return cached

    def regions(self) -> list[list[int]]:
        """Material regions: each outer contour (odd depth) with its direct children, its holes
        (the contours an end cap closes as one piece)."""
        d = self.depths()
        return [[j] + [k for k, p in enumerate(self._parents) if p == j] for j in range(len(d)) if d[j] % 2 == 1]

    @property
    def max_depth(self) -> int:
        """Largest depth (0 for an empty slice)."""
        return max(self.depths(), default=0)

    def areas(self) -> np.ndarray:
        """Area enclosed by each contour (positive; holes are not subtracted)."""
        return np.array([signed_area(c) for c in self.contours])

    def material_area(self) -> float:
        """Area of material: outer contours minus holes plus islands (by depth parity)."""
        return float(sum(a if d % 2 else -a for a, d in zip(self.areas(), self.depths())))


@dataclass(frozen=True)
class Interspace:
    """The space between slice ``index`` (lower) and slice ``index + 1`` (upper).

    ``below`` and ``above`` are the slices beyond it (``index - 1`` and ``index + 2``), None
    at the ends of the stack: the ranking reads from them how each contour goes on
    (:meth:`continuation`).
    """

    index: int
    lower: Slice
    upper: Slice
    below: Slice | None = field(default=None, repr=False, compare=False)
    above: Slice | None = field(default=None, repr=False, compare=False)

    @property
    def lower_tree(self) -> list[int]:
        return self.lower.contour_tree()

    @property
    def upper_tree(self) -> list[int]:
        return self.upper.contour_tree()

    def count(self, *, singularities: int | None = None) -> int:
        """Exact number of candidates (``None``: at the minimum number of singular points)."""
        from .topology import count_candidates

        return count_candidates(self.lower_tree, self.upper_tree, singularities=singularities)

    def census(self) -> dict[int, int]:
        """Every feasible number of singular points with its number of candidates."""
        from .topology import candidate_census

        return candidate_census(self.lower_tree, self.upper_tree)

    def minimum_singularities(self) -> int:
        from .topology import minimum_singularities

        return minimum_singularities(self.lower_tree, self.upper_tree)

    @property
    def spacing(self) -> float:
        """Distance between the two slices' planes."""
        return self.upper.z - self.lower.z

    def continuation(self) -> tuple[np.ndarray, np.ndarray]:
        """How well each contour, carried on as it moves from the slice beyond, lands on the
        interspace's other slice: ``(lower (m,) float64, upper (n,) float64)``, each in [0, 1]
        (see :func:`toposlice.topology.ranking.continuation_scores`). The overlap objective
        charges a contour that vanishes in this interspace its score times the
        ``continuation`` weight. Computed once per interspace (the arrays are read-only)."""
        return self._context()[0]

    def drift(self) -> tuple[np.ndarray, np.ndarray]:
        """How far from each contour of the other slice each contour would land, carried on as
        it moves from the slice beyond: ``(lower (m, n) float64, upper (n, m) float64)``, each
        in [0, 1] (see :func:`toposlice.topology.ranking.drift_scores`). The overlap objective
        charges a matched part its members' least drifts toward the other block times the
        ``drift`` weight. Computed once per interspace, with :meth:`continuation` (the arrays
        are read-only)."""
        return self._context()[1]

    def _context(self) -> tuple:
        """(:meth:`continuation`, :meth:`drift`), computed once, in one core call a slice."""
        cached = self.__dict__.get("_continuation")
        if cached is None:
            from .topology.ranking import _continuation

            c_lo, c_up, d_lo, d_up = _continuation(self)
            for a in (c_lo, c_up, d_lo, d_up):
                a.setflags(write=False)
            cached = ((c_lo, c_up), (d_lo, d_up))
            object.__setattr__(self, "_continuation", cached)  # (a cache: the dataclass is frozen)
        return cached

    def ranked(self, k: int = 20, *, singularities: int | None = None, objective: str = "overlap",
               weights: dict | None = None, time_limit: float | None = None):
        """The ``k`` best candidates by a geometric objective, exactly.

        Parameters
        ----------
        k : int, optional
            How many (default 20).
        singularities : int, optional
            Fix the number of singular points (as the paper); ``None`` (default) lets the
            objective choose across every feasible number.
        objective : {"overlap", "paper"}, optional
            See :mod:`toposlice.topology.ranking` for the formulas.
        weights : dict, optional
            Override weights (:data:`toposlice.topology.ranking.WEIGHTS`): ``singular_point``,
            ``cover``, ``cover_radius``, ``cover_reach``, ``overlap``, ``distance``, ``join``,
            ``vanish``, ``buried``, ``continuation``, ``drift``, ``area_change``.
        time_limit : float, optional
            Seconds for the exact search (default
            :data:`toposlice.topology.ranking.SEARCH_TIME_LIMIT`); past it, many islands are
            ranked by clusters (``Ranking.method``, ``exhaustive=False``).

        Returns
        -------
        Ranking
            ``candidates`` best first, each with ``rank``, ``cost`` and ``components``;
            ``exhaustive`` says whether the result is exact.

        Notes
        -----
        The interspace keeps its longest exact ranking for each (``singularities``,
        ``objective``, ``weights``): a later call for as many or fewer with the same arguments
        returns its first ``k`` without searching again (the order is total, so they are the
        exact ``k`` best). Rankings cut short by ``time_limit`` are not kept.

        Examples
        --------
        >>> sq = lambda x, s: [[x, 0], [x + s, 0], [x + s, s], [x, s]]
        >>> st = ContourStack.from_slices([(0.0, [sq(0, 4), sq(10, 4)]), (2.0, [sq(9, 5), sq(1, 3)])])
        >>> best = st.interspace(0).ranked(3).best
        >>> best.components, best.singularities
        ((((0,), (1,)), ((1,), (0,))), 0)
        """
        import dataclasses

        from .topology.ranking import check_search, rank_interspace

        # an exact ranking of k' >= k best serves k (the k best are its first k: the order is
        # total), so a whole-stack choice that grows its lists again reads them back
        check_search(k, time_limit)
        try:
            key = (singularities, objective, None if weights is None else tuple(sorted(weights.items())))
            hash(key)
        except (TypeError, AttributeError):
            key = None  # (what rank_interspace then refuses, with its message)
        cache = self.__dict__.setdefault("_ranked", {})
        hit = cache.get(key) if key is not None else None
        if hit is not None and k <= hit[0]:
            return dataclasses.replace(hit[1], candidates=hit[1].candidates[:k])
        r = rank_interspace(self.lower, self.upper, k=k, singularities=singularities,
                            objective=objective, weights=weights, time_limit=time_limit,
                            continuation=self.continuation() if objective == "overlap" else None,
                            drift=self.drift() if objective == "overlap" else None)
        if key is not None and r.exhaustive and r.method == "exact" and (hit is None or k > hit[0]):
            cache[key] = (k, r)
        return r

    def candidates(self, *, singularities: int | None = None):
        """Lazy iterator over the candidates (see :func:`toposlice.enumerate_candidates`)."""
        from .topology import enumerate_candidates

        return enumerate_candidates(self.lower_tree, self.upper_tree, singularities=singularities)


class ContourStack:
    """An ordered list of slices on parallel planes, lowest first (SPEC §1).

    Build one with :meth:`from_slices` (validating) or a reader (:func:`toposlice.load`).

    Attributes
    ----------
    slices : tuple of Slice
        Sorted by strictly increasing ``z``. ``stack.slices[i].contours`` are ``(n, 2)``
        float64 arrays.
    units : str
        Units of all coordinates (``"mm"`` for DICOM).
    source : dict
        Where the stack came from (``path``, ``format``, and format-specific fields).
        ``source["frame"]``, when present, is the 4 × 4 rotation and translation from the
        stack's coordinates to patient coordinates, for planes that are not axial
        (:mod:`toposlice.geometry.frame`); meshes are returned in patient coordinates.
    """

    __slots__ = ("slices", "units", "source", "_interspaces")

    def __init__(self, slices: Sequence[Slice], *, units: str = "mm", source: dict | None = None):
        self.slices = tuple(slices)
        self.units = units
        self.source = dict(source or {})
        # (the interspaces made so far, with the slices they were made of: an interspace
        # caches what it computes once, such as its continuation scores)
        self._interspaces = ((), {})

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_slices(
        cls,
        slices: Iterable,
        *,
        units: str = "mm",
        source: dict | None = None,
        split_keyholes: bool = False,
        plane_tolerance: float | None = None,
        labels: Sequence[Sequence[str]] | None = None,
        repair: bool = False,
    ) -> "ContourStack":
        """Validate and build a stack.

        Parameters
        ----------
        slices : iterable of (z, contours)
            ``z`` a float, ``contours`` a sequence of ``(n, 2)`` arrays (or ``(n, 3)``, whose
            third column must equal ``z`` within ``plane_tolerance``).
        units : str, optional
            Units of the coordinates.
        source : dict, optional
            Metadata; ``source["path"]`` is named in error messages.
        split_keyholes : bool, optional
            Split contours that touch themselves instead of refusing them.
        plane_tolerance : float, optional
            How far (in ``units``) a point of an ``(n, 3)`` contour may be from its plane;
            default ``1e-6 * max(1, |z|)``.
        labels : sequence of sequences of str, optional
            Per slice (in input order) and contour, a description added to error messages
            (e.g. the DICOM item it came from).
        repair : bool, optional
            Make invalid slices valid instead of refusing them
            (:func:`toposlice.geometry.repair.repair_slice`: each contour made valid by GEOS,
            overlaps of one structure resolved by the even-odd rule, contours of fewer than 3
            points or zero area dropped). Each change is listed in ``source["repairs"]``
            (``slice``, ``z``, ``contour``, ``change``, ``area_before``, ``area_after``).

        Raises
        ------
        ContourError
            For any contour or slice that breaks the rules (see the module notes); the
            message names every invalid contour (up to ten; ``problems`` lists them all).

        Examples
        --------
        >>> st = ContourStack.from_slices([(2.5, [[[1, 1], [9, 1], [9, 9], [1, 9]]]),
        ...                                (0.0, [[[0, 0], [0, 10], [10, 10], [10, 0], [0, 0]]])])
        >>> [s.z for s in st.slices], len(st.slices[0].contours[0])
        ([0.0, 2.5], 4)
        >>> float(st.slices[0].areas()[0])  # stored counter-clockwise
        100.0
        """
        source = dict(source or {})
        path = source.get("path")
        if source.get("frame") is not None:
            from .geometry.frame import stack_frame

            stack_frame(source)  # a malformed frame is refused here, not at the first mesh
        raw = []
        for k, item in enumerate(slices):
            try:
                z, contours = item
            except (TypeError, ValueError):
                raise ContourError(f"{path or 'stack'}: slice {k} is not a (z, contours) pair",
                                   path=path, slice=k) from None
            try:
                z = float(z)
            except (TypeError, ValueError):
                raise ContourError(f"{path or 'stack'}: slice {k} has a height z = {z!r} that is not a number",
                                   path=path, slice=k) from None
            if not math.isfinite(z):
                raise ContourError(f"{path or 'stack'}: slice {k} has a non-finite height z = {z}",
                                   path=path, slice=k, z=z)
            lab = list(labels[k]) if labels is not None else None
            if contours is None or isinstance(contours, (str, bytes)) or not hasattr(contours, "__len__"):
                raise ContourError(f"{path or 'stack'}: slice {k} (z = {_fmt(z)}): its contours must be a sequence of "
                                   f"(n, 2) point arrays, got {type(contours).__name__}", path=path, slice=k, z=z)
            if len(contours) > MAX_SLICE_CONTOURS:
                raise LimitError(f"{path or 'stack'}: slice {k} (z = {_fmt(z)}) has {len(contours)} contours, more than "
                                 f"the limit of {MAX_SLICE_CONTOURS} (toposlice.limits.MAX_SLICE_CONTOURS)",
                                 limit="MAX_SLICE_CONTOURS")
            raw.append((z, list(contours), lab, k))
        order = sorted(range(len(raw)), key=lambda i: raw[i][0])
        raw = [raw[i] for i in order]
        zs = [r[0] for r in raw]
        zscale = max([1.0] + [abs(z) for z in zs])
        for a in range(1, len(raw)):
            if zs[a] - zs[a - 1] <= REL_TOL * zscale:
                raise ContourError(
                    f"{path or 'stack'}: two slices are at the same height z = {_fmt(zs[a])} "
                    f"(input slices {raw[a - 1][3]} and {raw[a][3]}); merge their contours into one slice",
                    path=path, slice=a, z=zs[a])
        built, found, repairs = [], [], []
        fast = None if repair else _clean_in_core(raw, plane_tolerance, split_keyholes)
        for i, (z, contours, lab, _) in enumerate(raw):
            if fast is not None and fast[i] is not None:  # (valid as it stands: cleaned in one core call)
                cs, origin, parents = fast[i]
                for c in cs:
                    c.setflags(write=False)
                built.append(Slice(z=z, contours=tuple(cs), origin=tuple(origin), _parents=tuple(parents)))
                continue
            try:
                built.append(_build_slice(i, z, contours, lab, path=path, units=units, split_keyholes=split_keyholes,
                                          plane_tolerance=plane_tolerance, repair=repair, repairs=repairs))
            except _SliceProblems as sp:
                found.append(sp)
        if found:
            _raise_problems(found, path, not repair and any(fix for sp in found for _, _, fix in sp.problems))
        if repair:
            source["repairs"] = repairs
        return cls(built, units=units, source=source)

    # -- access -------------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self.slices)

    def __iter__(self) -> Iterator[Slice]:
        return iter(self.slices)

    def __getitem__(self, i: int) -> Slice:
        return self.slices[i]

    def __repr__(self) -> str:
        n = sum(len(s) for s in self.slices)
        name = self.source.get("structure") or self.source.get("path") or ""
        return f"<ContourStack {name!s} {len(self.slices)} slices, {n} contours, units={self.units}>".replace("  ", " ")

    def __eq__(self, other) -> bool:
        if not isinstance(other, ContourStack):
            return NotImplemented
        if self.units != other.units or len(self.slices) != len(other.slices):
            return False
        for a, b in zip(self.slices, other.slices):
            if a.z != b.z or len(a.contours) != len(b.contours):
                return False
            if not all(np.array_equal(p, q) for p, q in zip(a.contours, b.contours)):
                return False
        return True

    __hash__ = None  # mutable-looking container semantics: not hashable

    @property
    def z(self) -> np.ndarray:
        """Heights of the slices, ascending."""
        return np.array([s.z for s in self.slices])

    def interspace(self, i: int) -> Interspace:
        """Interspace ``i``, between slice ``i`` (lower) and slice ``i + 1`` (upper)."""
        n = len(self.slices) - 1
        from .errors import OutOfRangeError

        if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
            raise OutOfRangeError(f"interspace index must be an integer, got {i!r}")
        if not -n <= i < n:
            raise OutOfRangeError(f"interspace {i} does not exist: the stack has {max(n, 0)} (0..{n - 1})")
        i %= n
        return self._interspace(i)

    def _interspace(self, i: int) -> Interspace:
        s = self.slices
        made, cache = self._interspaces
        if made is not s:  # (new slices: what was cached describes others)
            cache = {}
            self._interspaces = (s, cache)
        it = cache.get(i)
        if it is None:
            it = cache[i] = Interspace(i, s[i], s[i + 1], below=s[i - 1] if i > 0 else None,
                                       above=s[i + 2] if i + 2 < len(s) else None)
        return it

    @property
    def interspaces(self) -> list[Interspace]:
        """Every interspace, lowest first."""
        return [self._interspace(i) for i in range(len(self.slices) - 1)]

    def gaps(self, factor: float | None = None) -> list[int]:
        """Interspaces whose spacing is well above the stack's usual one: more than ``factor``
        (default :data:`GAP_FACTOR`, 1.8) times the median spacing. Planes left out (a gap in
        the contouring) look like this; ``reconstruct(gaps=...)`` says what to do there.

        Examples
        --------
        >>> sq = [[0, 0], [4, 0], [4, 4], [0, 4]]
        >>> ContourStack.from_slices([(z, [sq]) for z in (0, 1, 2, 3, 9, 10)]).gaps()
        [3]
        """
        f = GAP_FACTOR if factor is None else factor
        if len(self.slices) < 3:
            return []
        h = np.diff(self.z)
        usual = float(np.median(h))
        return [int(i) for i in np.nonzero(h > f * usual)[0]]

    def describe_gaps(self) -> str | None:
        """One sentence naming the :meth:`gaps` (up to ten) against the usual spacing, or None."""
        at = self.gaps()
        if not at:
            return None
        said = ", ".join(f"{g} ({self.slices[g + 1].z - self.slices[g].z:.6g} {self.units})" for g in at[:10])
        return (f"gap between planes at interspace {said}, against a usual spacing of "
                f"{float(np.median(np.diff(self.z))):.6g} {self.units}: planes may be missing there")

    def drop_small(self, min_area: float) -> tuple["ContourStack", int]:
        """A stack without the contours that enclose less than ``min_area`` (units²), each
        with the contours inside it; slices left empty at either end are dropped too.

        Returns
        -------
        (ContourStack, int)
            The new stack and how many contours were dropped.
        """
        from .errors import ArgumentError

        if isinstance(min_area, bool) or not isinstance(min_area, (int, float, np.integer, np.floating)) \
                or not math.isfinite(min_area) or min_area < 0:
            raise ArgumentError(f"min_area must be a non-negative number, got {min_area!r}")
        out, dropped = [], 0
        for sl in self.slices:
            area = sl.areas()
            par = sl.contour_tree()
            gone = [False] * len(par)
            for j in range(len(par)):  # parents before children is not guaranteed: walk up
                k = j
                while k >= 0 and not gone[j]:
                    if area[k] < min_area:
                        gone[j] = True
                    k = par[k]
            keep = [j for j in range(len(par)) if not gone[j]]
            dropped += len(par) - len(keep)
            if len(keep) == len(par):
                out.append(sl)
                continue
            where = {j: q for q, j in enumerate(keep)}
            out.append(Slice(z=sl.z, contours=tuple(sl.contours[j] for j in keep),
                             origin=tuple(sl.origin[j] for j in keep),
                             _parents=tuple(where[par[j]] if par[j] >= 0 else -1 for j in keep)))
        while out and not len(out[0]):
            out.pop(0)
        while out and not len(out[-1]):
            out.pop()
        src = dict(self.source)
        src["min_area"] = float(min_area)
        return ContourStack(out, units=self.units, source=src), dropped

    def trees(self) -> list[list[int]]:
        """The contour tree of every slice."""
        return [s.contour_tree() for s in self.slices]

    def topologies(self, k: int = 5, *, objective: str = "overlap", weights: dict | None = None,
                   caps: str = "regions"):
        """The ``k`` best whole-stack topologies (one candidate per interspace), best first.

        Each is a :class:`~toposlice.topology.stack_topology.StackTopology` with its total
        ``cost``, the number of connected ``components`` of the surface and its ``genus``
        (the ends capped as ``caps`` says: ``"regions"``, as the reconstruction's smooth and
        flat end caps do, or ``"contours"``). The number of singular points of each
        interspace is chosen by the objective. Exact: the k best sums use at most the k best
        of each interspace.
        """
        from .topology.stack_topology import end_regions, k_best_topologies

        regions = end_regions(self, caps)
        rankings = [it.ranked(k, objective=objective, weights=weights) for it in self.interspaces]
        return k_best_topologies([len(s) for s in self.slices], rankings, k, regions)

    def best_topology(self, *, components: int | None = None, genus: int | None = None,
                      singularities=None, objective: str = "overlap", weights: dict | None = None,
                      caps: str = "regions", time_limit: float | None = None):
        """The cheapest whole-stack topology, optionally with the number of connected
        ``components`` of the surface, its total ``genus``, and per-interspace singular points
        (a list, or a dict ``{interspace: s}``) fixed. Exact (see
        :func:`toposlice.topology.stack_topology.best_constrained`); returns a
        ``ConstrainedChoice`` whose ``topology`` has ``choices``, ``cost``, ``components`` and
        ``genus``. ``caps``: how the end slices are closed for the count, ``"regions"`` (one
        cap per material region, as the reconstruction's end caps) or ``"contours"``.

        Raises
        ------
        InfeasibleConstraintError
            When no topology meets the constraints.
        """
        from .topology.stack_topology import best_constrained

        return best_constrained(self, components=components, genus=genus, singularities=singularities,
                                objective=objective, weights=weights, caps=caps, time_limit=time_limit)

    def ranked_in_context(self, *, objective: str = "overlap", prices: dict | None = None,
                          time_limit: float | None = None) -> tuple:
        """Every interspace's candidates ranked *in context*: by the least priced whole-stack
        cost of a topology that takes the candidate there, with the margin to the next and a
        calibrated confidence (:class:`~toposlice.topology.stack_topology.InContext`, one per
        interspace). The first of each is the choice of ``reconstruct(topology="auto")``
        (:func:`~toposlice.topology.stack_topology.best_priced`); an interspace's own ranking
        (:meth:`Interspace.ranked`) ignores its neighbours. None when the whole-stack programme's
        backward pass would take more than ``stack_topology.GROW_SECONDS``.

        Examples
        --------
        >>> from toposlice.demo import sample_stacks
        >>> from toposlice.topology.stack_topology import best_priced
        >>> st = sample_stacks()["branch"]
        >>> ctx = st.ranked_in_context()
        >>> [c.best.components for c in ctx] == [c.components for c in best_priced(st).topology.choices]
        True
        >>> all(c.stack_costs[0] <= c.stack_costs[-1] for c in ctx)
        True
        """
        from .topology.stack_topology import IN_CONTEXT_LISTS, best_priced

        return best_priced(self, objective=objective, prices=prices, time_limit=time_limit, start=IN_CONTEXT_LISTS,
                           in_context=True).in_context

    def save(self, path) -> None:
        """Write the stack as toposlice JSON (SPEC §9); reading it back gives the same stack."""
        from .io.json_stack import save

        save(self, path)


def _problem(path, i, z, units, j, label, what) -> str:
    where = f"{path or 'stack'}: slice {i} (z = {_fmt(z)} {units})"
    if j is not None:
        where += f", contour {j}"
        if label:
            where += f" ({label})"
    return f"{where}: {what}"


def _clean_contour(c, i, z, j, label, *, path, units, plane_tolerance):
    """A contour as a counter-clockwise (n, 2) array; a ContourError otherwise, whose
    ``repairable`` says whether ``repair=True`` may drop it (too few points, zero area) rather
    than refuse it (not numbers, non-finite, off its plane)."""

    def fail(what, repairable=False):
        err = ContourError(_problem(path, i, z, units, j, label, what), path=path, slice=i, z=z, contours=(j,))
        err.repairable = repairable
        raise err

    try:
        a = np.array(c, dtype=np.float64)
    except (TypeError, ValueError):
        fail("its points are not numbers")
    if a.ndim != 2 or a.shape[1] not in (2, 3):
        fail(f"points must have shape (n, 2) or (n, 3), got {a.shape}")
    if len(a) > MAX_CONTOUR_POINTS:
        raise LimitError(_problem(path, i, z, units, j, label, f"has {len(a)} points, more than the limit of "
                                  f"{MAX_CONTOUR_POINTS} (toposlice.limits.MAX_CONTOUR_POINTS); resample it"),
                         limit="MAX_CONTOUR_POINTS")
    if not np.isfinite(a).all():
        k = int(np.argmax(~np.isfinite(a).all(axis=1)))
        fail(f"point {k} has a non-finite coordinate {tuple(a[k].tolist())}")
    if a.shape[1] == 3:
        tol = plane_tolerance if plane_tolerance is not None else 1e-6 * max(1.0, abs(z))
        off = np.abs(a[:, 2] - z)
        if off.max() > tol:
            k = int(np.argmax(off))
            fail(f"point {k} is off the slice's plane (z = {_fmt(a[k, 2])}, {off[k]:.3g} {units} away)")
        a = a[:, :2]
    tol = tolerance_for([a])
    # merge consecutive duplicates (cyclically: a repeated closing point goes too)
    if len(a) > 1:
        e = successors(a) - a
        keep = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1]) > tol  # (each edge's length, as np.linalg.norm)
        if not keep.all():
            if not keep.any():
                fail("has fewer than 3 distinct points", True)
            a = a[keep]
    if len(a) < 3:
        fail(f"has fewer than 3 distinct points ({len(a)})", True)
    area = signed_area(a)
    extent = float(np.ptp(a, axis=0).max())
    if abs(area) <= tol * max(extent, 1.0):
        d = [x for x in contour_defects([a], tol) if x[1] == "cross"]
        if d:
            fail(f"intersects itself at ({_fmt(d[0][6])}, {_fmt(d[0][7])})", True)
        fail("has zero area (its points are collinear)", True)
    if area < 0:
        a = a[::-1].copy()
    return a


#: How many invalid contours one error message names.
MAX_NAMED = 10


def _clean_in_core(raw, plane_tolerance, split_keyholes):
    """:func:`_build_slice` for the slices that are valid as they stand, all in one core call
    (``_core.clean_slices``: the same steps, the same values): per slice ``(contours, origin,
    parents)``, or None where the slice has anything to name or mend (:func:`_build_slice`
    then says what). None for all when the contours are not all (n, 2) or all (n, 3) arrays of
    numbers."""
    try:
        tol = None if plane_tolerance is None else float(plane_tolerance)
    except (TypeError, ValueError):
        return None
    arrays, per_slice = [], []
    cols = None
    for _, contours, _, _ in raw:
        per_slice.append(len(contours))
        for c in contours:
            try:
                a = np.asarray(c, dtype=np.float64)
            except (TypeError, ValueError):
                return None
            if a.ndim != 2 or a.shape[1] not in (2, 3) or len(a) > MAX_CONTOUR_POINTS:
                return None
            if cols is not None and a.shape[1] != cols:  # (mixed (n, 2) and (n, 3) contours)
                return None
            cols = a.shape[1]
            arrays.append(a)
    if cols is None:
        return None
    pts = np.ascontiguousarray(np.concatenate(arrays), dtype=np.float64)
    contour_offsets = np.concatenate(([0], np.cumsum([len(a) for a in arrays]))).tolist()
    slice_offsets = np.concatenate(([0], np.cumsum(per_slice))).tolist()
    return _core.clean_slices(pts, contour_offsets, slice_offsets, [z for z, _, _, _ in raw], tol, bool(split_keyholes))


def _build_slice(i, z, contours, labels, *, path, units, split_keyholes, plane_tolerance, repair=False,
                 repairs=None) -> Slice:
    problems = []  # (contour indices, message, whether repair=True can mend it)
    cleaned, origin = [], []
    for j, c in enumerate(contours):
        label = labels[j] if labels and j < len(labels) else None
        try:
            a = _clean_contour(c, i, z, j, label, path=path, units=units, plane_tolerance=plane_tolerance)
        except ContourError as e:
            if not (repair and e.repairable):
                problems.append(((j,), str(e), e.repairable))
                continue
            if repairs is not None:
                repairs.append({"slice": i, "z": z, "contour": j, "change": "dropped",
                                "why": str(e).split(": ")[-1], "area_before": 0.0, "area_after": 0.0})
            continue
        if split_keyholes:
            pieces = split_self_touching(a, tolerance_for([a]))
            if not pieces:
                problems.append(((j,), _problem(path, i, z, units, j, label, "has zero area once split at the "
                                                "points where it touches itself"), True))
                continue
            for p in pieces:
                p = np.asarray(p, dtype=np.float64)
                cleaned.append(p if signed_area(p) > 0 else p[::-1].copy())
                origin.append(j)
        else:
            cleaned.append(a)
            origin.append(j)
    tol = tolerance_for(cleaned)
    labels = list(labels or [])

    def name(k):
        j = origin[k]
        lab = labels[j] if j < len(labels) and labels[j] else None
        return f"contour {j}" + (f" ({lab})" if lab else "")

    where = f"{path or 'stack'}: slice {i} (z = {_fmt(z)} {units})"
    defects = contour_defects(cleaned, tol) if cleaned else []
    if defects and repair:
        from .geometry.repair import repair_slice

        cleaned, origin = repair_slice(cleaned, origin, tol, i, z, repairs)
        tol = tolerance_for(cleaned)
        defects = contour_defects(cleaned, tol) if cleaned else []
    seen = set()
    for what, kind, ca, _, cb, _, x, y in defects:
        key = (what, origin[ca], origin[cb])
        if key in seen:
            continue
        seen.add(key)
        at = f"({_fmt(x)}, {_fmt(y)})"
        if what == "self":
            verb = {"cross": "intersects itself", "touch": "touches itself", "overlap": "runs back over itself"}[kind]
            msg = f"{name(ca)} {verb} at {at}"
            if kind != "cross" and not split_keyholes:
                msg += " (a keyhole or pinch; simple polygons only)"
            problems.append(((origin[ca],), f"{where}: {msg}", True))
        else:
            verb = {"cross": "cross", "overlap": "overlap along an edge"}[kind]
            problems.append(((origin[ca], origin[cb]), f"{where}: {name(ca)} and {name(cb)} {verb} at {at}", True))
    if problems:
        raise _SliceProblems(problems, i, z)
    if cleaned:
        separate_touching(cleaned, tol)  # a shared point would pinch the surface
    parents, defect = containment_parents(cleaned, tol) if cleaned else ([], None)
    if defect is not None:
        ca, cb = defect[2], defect[4]
        raise _SliceProblems([((origin[ca], origin[cb]), f"{where}: {name(ca)} and {name(cb)} coincide", True)], i, z)
    for c in cleaned:
        c.setflags(write=False)
    return Slice(z=z, contours=tuple(cleaned), origin=tuple(origin), _parents=tuple(parents))


class _SliceProblems(Exception):
    """Every invalid contour of one slice (gathered by :meth:`ContourStack.from_slices`)."""

    def __init__(self, problems, i, z):
        super().__init__(problems[0][1])
        self.problems, self.slice, self.z = problems, i, z


def _raise_problems(found: list, path, repair_hint: bool) -> None:
    """One :class:`ContourError` naming every invalid contour (up to :data:`MAX_NAMED`)."""
    items = [(sp.slice, sp.z, cs, msg) for sp in found for cs, msg, _ in sp.problems]
    first = items[0]
    hint = ""
    if repair_hint:
        hint = "; to make them valid, load with repair=True (the CLI's --repair)"
    if len(items) == 1:
        raise ContourError(first[3] + hint, path=path, slice=first[0], z=first[1], contours=first[2])
    prefix = f"{path or 'stack'}: "
    shown = [m[len(prefix):] if m.startswith(prefix) else m for _, _, _, m in items[:MAX_NAMED]]
    more = f"; and {len(items) - MAX_NAMED} more" if len(items) > MAX_NAMED else ""
    err = ContourError(f"{prefix}{len(items)} invalid contours: " + "; ".join(shown) + more + hint,
                       path=path, slice=first[0], z=first[1], contours=first[2])
    err.problems = tuple((sl, z, cs, m) for sl, z, cs, m in items)
    raise err
