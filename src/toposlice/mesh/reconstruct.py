"""From a stack and a chosen topology to a closed triangle mesh (SPEC §7): the public
:func:`reconstruct` and :class:`Reconstruction`. The stages are in :mod:`toposlice.mesh.pipeline`
(topology, layout, one block per interspace and per end, assembly and verification,
smoothing, last touches), the parts and their ways in :mod:`toposlice.mesh.parts`, the component
frames in :mod:`toposlice.mesh.frames`, the repair and untangling in :mod:`toposlice.mesh.repair`.

- Every input contour's points are mesh vertices (they come first, in stack order, and
  never move); contours run counter-clockwise around material (holes, at even depth, are
  reversed), so that all faces point out of the solid.
- A one-to-one part (one lower contour, one upper contour) is a minimal-area band (Fuchs,
  Kedem, Uselton; the Rust core, tiled on every core).
- ``joins="morph"`` (default): a part that joins contours, a vanishing contour (a dome to half
  the spacing, nested ones lower) and, with ``end_caps="smooth"``, each material region of
  the end slices (a dome over it) are the zero set of a morph of the part's own signed
  distances (:mod:`toposlice.mesh.morph`), stitched to the exact contours. The intermediate
  contours are its level sets, shaped by both sides (and bent as the neighbouring slices go);
  where no variant of the morph has the topology the candidate asks for, that part is built
  as with ``"bridge"``. The morph places a join where the two sides' shapes meet; ``e1_pc``
  joins it cannot make by itself are opened by corridors at their SPEC §7 heights.
- ``joins="bridge"``: SPEC §7 literally. The contours of a block are merged in the candidate's
  join order into one composite contour, bridged at their closest points through two new
  vertices over the bridge (the e1 singular point, lifted into the interspace, the side's
  joins spaced evenly between the slice and the middle) and a four-triangle saddle patch; a
  vanishing contour is closed by a cone to its centroid; smooth end caps are cones contour by
  contour.
- ``end_caps="flat"`` closes each material region of the end slices in its plane (ear
  clipping, mapbox-earcut), so that a ring stays a ring; ``"none"`` leaves them open.
- Parts whose faces cross the rest are rebuilt each other way in turn, kept only when they
  cross less (a stitch by minimal area; a one-to-one band sheared onto its centroids or by a
  morph whose two sides move toward each other; a bridged component with the other bridge
  choice or lower saddles; lower domes, cones or a flat cap). What still crosses is untangled
  in the core by edge flips and by moving built vertices (never an input point or a contour
  edge). Then the mesh is checked (closed, oriented, manifold, crossings) and its components
  and genus must be the chosen Reeb graph's, else ``InternalError``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .. import _core
from ..errors import OutOfRangeError
from ..geometry.frame import stack_frame, to_patient
from ..geometry.predicates import nearest_on_polygon
from ..topology.ranking import inexact_note
from .check import MeshReport, check_mesh, mesh_area, mesh_volume
from .parts import _centroid

__all__ = ["Reconstruction", "PlacedSingularPoint", "reconstruct", "singular_point_places", "END_CAPS", "JOINS"]

END_CAPS = ("smooth", "flat", "none")
JOINS = ("morph", "bridge")
GAPS = ("split", "bridge", "error")


@dataclass(frozen=True)
class PlacedSingularPoint:
    """A singular point of the chosen topology where SPEC §7 places it.

    Attributes
    ----------
    interspace : int
        Index of the interspace (between slices ``interspace`` and ``interspace + 1``).
    kind : {"e0", "e1_si", "e1_pc"}
    side : {"lower", "upper"}
        The slice whose contours it concerns.
    contours : tuple of int
        The input contours involved (of that slice).
    position : (3,) float64
        ``x, y``: for e0 the area centroid of the vanishing contour, for e1 the midpoint of the
        closest points of the two joining contours; ``z``: the side's singular points of one
        component spaced evenly from the slice toward the middle of the interspace, in
        operator order (a vanishing contour inside another one lower). These are the
        planes' own coordinates; the position is then mapped to patient coordinates when the
        stack has a frame (planes that are not axial, :mod:`toposlice.geometry.frame`).
    """

    interspace: int
    kind: str
    side: str
    contours: tuple
    position: np.ndarray


def singular_point_places(stack, choices) -> tuple:
    """SPEC §7 places of every singular point of ``choices`` (one candidate per interspace):
    a tuple of :class:`PlacedSingularPoint`. ``joins="bridge"`` builds its saddles and cones
    there; the default morph makes the same topology with its joins where the shapes meet.

    Examples
    --------
    >>> from toposlice.stack import ContourStack
    >>> square, diamond = [[0, 0], [2, 0], [2, 2], [0, 2]], [[3, 1], [4, 0], [5, 1], [4, 2]]
    >>> st = ContourStack.from_slices([(0.0, [square, diamond]), (4.0, [[[0, 0], [5, 0], [5, 2], [0, 2]]])])
    >>> p, = singular_point_places(st, [st.interspaces[0].ranked(1).best])
    >>> p.kind, p.side, p.position.tolist()
    ('e1_si', 'lower', [2.5, 1.0, 1.0])
    """
    return tuple(p for it, cand in zip(stack.interspaces, choices) for p in interspace_places(it, cand))


def interspace_places(it, cand) -> tuple:
    """The :class:`PlacedSingularPoint` s of one interspace's candidate (see
    :func:`singular_point_places`)."""
    from .frames import component_frames, e0_height

    out = []
    h = it.spacing
    frames = component_frames(it, cand)
    for side, sl, z0, sgn, e0 in (("lower", it.lower, it.lower.z, 1.0, cand.lower_e0),
                                  ("upper", it.upper, it.upper.z, -1.0, cand.upper_e0)):
        if e0:
            dep = sl.depths()
            top = min(dep[j] for j in e0)
            for j in e0:
                c = _centroid(np.asarray(sl.contours[j]))
                z = e0_height(z0, sgn, h, dep[j] - top)
                out.append(PlacedSingularPoint(it.index, "e0", side, (j,), np.array([c[0], c[1], z])))
        for fr in frames:
            sf = fr.lower if side == "lower" else fr.upper
            for k, p in enumerate(sf.joins, start=1):
                best = None
                for a in p.joined[0]:
                    for b in p.joined[1]:
                        for x, y in ((a, b), (b, a)):  # the closest pair, from either side
                            q, d = nearest_on_polygon(sl.contours[x], sl.contours[y])
                            m = int(np.argmin(d))
                            if best is None or d[m] < best[0]:
                                best = (float(d[m]), 0.5 * (np.asarray(sl.contours[x])[m] + q[m]))
                out.append(PlacedSingularPoint(it.index, p.kind, side, p.contours,
                                               np.array([best[1][0], best[1][1], sf.join_height(k, h)])))
    return tuple(out)


@dataclass(frozen=True)
class Reconstruction:
    """A reconstructed surface.

    Change one interspace's choice with :meth:`rechoose` (or the whole topology with
    :meth:`with_topology`): only what the change touches is rebuilt.

    Attributes
    ----------
    vertices : (V, 3) float64
        In the stack's units, patient coordinates (a stack with ``source["frame"]``, built in
        the planes' own frame, is mapped back by it).
    faces : (F, 3) int64
        Outward oriented (for ``end_caps="smooth"``, a closed surface).
    choices : tuple of Candidate
        The candidate used for every interspace.
    report : MeshReport
        Closed, oriented, manifold, components and genus of the mesh.
    smoothing : str
        The smoothing applied.
    singular_points : tuple of PlacedSingularPoint
        The chosen topology's singular points where SPEC §7 places them (see
        :func:`singular_point_places`).
    joins, end_caps : str
        How the surface was built (another way than asked when the asked one could not make
        the chosen topology; ``warnings`` says so).
    warnings : tuple of str
        What the user should know of this result (a ranking that was not exact, a gap between
        planes, smoothing left out); the CLI prints each on standard error.
    """

    vertices: np.ndarray
    faces: np.ndarray
    choices: tuple
    report: MeshReport
    smoothing: str = "none"
    singular_points: tuple = ()
    warnings: tuple = ()
    joins: str = "morph"
    end_caps: str = "smooth"
    _session: object = field(default=None, repr=False, compare=False)

    @property
    def volume(self) -> float:
        """Enclosed volume (units³) of a closed mesh."""
        return mesh_volume(self.vertices, self.faces)

    @property
    def area(self) -> float:
        return mesh_area(self.vertices, self.faces)

    def mask(self, spacing, origin=None, shape=None):
        """Voxel mask of the surface: ``(mask (I, J, K) bool, origin (3,))`` (see
        :func:`toposlice.mesh.voxelize.voxel_mask`)."""
        from .voxelize import voxel_mask

        return voxel_mask(self.vertices, self.faces, spacing, origin, shape)

    def vertex_normals(self) -> np.ndarray:
        """(V, 3) float64: unit outward normals of the vertices (angle-weighted, see
        :func:`toposlice.io.mesh_files.vertex_normals`)."""
        from ..io.mesh_files import vertex_normals

        return vertex_normals(self.vertices, self.faces)

    def to_trimesh(self):
        """The surface as a :class:`trimesh.Trimesh` (needs ``trimesh``), vertices and faces
        as they are (not merged or reordered), with the vertex normals."""
        from ..io._common import require

        trimesh = require("trimesh", purpose="Reconstruction.to_trimesh", extra="mesh")
        return trimesh.Trimesh(vertices=self.vertices.copy(), faces=self.faces.copy(),
                               vertex_normals=self.vertex_normals(), process=False, validate=False)

    def to_pyvista(self):
        """The surface as a :class:`pyvista.PolyData` (needs ``pyvista``), with the vertex
        normals as the point data ``"Normals"`` and the component of each face as the cell
        data ``"component"``."""
        from ..io._common import require

        pv = require("pyvista", purpose="Reconstruction.to_pyvista", extra="pyvista")
        f = np.hstack([np.full((len(self.faces), 1), 3, dtype=np.int64), self.faces]).reshape(-1)
        mesh = pv.PolyData(self.vertices.copy(), f)
        mesh.point_data["Normals"] = self.vertex_normals()
        mesh.point_data.active_normals_name = "Normals"
        mesh.cell_data["component"] = self.face_components()
        return mesh

    def face_components(self) -> np.ndarray:
        """(F,) int64: the connected component of each face, numbered 0, 1, ... in the order of
        their first faces; faces meet through the vertices of the written (float32-welded)
        mesh, as :attr:`report` counts them."""
        from .. import _core
        from .check import vertex_components

        if len(self.faces) == 0:
            return np.zeros(0, dtype=np.int64)
        _, inv = _core.weld_float32(np.ascontiguousarray(self.vertices, dtype=np.float64))
        f = np.asarray(inv, dtype=np.int64)[self.faces]
        lab = vertex_components(f)[f[:, 0]]
        _, first, inverse = np.unique(lab, return_index=True, return_inverse=True)
        rank = np.empty(len(first), dtype=np.int64)
        rank[np.argsort(first)] = np.arange(len(first))
        return rank[inverse]

    def mask_on(self, grid) -> np.ndarray:
        """Voxel mask of the surface on an image grid: ``(I, J, K) bool`` (see
        :func:`toposlice.mesh.voxelize.mask_on_grid`; a CT's grid comes from
        :func:`toposlice.io.reference.read_grid`)."""
        from .voxelize import mask_on_grid

        return mask_on_grid(self.vertices, self.faces, grid)

    def rechoose(self, interspace: int, candidate) -> "Reconstruction":
        """The surface with interspace ``interspace`` built for ``candidate`` instead, every
        other choice kept.

        Only the parts the change touches are rebuilt (the interspace and its neighbours, whose
        morphs bend toward it, and their smoothing); the result equals
        ``reconstruct(stack, new_choices, ...)`` with this reconstruction's options, vertex for
        vertex.

        Parameters
        ----------
        interspace : int
            Its index (``0 .. len(choices) - 1``).
        candidate : Candidate
            A candidate of that interspace (``stack.interspaces[interspace]``'s candidates,
            e.g. from ``ranked``).

        Examples
        --------
        >>> from toposlice.demo import sample_stacks
        >>> st = sample_stacks()["ring"]
        >>> r = reconstruct(st)
        >>> second = st.interspaces[0].ranked(2).candidates[1]
        >>> r.rechoose(0, second).choices[0] == second
        True
        """
        from ..errors import ArgumentError

        session = self._session
        if session is None:
            raise ArgumentError("this reconstruction has no interspaces to choose for (a single plane)")
        n = len(self.choices)
        if isinstance(interspace, bool) or not isinstance(interspace, (int, np.integer)) or not 0 <= interspace < n:
            raise OutOfRangeError(f"interspace must be an integer from 0 to {n - 1}, got {interspace!r}")
        choices = list(self.choices)
        choices[int(interspace)] = candidate
        return self.with_topology(choices)

    def with_topology(self, topology) -> "Reconstruction":
        """The surface for another whole-stack topology (a sequence of one candidate per
        interspace, or a topology file), rebuilding only the interspaces whose choice (or a
        neighbour's) changed; equal to a full :func:`reconstruct` with the same options."""
        from ..errors import ArgumentError

        session = self._session
        if session is None:
            raise ArgumentError("this reconstruction has no interspaces to choose for (a single plane)")
        stack, options = session["stack"], session["options"]
        if isinstance(topology, (str, bytes)) or hasattr(topology, "__fspath__"):
            from ..topology.topology_file import load_topology

            topology = load_topology(topology, stack)
        return reconstruct(stack, _checked_choices(stack, topology), **options, _old=session["state"])


#: The ``topology`` strings: the whole-stack choice, or each interspace's own best.
TOPOLOGY_MODES = ("auto", "local")
#: How many candidates of each interspace the whole-stack choice lists first, and at most.
WHOLE_STACK_START = 5
WHOLE_STACK_LIMIT = 80


def counted_caps(end_caps: str = "smooth", joins: str = "morph") -> str:
    """How the whole-stack programmes should count the end caps that these options build:
    ``"contours"`` for SPEC §7's cone over each end contour (smooth caps with bridges), else
    ``"regions"`` (one cap per material region)."""
    return "contours" if (end_caps == "smooth" and joins == "bridge") else "regions"


def reconstruct(stack, topology="auto", *, objective: str = "overlap", end_caps: str = "smooth",
                smoothing: str = "interpolating", joins: str = "morph", components: int | None = None,
                genus: int | None = None, progress=None, thickness: float | None = None,
                gaps: str = "split", search_time: float | None = None, _warnings=(), _old=None) -> Reconstruction:
    """Build the closed surface of a stack for a topology.

    Parameters
    ----------
    stack : ContourStack
    topology : "auto", "local", sequence of Candidate, or path
        ``"auto"``: the best whole-stack topology: the least sum of the interspaces' costs by
        ``objective`` plus a price for each handle and each extra component
        (:func:`toposlice.topology.stack_topology.best_priced`, prices
        :data:`~toposlice.topology.stack_topology.PRICES`), or the cheapest under the
        ``components``/``genus`` constraints when given; ``"local"``: each interspace's own
        best candidate; a sequence: one candidate per interspace; a path: a topology file
        written by ``--save-topology`` / :func:`toposlice.topology.topology_file.save_topology`.
    objective : {"overlap", "paper"}
    end_caps : {"smooth", "flat", "none"}
        ``"smooth"``: a dome over each end region (an outer contour minus its holes; with
        ``joins="bridge"``, a cone over each end contour, SPEC §7 contour by contour);
        ``"flat"``: each end region closed in its plane; ``"none"`` leaves the first and last
        slices open (the surface is then not closed).
    smoothing : {"interpolating", "loop", "none"}
        See :mod:`toposlice.mesh.smoothing`; the default still passes through every contour.
    joins : {"morph", "bridge"}
        How a component that is not a one-to-one band (joins, a vanishing contour, a smooth
        end cap) is built. ``"morph"``: the zero set of a morph of the component's own signed
        distances (:mod:`toposlice.mesh.morph`), stitched to the contours, wherever it has the
        topology the candidate asks for (else ``"bridge"`` for that component); ``"bridge"``:
        SPEC §7 literally, contours bridged at their closest points with the singular points at
        evenly spaced heights, and cones to the centroids of vanishing contours.
    progress : callable, optional
        Called as ``progress(done, total, what)`` as the interspaces are built and the mesh is
        checked and smoothed (the CLI draws a bar with it).
    thickness : float, optional
        For a stack of a single plane only: the thickness of the slab it stands for
        (default: ``stack.source["slice_spacing"]``, which the label-volume reader sets to the
        voxel size and the RTSTRUCT reader to the plane spacing of the file's other
        structures). The slab is centred on the plane: ``end_caps="flat"`` closes it by two
        copies of the contours ``thickness / 2`` above and below; ``"smooth"`` puts the copies
        at ``thickness / 4`` and its domes reach ``thickness / 2``.
    gaps : {"split", "bridge", "error"}
        What to do at a gap, an interspace far wider than the stack's usual spacing
        (:meth:`ContourStack.gaps`: planes left out). ``"split"`` (default): with
        ``topology="auto"`` every contour of both sides closes there (the surface stops on both
        sides of the gap, as a planning system's volume does), with a warning; ``"bridge"``:
        ranked and joined like any interspace, with a warning; ``"error"``: refused
        (:class:`~toposlice.errors.ContourError`).
    search_time : float, optional
        Seconds for the exact ranking of one interspace (default
        :data:`toposlice.topology.ranking.SEARCH_TIME_LIMIT`); an interspace not ranked
        exactly in that time is ranked by its clusters of nearby contours, with a warning.

    Returns
    -------
    Reconstruction
        ``vertices (V, 3) float64``, ``faces (F, 3) int64`` (outward), the ``choices`` used,
        a ``report`` (closed, oriented, manifold, components, genus) and ``volume``.

    Examples
    --------
    >>> from toposlice.demo import sample_stacks
    >>> r = reconstruct(sample_stacks()["ring"])
    >>> r.report.ok, r.report.components, r.report.genus
    (True, 1, 1)
    """
    ways = [(joins, end_caps)]
    if joins == "morph":
        ways.append(("bridge", end_caps))
    if end_caps == "smooth":
        ways += [(j, "flat") for j in ("morph", "bridge") if (j, "flat") not in ways]
    from ..errors import InternalError

    first = None
    for n, (j, caps) in enumerate(ways):
        try:
            r = _reconstruct(stack, topology, objective=objective, end_caps=caps, smoothing=smoothing, joins=j,
                             components=components, genus=genus, progress=progress, thickness=thickness,
                             gaps=gaps, search_time=search_time, _warnings=_warnings, _old=_old)
        except InternalError as e:
            if first is None:
                first = e
            if getattr(e, "choices", None) is None:
                raise
            topology = e.choices  # the same topology, built another way
            continue
        if r._session is not None:  # what a rebuild needs: the stack and the options asked for
            r._session["options"] = dict(objective=objective, end_caps=end_caps, smoothing=smoothing, joins=joins,
                                         thickness=thickness, gaps=gaps, search_time=search_time)
        if n:
            r = _with_warning(r, f"built with joins={j!r} and end_caps={caps!r}: with joins={joins!r} and "
                                 f"end_caps={end_caps!r} the mesh was not the chosen topology's ({first})")
        return r
    raise first


def require_closed(r: Reconstruction, where) -> None:
    """Raise :class:`~toposlice.ToposliceError` (naming ``where``, the input) unless the surface
    is a closed manifold once written: what the command line and the batch check before they
    write a file."""
    from ..errors import ToposliceError

    rep = r.report
    if not rep.ok:
        raise ToposliceError(f"{where}: the surface is not a closed manifold once written (closed={rep.closed}, "
                             f"manifold={rep.vertex_manifold}, {rep.degenerate_faces} zero-area faces); "
                             "nothing was written")


def _with_warning(r: Reconstruction, text: str) -> Reconstruction:
    from dataclasses import replace

    return replace(r, warnings=r.warnings + (text,))


def _reconstruct(stack, topology="auto", *, objective: str = "overlap", end_caps: str = "smooth",
                smoothing: str = "interpolating", joins: str = "morph", components: int | None = None,
                genus: int | None = None, progress=None, thickness: float | None = None,
                gaps: str = "split", search_time: float | None = None, _warnings=(), _old=None) -> Reconstruction:
    """One build (see :func:`reconstruct`)."""
    from ..errors import ContourError

    if len(stack.slices) == 0:
        raise ContourError(f"{_name(stack)}: the stack is empty (no slice has a contour); nothing to reconstruct",
                           path=stack.source.get("path"))
    if len(stack.slices) == 1:
        return _slab(stack, thickness, objective=objective, end_caps=end_caps, smoothing=smoothing, joins=joins,
                     progress=progress)
    if gaps not in GAPS:
        raise OutOfRangeError(f"unknown gaps {gaps!r}; allowed: {', '.join(map(repr, GAPS))}")
    notes: list = list(_warnings)
    gap_at = stack.gaps()
    if gap_at:
        said = stack.describe_gaps()
        if gaps == "error":
            raise ContourError(f"{_name(stack)}: {said} (gaps='split' or 'bridge' to go on)",
                               path=stack.source.get("path"), slice=gap_at[0], z=stack.slices[gap_at[0]].z)
        notes.append(f"{said}; " + ("the surface is closed on both sides of it (gaps='split'; 'bridge' joins "
                                    "across it)" if gaps == "split" else "joined across it (gaps='bridge')"))
    mode = topology if isinstance(topology, str) and topology in TOPOLOGY_MODES else None
    choices = None if mode is not None else topology
    if isinstance(choices, (str, bytes)) or hasattr(choices, "__fspath__"):
        from ..topology.topology_file import load_topology

        choices = load_topology(choices, stack)
    from .smoothing import SMOOTHING

    if smoothing not in SMOOTHING:
        raise OutOfRangeError(f"unknown smoothing {smoothing!r}; allowed: {', '.join(map(repr, SMOOTHING))}")
    if end_caps not in END_CAPS:
        raise OutOfRangeError(f"unknown end_caps {end_caps!r}; allowed: {', '.join(map(repr, END_CAPS))}")
    if joins not in JOINS:
        raise OutOfRangeError(f"unknown joins {joins!r}; allowed: {', '.join(map(repr, JOINS))}")
    its = stack.interspaces
    split = {g: len(its[g].lower) + len(its[g].upper) for g in gap_at} if gaps == "split" else {}
    if choices is None:
        caps = counted_caps(end_caps, joins)
        if components is not None or genus is not None:
            choices = stack.best_topology(components=components, genus=genus, objective=objective,
                                          caps=caps, singularities=split or None,
                                          time_limit=search_time).topology.choices
        else:
            from ..parallel import in_parallel

            if progress is not None:
                progress(0, len(its) + 2, "ranking")
            # the core releases the interpreter while it ranks: every interspace on every core
            k = 1 if mode == "local" else WHOLE_STACK_START
            ranked = in_parallel([lambda it=it: it.ranked(k, objective=objective, singularities=split.get(it.index),
                                                          time_limit=search_time) for it in its])
            for it, r in zip(its, ranked):
                if not r.exhaustive:
                    notes.append(inexact_note(it, r, search_time))
            if mode == "local":
                choices = [r.best for r in ranked]
            else:
                from ..topology.stack_topology import best_priced

                chosen = best_priced(stack, singularities=split or None, objective=objective, caps=caps,
                                     time_limit=search_time, rankings=ranked, limit=WHOLE_STACK_LIMIT)
                if not chosen.exact:
                    deep = [i for i, n in enumerate(chosen.candidates_considered) if n >= WHOLE_STACK_LIMIT]
                    notes.append("whole-stack topology: the best over the "
                                 f"{WHOLE_STACK_LIMIT} best candidates of interspace(s) "
                                 f"{', '.join(map(str, deep[:8]))}{' ...' if len(deep) > 8 else ''}; not proved "
                                 "optimal beyond them (topology='local' chooses each interspace alone)"
                                 if deep else "whole-stack topology: a ranking was not exact, so neither is the choice")
                choices = list(chosen.topology.choices)
                choices = _checked_choices(stack, choices)
                options = dict(joins=joins, end_caps=end_caps, smoothing=smoothing)
                r = _build(stack, choices, options, notes, progress, _old)
                return _buildable(stack, r, ranked, options, notes, progress,
                                  dict(singularities=split or None, objective=objective, caps=caps,
                                       time_limit=search_time, limit=WHOLE_STACK_LIMIT))
    choices = _checked_choices(stack, choices)
    return _build(stack, choices, dict(joins=joins, end_caps=end_caps, smoothing=smoothing), notes, progress, _old)


#: Times the automatic topology is chosen again when its surface crosses itself (see
#: :func:`_buildable`).
BUILDABLE_TRIES = 3


#: What each handle costs on top of its price when a choice made again to avoid a crossing
#: would add one (see :func:`_buildable`): far more than any difference of interspace costs,
#: so that the choice with the fewest handles is taken.
FEWEST_HANDLES_SURCHARGE = 1e3


def _near_crossings(r: Reconstruction, n_its: int) -> list:
    """The interspaces whose choice may have made a crossing of ``r``: a block's surface bends
    toward its neighbours' (the morph, the smoothing), so a crossing in block k may come from
    the choice of interspace k - 1, k or k + 1 (the ends: the first and the last interspace)."""
    near = set()
    for k in r._session["crossing_blocks"]:
        k = 0 if k == n_its else n_its - 1 if k == n_its + 1 else k
        near.update(i for i in (k - 1, k, k + 1) if 0 <= i < n_its)
    return sorted(near)


def _buildable(stack, r: Reconstruction, ranked, options: dict, notes: list, progress, search: dict) -> Reconstruction:
    """The automatic whole-stack topology, made buildable: where the surface crosses itself in
    or beside an interspace whose whole-stack choice is not that interspace's own best (a join
    or a piece the prices asked for), the choice is excluded there and the whole stack is chosen again,
    exactly, over the others (up to :data:`BUILDABLE_TRIES` times, rebuilding only the touched
    blocks); what still crosses then goes back to each interspace's own best there. A choice
    made again never has more handles than the first one where a choice without them exists
    (avoiding a crossing is no evidence of a handle). The surface with the fewest crossing pairs
    is kept, and a warning says what was changed."""
    from ..errors import ToposliceError
    from ..topology.stack_topology import PRICES, best_priced

    fewest_handles = dict(PRICES, handle=PRICES["handle"] + FEWEST_HANDLES_SURCHARGE,
                          short_handle=PRICES["short_handle"] + FEWEST_HANDLES_SURCHARGE)
    its = stack.interspaces
    excluded: dict = {}
    best = cur = r
    for _ in range(BUILDABLE_TRIES):
        if not best.report.self_intersections:
            break
        near = _near_crossings(cur, len(its))
        bad = [i for i in near if cur.choices[i].components != ranked[i].best.components]
        if not bad:
            break
        for i in bad:  # the exclusions add up: each try avoids every choice that crossed before
            excluded.setdefault(i, set()).add(cur.choices[i].components)
        try:
            chosen = best_priced(stack, rankings=ranked, exclude=excluded, **search)
            if chosen.topology.genus > r.report.genus:
                # a choice that avoids a crossing is no evidence of a handle: the one with the
                # fewest handles first, kept where it has no more than the first choice had
                fewest = best_priced(stack, rankings=ranked, exclude=excluded, prices=fewest_handles, **search)
                if fewest.topology.genus <= r.report.genus:
                    chosen = fewest
        except ToposliceError:
            break
        try:  # (a choice whose mesh is not its predicted surface ends the search)
            choices = _checked_choices(stack, list(chosen.topology.choices))
            cur = _build(stack, choices, options, list(notes), progress, cur._session["state"])
        except ToposliceError:
            break
        if cur.report.self_intersections < best.report.self_intersections:
            best = cur
    for _ in range(BUILDABLE_TRIES):
        # what still crosses beside a priced choice goes back to each interspace's own best
        near = _near_crossings(best, len(its)) if best.report.self_intersections else []
        back = [i for i in near if best.choices[i].components != ranked[i].best.components]
        if not back:
            break
        local = list(best.choices)
        for i in back:
            local[i] = ranked[i].best
            excluded.setdefault(i, set()).add(best.choices[i].components)
        try:
            cur = _build(stack, _checked_choices(stack, local), options, list(notes), progress, best._session["state"])
        except ToposliceError:
            break
        if cur.report.self_intersections >= best.report.self_intersections:
            break
        best = cur
    if best is not r:
        changed = sorted(i for i in range(len(its)) if best.choices[i].components != r.choices[i].components)
        best = _with_warning(best, "whole-stack topology: the cheapest choice's surface crossed itself at interspace(s) "
                                   f"{', '.join(map(str, sorted(excluded)))}; the cheapest one that builds with fewer "
                                   f"crossings was taken (changed: {', '.join(map(str, changed))})")
    return best


def _checked_choices(stack, topology) -> tuple:
    """One candidate of each interspace, checked to belong to it."""
    from ..errors import ArgumentError, ToposliceError
    from ..topology.candidates import Candidate

    try:
        choices = tuple(topology)
    except TypeError:
        raise ArgumentError(f"topology must be 'auto', a sequence of candidates or a topology file, got "
                            f"{type(topology).__name__}") from None
    its = stack.interspaces
    if len(choices) != len(its):
        raise OutOfRangeError(f"{len(choices)} choices for {len(its)} interspaces")
    for it, c in zip(its, choices):
        if not isinstance(c, Candidate):
            raise ArgumentError(f"interspace {it.index}: a choice must be a Candidate, got {type(c).__name__}")
        try:  # its components must be a candidate of this interspace's contour trees
            _core.candidate_from_components(list(it.lower.contour_tree()), list(it.upper.contour_tree()),
                                            [(list(a), list(b)) for a, b in c.components])
        except ToposliceError as e:
            raise ArgumentError(f"interspace {it.index}: the choice is not a candidate of this interspace: {e}") from None
    return choices


def _build(stack, choices, options: dict, notes: list, progress=None, old=None) -> Reconstruction:
    """Stages 2 to 7 (:mod:`toposlice.mesh.pipeline`) for the chosen topology, reusing the
    blocks of ``old`` (a previous build's state) that the change does not touch."""
    from ..parallel import in_background
    from .pipeline import (
        State,
        assemble,
        block_slabs,
        build_blocks,
        final_crossings,
        lay_out,
        smooth_blocks,
    )
    from .repair import _apart

    its = stack.interspaces
    if old is not None and (old.options != options or len(old.blocks) != len(its) + 2):
        old = None
    lay = old.layout if old is not None else lay_out(stack)
    total = len(its) + 2
    blocks, rebuilt = build_blocks(stack, lay, choices, options, old, progress)
    if progress is not None:
        progress(len(its), total, "checking")
    v = f = offsets = None  # the unsmoothed mesh, assembled where it is needed
    end_caps, smoothing = options["end_caps"], options["smoothing"]
    predicted = None
    if end_caps != "none" and its:
        # the mesh must be the surface the chosen Reeb graph predicts (checked below)
        from ..topology.stack_topology import surface_summary

        regions = None
        if end_caps == "flat" or options["joins"] == "morph":
            regions = (stack.slices[0].regions(), stack.slices[-1].regions())
        k, _, g = surface_summary([len(s) for s in stack.slices], [c.components for c in choices], regions)
        predicted = (k, g)

    def is_predicted(report) -> bool:
        return predicted is None or (report.ok and (report.components, report.genus) == predicted)

    final = rep = placed = None
    sums = T = smoothed = None
    if smoothing != "none":
        if progress is not None:
            progress(len(its) + 1, total, "smoothing")
        if smoothing == "interpolating":
            smoothed, sums, T = smooth_blocks(lay, blocks, rebuilt, old)
            sv, sf, soffsets = assemble(lay, smoothed)
            s_blocks = smoothed
        else:  # Loop subdivision, of the whole mesh
            from .pipeline import Block, local_crossings
            from .smoothing import _smooth

            v, f, offsets = assemble(lay, blocks)
            fixed = np.zeros(len(v), dtype=bool)
            fixed[:lay.n] = True
            sv, sf, _ = _smooth(v, f, fixed, smoothing)
            soffsets = np.array([0, len(sf)])
            s_blocks = [Block(key=("loop",), verts=sv[lay.n:], faces=sf, pairs=local_crossings(sv, sf))]
        sva = _apart(sv, sf, lay.n)
        # the crossings are counted on the final mesh; the report is made beside the singular
        # points' places (the core releases the interpreter)
        pending = in_background(lambda: check_mesh(sva, sf, crossings=0))
        placed = places_of(old, its, choices)
        srep = pending.result()
        if is_predicted(srep):  # refining keeps the surface: the unrefined one needs no check
            final, rep = (sva, sv, sf, soffsets, s_blocks), srep
    if final is None:
        if v is None:
            v, f, offsets = assemble(lay, blocks)
        va = _apart(v, f, lay.n)
        rep = check_mesh(va, f, crossings=0)
        if not is_predicted(rep):
            from ..errors import InternalError

            err = InternalError(
                f"the reconstructed mesh is not the predicted surface (closed={rep.closed}, oriented="
                f"{rep.oriented}, manifold={rep.vertex_manifold}, components {rep.components} vs {predicted[0]}, "
                f"genus {rep.genus} vs {predicted[1]}); please report this input")
            err.choices = choices
            raise err
        if smoothing != "none":
            if srep.ok or not rep.ok:
                final, rep = (sva, sv, sf, soffsets, s_blocks), srep
            else:  # smoothing must not break what a file reader sees: keep the unsmoothed mesh
                notes.append(f"{smoothing} smoothing was not applied: the smoothed mesh would not be closed and "
                             f"manifold once written ({srep.merged_vertices} merged vertices, "
                             f"{srep.degenerate_faces} zero-area faces)")
                smoothing = "none"
        if final is None:
            final = (va, v, f, offsets, blocks)
    fv, raw_v, ff, foffsets, fblocks = final
    if fv is raw_v or not len(ff):  # (nothing was moved apart: _apart gave its input back)
        touched = np.zeros(len(ff), dtype=bool)
    else:
        touched = (fv != raw_v).any(axis=1)[ff].any(axis=1)
    slabs = block_slabs(stack, len(fblocks)) if len(fblocks) == len(blocks) else []
    pairs = final_crossings(fv, ff, foffsets, fblocks, slabs, touched)
    rep = replace(rep, self_intersections=min(len(pairs), 1000))
    # the blocks (interspaces in order, then the two ends) that hold a crossing face
    crossing_blocks = sorted({int(b) for b in np.searchsorted(np.asarray(foffsets), np.asarray(pairs).reshape(-1),
                                                               side="right") - 1}) if pairs else []
    if placed is None:
        placed = places_of(old, its, choices)
    places = tuple(p for ps in placed.values() for p in ps)
    state = State(options=options, layout=lay, blocks=blocks, sums=sums, smoothed=smoothed, T=T, places=placed)
    frame = stack_frame(stack)
    if frame is not None:  # planes that are not axial: back to patient coordinates (a rotation)
        fv = to_patient(fv, frame)
        places = tuple(replace(s, position=to_patient(s.position[None], frame)[0]) for s in places)
        rep = check_mesh(fv, ff, crossings=rep.self_intersections)  # of what is written
    if progress is not None:
        progress(total, total, "done")
    return Reconstruction(vertices=fv, faces=ff, choices=tuple(choices), report=rep, smoothing=smoothing,
                          singular_points=places, warnings=tuple(notes), joins=options["joins"],
                          end_caps=end_caps, _session={"stack": stack, "state": state, "options": None,
                                                       "crossing_blocks": crossing_blocks})


def places_of(old, its, choices) -> dict:
    """The SPEC §7 places of each interspace's singular points, in interspace order, by what
    they are made from (the interspace's index, its candidate's key); those of ``old`` (a
    previous build's state) reused for unchanged choices."""
    from .pipeline import candidate_key

    cache = old.places if old is not None else {}
    keys = [(it.index, candidate_key(c)) for it, c in zip(its, choices)]
    return {key: cache[key] if key in cache else interspace_places(it, c) for key, it, c in zip(keys, its, choices)}


def _name(stack) -> str:
    src = stack.source
    where = str(src.get("path") or "stack")
    if src.get("structure"):
        where += f", structure {src['structure']!r}"
    elif src.get("label") is not None:
        where += f", label {src['label']}"
    return where


def _slab(stack, thickness, **options) -> Reconstruction:
    """A single plane as a closed slab (see :func:`reconstruct`, ``thickness``)."""
    import math

    from ..errors import ContourError
    from ..stack import ContourStack, Slice
    from ..topology.candidates import _wrap

    s = stack.slices[0]
    t = thickness if thickness is not None else stack.source.get("slice_spacing")
    if t is None:
        raise ContourError(f"{_name(stack)}: the structure lies on a single plane (z = {s.z:.6g} {stack.units}) and "
                           "its thickness is unknown; give it (--thickness MM, thickness=...)",
                           path=stack.source.get("path"), slice=0, z=s.z)
    if isinstance(t, bool) or not isinstance(t, (int, float, np.integer, np.floating)) or not math.isfinite(t) or t <= 0:
        raise OutOfRangeError(f"thickness must be a positive number ({stack.units}), got {t!r}")
    half = 0.5 * float(t) * (0.5 if options["end_caps"] == "smooth" else 1.0)
    par = s.contour_tree()
    both = [Slice(z=s.z + d, contours=s.contours, origin=s.origin, _parents=tuple(par)) for d in (-half, half)]
    slab = ContourStack(both, units=stack.units, source=stack.source)
    raw = _core.candidate_from_components(par, par, [([j], [j]) for j in range(len(par))])
    from dataclasses import replace

    r = reconstruct(slab, [_wrap(None, raw[2:])], **options)
    return replace(r, choices=(), singular_points=(), _session=None)  # the input stack has no interspace
