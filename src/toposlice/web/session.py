"""The selector's state: one stack, its rankings, the current choice of every interspace and
the surface built for them (rebuilt incrementally after each change).

Everything here is plain Python on top of the public API; :mod:`toposlice.web.server` turns it
into HTTP. A script can drive a :class:`SelectorSession` directly.

Conventions: ranks are 0-based (``Candidate.rank``: 0 is the best); interspace ``i`` lies
between slices ``i`` (lower) and ``i + 1`` (upper).
"""

from __future__ import annotations

import math
import struct
import threading
from dataclasses import dataclass

import numpy as np

from ..errors import ArgumentError, OutOfRangeError

__all__ = ["SelectorSession", "InterspaceSummary", "MESH_MAGIC", "MESH_HEADER", "MESH_KINDS",
           "AMBIGUITY_MARGIN", "CONFIDENCE_THRESHOLD", "MAX_CANDIDATES", "describe_candidate", "encode_mesh"]

#: Which surface ``mesh()`` returns: the one built for the choices with the default smoothing
#: (what ``toposlice reconstruct --topology`` writes), or the initial mesh (no smoothing).
MESH_KINDS = ("smoothed", "initial")

#: An interspace is ambiguous (highlighted for checking) when its choice is the automatic
#: whole-stack one and the calibrated confidence *in context* that it is right
#: (``InContext.confidence``) is below this; otherwise when the calibrated confidence that its
#: own best candidate is right (``Ranking.confidence``) is below this, or when the choice is not
#: that best; with another objective (no calibration), when its second-best candidate costs at
#: most :data:`AMBIGUITY_MARGIN` more than its best, relatively.
CONFIDENCE_THRESHOLD = 0.9
AMBIGUITY_MARGIN = 0.10

#: Most candidates one request may list (the ranking is exact up to there).
MAX_CANDIDATES = 200

#: How deep the free ranking is searched for the rank of a choice made elsewhere (a topology
#: file, a constraint, a fixed number of singular points).
RANK_LOOKUP = 50

#: First 4 bytes of the binary mesh (see :func:`encode_mesh`).
MESH_MAGIC = b"TSM1"
#: magic, then little-endian uint32: version, vertex count V, face count F, component count C.
MESH_HEADER = struct.Struct("<4sIIII")


def encode_mesh(vertices, faces, version: int) -> bytes:
    """The compact binary mesh of ``GET /api/mesh``.

    Layout (little-endian, every block 4-byte aligned)::

        offset 0    4 bytes  magic b"TSM1"
        offset 4    uint32   version (the state's version the mesh belongs to)
        offset 8    uint32   V, vertices
        offset 12   uint32   F, faces
        offset 16   uint32   C, connected components
        offset 20   float32  V x 3 vertex positions (x, y, z; patient coordinates, mm)
        then        uint32   F x 3 vertex indices, outward (counter-clockwise seen from outside)
        then        uint32   V component labels (0 .. C-1, by first vertex)

    Examples
    --------
    >>> b = encode_mesh(np.eye(3), np.array([[0, 1, 2]]), 7)
    >>> MESH_HEADER.unpack_from(b)
    (b'TSM1', 7, 3, 1, 1)
    >>> len(b) == 20 + 3 * 3 * 4 + 3 * 4 + 3 * 4
    True
    """
    from ..mesh.check import vertex_components

    v = np.ascontiguousarray(vertices, dtype="<f4").reshape(-1, 3)
    f = np.ascontiguousarray(faces, dtype="<u4").reshape(-1, 3)
    comp = np.zeros(len(v), dtype=np.int64)  # a vertex no face uses: 0
    n_comp = 0
    if len(f):
        used = np.unique(f)
        roots, comp[used] = np.unique(vertex_components(f.astype(np.int64))[used], return_inverse=True)
        n_comp = len(roots)
    head = MESH_HEADER.pack(MESH_MAGIC, int(version), len(v), len(f), n_comp)
    return head + v.tobytes() + f.tobytes() + np.ascontiguousarray(comp, dtype="<u4").tobytes()


def _contours_words(side: str, js) -> str:
    js = list(js)
    if len(js) == 1:
        return f"{side} contour {js[0]}"
    return f"{side} contours {', '.join(map(str, js[:-1]))} and {js[-1]}"


def describe_candidate(cand) -> dict:
    """The components and singular points of a candidate in words.

    Examples
    --------
    >>> from toposlice.stack import ContourStack
    >>> sq = lambda x: [[x, 0], [x + 2, 0], [x + 2, 2], [x, 2]]
    >>> st = ContourStack.from_slices([(0.0, [sq(0), sq(3)]), (2.0, [[[0, 0], [5, 0], [5, 2], [0, 2]]])])
    >>> describe_candidate(st.interspaces[0].ranked(1).best)["components"]
    ['lower contours 0 and 1 join into upper contour 0']
    """
    comps = []
    for lo, up in cand.components:
        if lo and up:
            verb = "join into" if len(lo) > 1 else ("splits into" if len(up) > 1 else "continues as")
            comps.append(f"{_contours_words('lower', lo)} {verb} {_contours_words('upper', up)}")
        elif lo:
            comps.append(f"{_contours_words('lower', lo)} closes (vanishes) above its slice")
        else:
            comps.append(f"{_contours_words('upper', up)} starts (vanishes) below its slice")
    points = []
    for p in cand.singular_points:
        if p.kind == "e0":
            points.append(f"e0 on the {p.side} slice: contour {p.joined[0][0]} vanishes")
        else:
            a, b = (", ".join(map(str, x)) for x in p.joined)
            what = "siblings join" if p.kind == "e1_si" else "a contour joins its hole"
            points.append(f"{p.kind} on the {p.side} slice: {what} ({a} with {b})")
    return {"components": comps, "singular_points": points}


@dataclass(frozen=True)
class InterspaceSummary:
    """What the interspace list shows of one interspace.

    Attributes
    ----------
    index : int
    z : (float, float)
        The lower and upper planes.
    lower, upper : int
        Contour counts.
    count : int
        Exact number of candidates over every feasible number of singular points.
    best_costs : tuple of float
        The costs of the best and the second-best candidate (one, or none, when there are fewer).
    confidence : float or None
        Calibrated probability that the best candidate is right (None without calibration).
    context_best : tuple or None
        The components of the whole-stack choice's candidate here (the first of the ranking in
        context, :meth:`ContourStack.ranked_in_context`); None where that is not computed
        (another objective, a stack with gaps).
    context_confidence : float or None
        Calibrated probability that ``context_best`` is right.
    """

    index: int
    z: tuple
    lower: int
    upper: int
    count: int
    best_costs: tuple
    confidence: float | None = None
    context_best: tuple | None = None
    context_confidence: float | None = None

    @property
    def close_call(self) -> bool:
        """The best candidate may well be wrong: confidence below :data:`CONFIDENCE_THRESHOLD`
        (or, without a calibration, the best two costs within :data:`AMBIGUITY_MARGIN`)."""
        if self.confidence is not None:
            return self.confidence < CONFIDENCE_THRESHOLD
        if len(self.best_costs) < 2:
            return False
        c1, c2 = self.best_costs
        return (c2 - c1) <= AMBIGUITY_MARGIN * max(abs(c2), 1e-12)


def _key(cand) -> tuple:
    return tuple(cand.components)


class SelectorSession:
    """A stack, the rankings of its interspaces and the surface of the current choices.

    Parameters
    ----------
    stack : ContourStack
        At least two slices.
    topology : str, path or sequence of Candidate, optional
        The starting choices: ``"auto"`` (default), a topology file, or candidates.
    save_path : path, optional
        Where :meth:`save` writes the topology file (fixed here; no caller names another).
    **options
        ``reconstruct`` options (``objective``, ``smoothing``, ``end_caps``, ``joins``,
        ``gaps``, ``search_time``); the same as ``toposlice reconstruct`` takes, so that
        replaying the saved file gives the same surface.

    Notes
    -----
    Thread-safe: every method takes the session's lock. ``version`` grows by one with each
    change of the choices.
    """

    def __init__(self, stack, topology="auto", *, save_path=None, **options):
        from ..mesh.reconstruct import reconstruct

        if len(stack.slices) < 2:
            raise ArgumentError("the selector needs at least two slices (one interspace) to choose for")
        self.stack = stack
        self.save_path = save_path
        self.options = {k: v for k, v in options.items() if v is not None}
        self.objective = self.options.get("objective", "overlap")
        self._lock = threading.RLock()
        self._rankings: dict = {}
        self._censuses: dict = {}
        self.version = 0
        r = reconstruct(stack, topology, **self.options)
        self._built = {"smoothed": r, "initial": None}
        self._initial_for = -1
        self._summaries = self._summarise()
        self._topologies = None

    # ---- rankings -------------------------------------------------------------------------
    def ranking(self, i: int, k: int = 20, singularities: int | None = None):
        """The ``k`` best candidates of interspace ``i`` (cached; a deeper request re-ranks)."""
        i = self._interspace(i)
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= MAX_CANDIDATES:
            raise OutOfRangeError(f"k must be an integer from 1 to {MAX_CANDIDATES}, got {k!r}")
        if singularities is not None and (isinstance(singularities, bool) or not isinstance(singularities, (int, np.integer))
                                          or singularities < 0):
            raise OutOfRangeError(f"singularities must be a non-negative integer, got {singularities!r}")
        key = (i, None if singularities is None else int(singularities))
        with self._lock:
            have = self._rankings.get(key)
        # a ranking asked for at least k serves (fewer came back only when there are no more)
        if have is not None and have[1] >= k:
            return have[0]
        it = self.stack.interspaces[i]
        r = it.ranked(int(k), singularities=key[1], objective=self.objective,
                      time_limit=self.options.get("search_time"))
        with self._lock:
            self._rankings[key] = (r, int(k))
        return r

    def _summarise(self) -> list:
        from ..parallel import in_parallel

        its = self.stack.interspaces
        ranked = in_parallel([lambda i=i: self.ranking(i, 20) for i in range(len(its))])
        contexts = self._contexts(ranked)
        out = []
        for it, r, ctx in zip(its, ranked, contexts):
            cs = tuple(float(c.cost) for c in r.candidates[:2])
            try:
                total = sum(self._census(it.index).values())
            except Exception:  # beyond exact counting: the ranking's own total, if any
                total = r.total if r.total is not None else -1
            out.append(InterspaceSummary(it.index, (float(it.lower.z), float(it.upper.z)), len(it.lower),
                                         len(it.upper), int(total), cs, r.confidence,
                                         None if ctx is None else _key(ctx.best),
                                         None if ctx is None else ctx.confidence))
        return out

    def _contexts(self, ranked) -> list:
        """The ranking in context of every interspace (on the rankings of 20 the list shows),
        where it is calibrated: the default objective, no gap."""
        from ..mesh.reconstruct import WHOLE_STACK_LIMIT
        from ..topology.stack_topology import in_context_or_none

        if self.objective != "overlap":
            return [None] * len(ranked)
        return in_context_or_none(self.stack, ranked, time_limit=self.options.get("search_time"),
                                  limit=WHOLE_STACK_LIMIT)

    def _census(self, i: int) -> dict:
        """Interspace ``i``'s count per number of singular points (computed once)."""
        with self._lock:
            have = self._censuses.get(i)
        if have is None:
            have = self.stack.interspaces[i].census()
            with self._lock:
                self._censuses[i] = have
        return have

    def _interspace(self, i) -> int:
        n = len(self.stack.slices) - 1
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < n:
            raise OutOfRangeError(f"interspace {i!r} does not exist: the stack has {n} (0..{n - 1})")
        return int(i)

    def rank_of(self, i: int, cand) -> int | None:
        """The rank of ``cand`` in interspace ``i``'s free ranking (the number of singular
        points chosen by the objective), or None when it is not among the first
        :data:`RANK_LOOKUP`."""
        key = _key(cand)
        for k in (20, RANK_LOOKUP):
            r = self.ranking(i, k)
            for c in r.candidates:
                if _key(c) == key:
                    return int(c.rank)
            if len(r.candidates) < k:
                return None
        return None

    # ---- the current choice ---------------------------------------------------------------
    @property
    def reconstruction(self):
        """The surface of the current choices (with the session's smoothing)."""
        with self._lock:
            return self._built["smoothed"]

    @property
    def choices(self) -> tuple:
        return self.reconstruction.choices

    def choose(self, i: int, rank: int, singularities: int | None = None) -> dict:
        """Choose candidate ``rank`` (0-based) of interspace ``i``'s ranking (at
        ``singularities`` when given) and rebuild what the change touches; returns :meth:`state`."""
        i = self._interspace(i)
        if isinstance(rank, bool) or not isinstance(rank, (int, np.integer)) or not 0 <= rank < MAX_CANDIDATES:
            raise OutOfRangeError(f"rank must be an integer from 0 to {MAX_CANDIDATES - 1}, got {rank!r}")
        r = self.ranking(i, int(rank) + 1, singularities)
        if rank >= len(r.candidates):
            raise OutOfRangeError(f"interspace {i} has {len(r.candidates)} candidate(s)"
                                  + (f" with {singularities} singular point(s)" if singularities is not None else "")
                                  + f"; rank {rank} does not exist (ranks are 0-based)")
        cand = r.candidates[int(rank)]
        with self._lock:
            cur = self._built["smoothed"]
            if _key(cur.choices[i]) != _key(cand):
                self._apply(cur.rechoose(i, cand))
            return self.state()

    def apply_topology(self, choices) -> dict:
        """Use a whole-stack topology (one candidate per interspace, or a topology file)."""
        with self._lock:
            self._apply(self._built["smoothed"].with_topology(choices))
            return self.state()

    def constrain(self, components: int | None = None, genus: int | None = None) -> dict:
        """Apply the cheapest whole-stack topology with ``components`` pieces and total
        ``genus`` (``best_topology``); raises InfeasibleConstraintError when there is none."""
        for name, v in (("components", components), ("genus", genus)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < (1 if name == "components" else 0)):
                raise ArgumentError(f"{name} must be {'a positive' if name == 'components' else 'a non-negative'} "
                                    f"integer or null, got {v!r}")
        if components is None and genus is None:
            raise ArgumentError("give components, genus or both")
        from ..mesh.reconstruct import counted_caps

        caps = counted_caps(self.options.get("end_caps", "smooth"), self.options.get("joins", "morph"))
        best = self.stack.best_topology(components=components, genus=genus, objective=self.objective, caps=caps,
                                        time_limit=self.options.get("search_time"))
        return self.apply_topology(best.topology.choices)

    def topologies(self, k: int = 5) -> list:
        """The ``k`` best whole-stack topologies: dicts of cost, components, genus and how
        many interspaces differ from the current choice."""
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 1 <= k <= 50:
            raise OutOfRangeError(f"k must be an integer from 1 to 50, got {k!r}")
        with self._lock:
            if self._topologies is None or len(self._topologies) < k:
                self._topologies = list(self.stack.topologies(int(k), objective=self.objective))
            tops = self._topologies[:k]
            cur = [_key(c) for c in self.choices]
            return [{"index": j, "cost": float(t.cost), "components": int(t.components), "genus": int(t.genus),
                     "differs": sum(_key(a) != b for a, b in zip(t.choices, cur))} for j, t in enumerate(tops)]

    def apply_whole(self, j: int) -> dict:
        """Apply topology ``j`` of :meth:`topologies`."""
        with self._lock:
            if self._topologies is None:
                self.topologies(max(5, int(j) + 1) if isinstance(j, int) and 0 <= j < 50 else 5)
            if isinstance(j, bool) or not isinstance(j, (int, np.integer)) or not 0 <= j < len(self._topologies):
                raise OutOfRangeError(f"whole-stack topology {j!r} does not exist (0..{len(self._topologies) - 1})")
            return self.apply_topology(self._topologies[int(j)].choices)

    def _apply(self, r) -> None:
        self._built["smoothed"] = r
        self.version += 1

    def save(self) -> str:
        """Write the topology file of the current choices to the path fixed at launch."""
        from ..topology.topology_file import save_topology

        if self.save_path is None:
            raise ArgumentError("this session was started without a path to save to")
        with self._lock:
            r = self._built["smoothed"]
            save_topology(self.save_path, r.choices, r.singular_points)
        return str(self.save_path)

    # ---- what the page shows --------------------------------------------------------------
    def state(self) -> dict:
        """The choices and the surface's status."""
        with self._lock:
            r = self._built["smoothed"]
            rep = r.report
            chosen = []
            for i, c in enumerate(r.choices):
                chosen.append({"rank": self.rank_of(i, c), "singularities": c.singularities,
                               "components": [[list(a), list(b)] for a, b in c.components]})
            vol = r.volume
            return {
                "version": self.version,
                "choices": [c["rank"] for c in chosen],
                "chosen": chosen,
                "components": int(rep.components),
                "genus": None if rep.genus is None else int(rep.genus),
                "closed": bool(rep.ok),
                "self_intersections": int(rep.self_intersections),
                "volume_mm3": float(vol) if math.isfinite(vol) else None,
                "vertices": int(len(r.vertices)),
                "faces": int(len(r.faces)),
                "warnings": list(r.warnings),
                "ambiguous": [self._ambiguous(i, chosen[i]["rank"], r.choices[i]) for i in range(len(chosen))],
            }

    def _ambiguous(self, i: int, rank, choice) -> bool:
        s = self._summaries[i]
        if s.context_best is not None and _key(choice) == s.context_best:
            return s.context_confidence < CONFIDENCE_THRESHOLD
        return s.close_call or rank != 0

    def overview(self) -> dict:
        """The stack: slices (z, contours as point lists, contour trees) and interspaces."""
        st = self.stack
        slices = [{"index": k, "z": float(s.z), "tree": list(s.contour_tree()),
                   "contours": [np.round(np.asarray(c, dtype=np.float64), 3).tolist() for c in s.contours]}
                  for k, s in enumerate(st.slices)]
        state = self.state()
        its = []
        for s, rank, amb in zip(self._summaries, state["choices"], state["ambiguous"]):
            its.append({"index": s.index, "z": list(s.z), "lower": s.lower, "upper": s.upper,
                        "count": str(s.count) if s.count >= 0 else None, "chosen_rank": rank,
                        "best_costs": list(s.best_costs), "close_call": s.close_call, "confidence": s.confidence,
                        "context_confidence": s.context_confidence, "ambiguous": amb})
        return {"name": st.source.get("structure") or st.source.get("path") or "stack", "units": st.units,
                "slices": slices, "interspaces": its, "options": {k: v for k, v in self.options.items()},
                "save_path": None if self.save_path is None else str(self.save_path)}

    def candidates(self, i: int, k: int = 20, singularities: int | None = None) -> dict:
        """The ``k`` best candidates of interspace ``i`` with their singular points placed."""
        from ..mesh.reconstruct import interspace_places

        i = self._interspace(i)
        r = self.ranking(i, k, singularities)
        it = self.stack.interspaces[i]
        cur = _key(self.choices[i])
        out = []
        for c in r.candidates[:k]:
            places = [{"kind": p.kind, "side": p.side, "contours": list(p.contours),
                       "position": [float(x) for x in p.position]} for p in interspace_places(it, c)]
            words = describe_candidate(c)
            out.append({"rank": int(c.rank), "cost": float(c.cost), "singularities": c.singularities,
                        "components": [[list(a), list(b)] for a, b in c.components],
                        "lower_e0": list(c.lower_e0), "upper_e0": list(c.upper_e0),
                        "singular_points": [{"kind": p.kind, "side": p.side, "contours": list(p.contours),
                                             "joined": [list(p.joined[0]), list(p.joined[1])]}
                                            for p in c.singular_points],
                        "places": places, "words": words, "chosen": _key(c) == cur})
        census = self._census(i)
        return {"interspace": i, "k": int(k), "singularities": singularities, "exhaustive": bool(r.exhaustive),
                "method": r.method, "total": str(sum(census.values())) if singularities is None
                else str(census.get(int(singularities), 0)),
                "feasible_singularities": sorted(int(s) for s in census), "candidates": out}

    def mesh(self, kind: str = "smoothed"):
        """``(vertices, faces, version)`` of the current surface, ``kind`` one of
        :data:`MESH_KINDS` (the initial mesh is rebuilt incrementally when asked for)."""
        if kind not in MESH_KINDS:
            raise ArgumentError(f"unknown mesh kind {kind!r}; allowed: {', '.join(map(repr, MESH_KINDS))}")
        with self._lock:
            r = self._built["smoothed"]
            if kind == "initial":
                from ..mesh.reconstruct import reconstruct

                if self._initial_for != self.version:
                    old = self._built["initial"]
                    opts = dict(self.options, smoothing="none")
                    self._built["initial"] = (old.with_topology(r.choices) if old is not None
                                              else reconstruct(self.stack, r.choices, **opts))
                    self._initial_for = self.version
                r = self._built["initial"]
            return r.vertices, r.faces, self.version

