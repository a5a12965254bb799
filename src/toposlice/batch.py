"""Many structures at once: a manifest of jobs, run on Dask (``toposlice batch``).

A *manifest* is a CSV file (a header row, then one row per job) or a JSON file (a list of
objects, or ``{"jobs": [...]}``). Each job names an ``input`` and what to take from it:
``structure`` (RTSTRUCT ROI, VTK multiblock block, SEG segment label), ``label`` (label
volume, SEG segment number) or ``all`` (every non-empty structure or label of the input); and
any option of ``toposlice reconstruct`` (:data:`OPTIONS`). Paths are relative to the
manifest's folder.

For each job, the output folder gets ``NAME.stl`` (or ``.obj``, ``.ply``, ``.vtp``: option
``mesh``), ``NAME.topology.json`` (the choices, to replay or edit in the selector),
``NAME.report.json`` (volume, components and how many of them are cavities, genus, the checks,
timings, warnings; or the error) and, with ``mask``, ``NAME.mask.nii.gz``; each is written
atomically (a temporary file, then renamed). At the end, ``summary.csv`` has one row per job.

A job whose report holds the same *key* (a SHA-256 of the input files' bytes, the job's
options and the toposlice version) and whose outputs exist is skipped, so a batch that was
stopped resumes where it was. Errors of the input (:class:`~toposlice.ToposliceError`) are
the job's result: they are reported at once, not retried. Anything else, a worker that dies
included, is retried up to ``retries`` times, then reported with its message.

Schedulers: ``"local"`` starts a :class:`distributed.LocalCluster` (processes, one thread
each, bound to 127.0.0.1, no dashboard unless asked); an address (``tcp://host:8786``)
connects to a running Dask cluster, whose workers must see the same files; ``"serial"``
runs the jobs one after another in this process (no Dask needed). Each worker runs with
``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS`` and ``RAYON_NUM_THREADS``
set to 1 (``threads=`` changes it), and toposlice's own thread pools follow
``RAYON_NUM_THREADS``.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import re
import time
from dataclasses import dataclass, field

from ._core import __version__
from .errors import ArgumentError, FormatError, ToposliceError

__all__ = ["BatchJob", "JobResult", "BatchResult", "OPTIONS", "SCHEDULERS", "MESH_EXTENSIONS", "THREAD_VARIABLES",
           "read_manifest", "expand_jobs", "run_batch", "run_job"]

#: The non-address values of ``scheduler``.
SCHEDULERS = ("local", "serial")
#: The mesh formats a job can write (option ``mesh``).
MESH_EXTENSIONS = ("stl", "obj", "ply", "vtp")
#: The variables a worker sets to its thread count (1 unless told otherwise).
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "RAYON_NUM_THREADS")
#: How many times a job is tried again after a crash or an unexpected error (``retries``).
DEFAULT_RETRIES = 2


def _choices(name):
    def get():
        from .io import FORMATS
        from .mesh.reconstruct import END_CAPS, GAPS, JOINS
        from .mesh.smoothing import SMOOTHING
        from .topology.ranking import OBJECTIVES

        return {"objective": OBJECTIVES, "smoothing": SMOOTHING, "end_caps": END_CAPS, "joins": JOINS,
                "gaps": GAPS, "format": FORMATS, "mesh": MESH_EXTENSIONS}[name]

    return get


def _text(v, where):
    return str(v)


def _int(lo, hi=None):
    def conv(v, where):
        try:
            f = float(v)
            ok = math.isfinite(f) and f == int(f)
        except (TypeError, ValueError):
            ok = False
        if not ok or isinstance(v, bool) or int(f) < lo or (hi is not None and int(f) > hi):
            raise FormatError(f"{where}: expected an integer of at least {lo}, got {v!r}")
        return int(f)

    return conv


def _float(lo, open_low=False):
    def conv(v, where):
        try:
            f = float(v)
        except (TypeError, ValueError):
            f = math.nan
        if isinstance(v, bool) or not math.isfinite(f) or f < lo or (open_low and f <= lo):
            raise FormatError(f"{where}: expected a number {'above' if open_low else 'of at least'} {lo:g}, got {v!r}")
        return f

    return conv


def _bool(v, where):
    if isinstance(v, bool):
        return v
    t = str(v).strip().lower()
    if t in ("1", "true", "yes", "y", "on"):
        return True
    if t in ("0", "false", "no", "n", "off", ""):
        return False
    raise FormatError(f"{where}: expected true or false, got {v!r}")


def _choice(get):
    def conv(v, where):
        allowed = get()
        if v not in allowed:
            raise FormatError(f"{where}: {v!r} is not one of {', '.join(allowed)}")
        return v

    return conv


#: The options a job may set (manifest columns besides ``input``, ``structure``, ``label``,
#: ``all`` and ``name``), as the ``toposlice reconstruct`` options of the same names.
OPTIONS = {
    # reading
    "format": _choice(_choices("format")),
    "every": _int(1),
    "repair": _bool,
    "min_area": _float(0.0),
    "allow_external_files": _bool,
    # the surface
    "topology": _text,  # auto, local, or a topology file
    "objective": _choice(_choices("objective")),
    "smoothing": _choice(_choices("smoothing")),
    "end_caps": _choice(_choices("end_caps")),
    "joins": _choice(_choices("joins")),
    "components": _int(1),
    "genus": _int(0),
    "thickness": _float(0.0, open_low=True),
    "gaps": _choice(_choices("gaps")),
    "search_time": _float(0.0, open_low=True),
    # the outputs
    "mesh": _choice(_choices("mesh")),
    "mask": _bool,
    "reference": _text,
    "voxel": _float(0.0, open_low=True),
}
_PATH_OPTIONS = ("reference",)
_COLUMNS = ("input", "structure", "label", "all", "name")


@dataclass(frozen=True)
class BatchJob:
    """One structure of one input, with its options.

    Attributes
    ----------
    name : str
        The stem of its output files (unique within a batch).
    input : str
        Absolute path of the input file.
    structure : str or None
    label : int or None
    options : dict
        The options of :data:`OPTIONS` it sets (paths absolute).
    where : str
        Where it came from (``manifest.csv, row 3``), for messages.
    """

    name: str
    input: str
    structure: str | None = None
    label: int | None = None
    options: dict = field(default_factory=dict)
    where: str = ""

    def spec(self) -> dict:
        """The job as plain data (what a worker receives)."""
        return {"name": self.name, "input": self.input, "structure": self.structure, "label": self.label,
                "options": dict(self.options), "where": self.where}

    @property
    def mesh_extension(self) -> str:
        return self.options.get("mesh", "stl")

    def outputs(self, out_dir: str) -> dict:
        """The files the job writes, by role."""
        base = os.path.join(out_dir, self.name)
        out = {"mesh": f"{base}.{self.mesh_extension}", "topology": f"{base}.topology.json",
               "report": f"{base}.report.json"}
        if self.options.get("mask"):
            out["mask"] = f"{base}.mask.nii.gz"
        return out


@dataclass(frozen=True)
class JobResult:
    """What became of one job.

    Attributes
    ----------
    job : BatchJob
    status : {"ok", "skipped", "failed"}
        ``skipped``: its outputs were there for the same key (resumed).
    attempts : int
        Tries in this run (0 when skipped).
    message : str or None
        The error of a failed job.
    report : dict or None
        The job's report (as written to ``NAME.report.json``).
    """

    job: BatchJob
    status: str
    attempts: int = 0
    message: str | None = None
    report: dict | None = None

    @property
    def ok(self) -> bool:
        return self.status in ("ok", "skipped")


@dataclass(frozen=True)
class BatchResult:
    """Every job's result, in manifest order, and where the summary is.

    Attributes
    ----------
    results : tuple of JobResult
    summary : str
        Path of ``summary.csv``.
    seconds : float
        Wall time of the run.
    """

    results: tuple
    summary: str
    seconds: float

    @property
    def ok(self) -> bool:
        """Every job succeeded (or was already done)."""
        return all(r.ok for r in self.results)

    @property
    def failed(self) -> tuple:
        return tuple(r for r in self.results if not r.ok)


# ---------------------------------------------------------------------------------------------
# manifests


def read_manifest(path) -> list[dict]:
    """The rows of a manifest (CSV or JSON), each a dict with ``"where"`` added.

    Raises
    ------
    FormatError
        An unreadable file, a row without ``input``, an unknown column (the message lists
        the known ones).
    """
    from .io._common import read_text

    p = os.fspath(path)
    if not os.path.isfile(p):
        raise FormatError(f"{p}: no such manifest")
    text = read_text(p, what="manifest")
    name = os.path.basename(p)
    rows: list[dict] = []
    if p.lower().endswith(".json") or text.lstrip().startswith(("[", "{")):
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as e:
            raise FormatError(f"{p}: not valid JSON (line {e.lineno}: {e.msg})") from None
        items = doc.get("jobs") if isinstance(doc, dict) else doc
        if isinstance(doc, dict) and "slices" in doc:
            raise FormatError(f"{p}: is a contour stack, not a manifest; run it with --all "
                              "(or --structure / --label)")
        if not isinstance(items, list):
            raise FormatError(f"{p}: a JSON manifest is a list of jobs, or an object with a \"jobs\" list")
        for n, item in enumerate(items):
            if not isinstance(item, dict):
                raise FormatError(f"{p}: job {n} is not an object")
            rows.append({**item, "where": f"{name}, job {n}"})
    else:
        reader = csv.DictReader(io.StringIO(text))
        if not reader.fieldnames:
            raise FormatError(f"{p}: an empty manifest (a CSV manifest starts with a header row)")
        for n, row in enumerate(reader, start=2):
            if None in row:
                raise FormatError(f"{p}, row {n}: more values than the header has columns")
            clean = {k.strip(): (v.strip() if isinstance(v, str) else v) for k, v in row.items() if k is not None}
            if not any(clean.values()):
                continue  # a blank line
            rows.append({k: v for k, v in clean.items() if v not in ("", None)} | {"where": f"{name}, row {n}"})
    known = set(_COLUMNS) | set(OPTIONS)
    for row in rows:
        wrong = [k for k in row if k not in known and k != "where"]
        if wrong:
            raise FormatError(f"{p}: {row['where']}: unknown column {', '.join(map(repr, wrong))}; the columns are "
                              f"{', '.join(_COLUMNS)} and the options {', '.join(OPTIONS)}")
        if not row.get("input"):
            raise FormatError(f"{p}: {row['where']}: no input")
    if not rows:
        raise FormatError(f"{p}: the manifest has no jobs")
    return rows


def _stem(path: str) -> str:
    stem = os.path.basename(os.path.normpath(path))
    low = stem.lower()
    for ext in (".nii.gz", ".seg.vtm", ".json", ".dcm", ".nii", ".nrrd", ".nhdr", ".mha", ".mhd", ".vtp", ".vtm", ".csl"):
        if low.endswith(ext):
            return stem[: -len(ext)]
    return stem


def _safe(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("._") or "job"


def _everything(path: str, fmt: str | None, allow_external: bool, where: str) -> list[tuple[str | None, int | None]]:
    """``(structure, label)`` of every non-empty structure or label of an input."""
    from .io import detect_format, list_structures

    kind = fmt or detect_format(path)
    if kind in ("rtstruct", "seg") or (kind == "vtp" and path.lower().endswith(".vtm")):
        infos = [i for i in list_structures(path, format=kind) if i.contours > 0]
        if kind == "seg":
            return [(None, int(i.number)) for i in infos]
        return [(i.name, None) for i in infos]
    if kind == "labels":
        from .io.labels import list_labels

        return [(None, int(lab)) for lab, count in list_labels(path, allow_external=allow_external) if count > 0]
    return [(None, None)]  # a file of one structure


def expand_jobs(rows, *, base_dir: str = ".", defaults: dict | None = None) -> list[BatchJob]:
    """Jobs from manifest rows: values checked, ``all`` expanded, paths made absolute (relative
    to ``base_dir``), names made unique. ``defaults`` are options for rows that do not set
    them (the command line's).

    Raises
    ------
    FormatError
        A bad value, naming the manifest row and the column; an input that does not exist.
    """
    defaults = dict(defaults or {})
    jobs: list[BatchJob] = []
    used: dict[str, int] = {}
    for row in rows:
        where = row.get("where", "")
        opts = {}
        for k, v in {**defaults, **{k: v for k, v in row.items() if k in OPTIONS}}.items():
            if v is None:
                continue
            val = OPTIONS[k](v, f"{where}, {k}")
            if k in _PATH_OPTIONS or (k == "topology" and val not in ("auto", "local")):
                val = os.path.abspath(os.path.join(base_dir, val))
                if not os.path.exists(val):
                    raise FormatError(f"{where}, {k}: no such file {val}")
            opts[k] = val
        if opts.get("reference") and not opts.get("mask"):
            raise FormatError(f"{where}: reference gives the grid of the mask; set mask too")
        if opts.get("reference") and "voxel" in opts:
            raise FormatError(f"{where}: voxel and reference both set the mask's grid; give one of them")
        inp = os.path.abspath(os.path.join(base_dir, str(row["input"])))
        if not os.path.isfile(inp):
            raise FormatError(f"{where}: no such input {inp}")
        everything = _bool(row.get("all", False), f"{where}, all")
        structure, label = row.get("structure"), row.get("label")
        if isinstance(structure, str) and structure.lower() == "all" or isinstance(label, str) and label.lower() == "all":
            everything, structure, label = True, None, None
        if everything and (structure is not None or label is not None):
            raise FormatError(f"{where}: all and structure / label exclude each other")
        if structure is not None and label is not None:
            raise FormatError(f"{where}: give structure or label, not both")
        if label is not None:
            label = _int(-(2**63))(label, f"{where}, label")
        if structure is not None:
            structure = str(structure)
        if everything:
            picks = _everything(inp, opts.get("format"), opts.get("allow_external_files", False), where)
            if not picks:
                raise FormatError(f"{where}: {inp} has no non-empty structure or label")
        else:
            picks = [(structure, label)]
        for s, lab in picks:
            if row.get("name") and len(picks) == 1:
                base = _safe(str(row["name"]))
            else:
                what = s if s is not None else (f"label{lab}" if lab is not None else None)
                base = _safe(f"{_stem(inp)}-{what}" if what else _stem(inp))
            n = used.get(base, 0) + 1
            used[base] = n
            name = base if n == 1 else f"{base}-{n}"
            jobs.append(BatchJob(name=name, input=inp, structure=s, label=lab, options=opts, where=where))
    return jobs


# ---------------------------------------------------------------------------------------------
# keys and reports


def _file_digest(path: str, cache: dict) -> str:
    if path in cache:
        return cache[path]
    h = hashlib.sha256()
    if os.path.isdir(path):
        for name in sorted(os.listdir(path)):
            f = os.path.join(path, name)
            if os.path.isfile(f):
                h.update(name.encode() + b"\0" + _file_digest(f, cache).encode())
    else:
        with open(path, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
    cache[path] = h.hexdigest()
    return cache[path]


def job_key(job: BatchJob, cache: dict | None = None) -> str:
    """The content hash of a job: its input files' bytes, what it takes from them, its options
    and the toposlice version. Equal keys give equal outputs."""
    cache = {} if cache is None else cache
    files = {"input": _file_digest(job.input, cache)}
    for k in ("reference", "topology"):
        p = job.options.get(k)
        if p and os.path.exists(p):
            files[k] = _file_digest(p, cache)
    opts = {k: v for k, v in job.options.items() if k not in files}
    doc = {"toposlice": __version__, "files": files, "structure": job.structure, "label": job.label, "options": opts,
           "name": job.name}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _done(job: BatchJob, out_dir: str, key: str) -> dict | None:
    """The report of a finished job with this key whose outputs all exist, else None."""
    out = job.outputs(out_dir)
    try:
        with open(out["report"], encoding="utf-8") as f:
            rep = json.load(f)
    except (OSError, ValueError):
        return None
    if rep.get("key") != key or rep.get("status") != "ok":
        return None
    if not all(os.path.isfile(p) for p in out.values()):
        return None
    return rep


def _write_json(path: str, doc: dict) -> None:
    from .io._common import atomic_output

    with atomic_output(path, "w") as f:
        json.dump(doc, f, indent=1, allow_nan=False, default=str)
        f.write("\n")


def set_thread_limits(threads: int = 1) -> None:
    """Set the :data:`THREAD_VARIABLES` to ``threads`` in this process (a worker's), where they
    are not set already."""
    for k in THREAD_VARIABLES:
        os.environ.setdefault(k, str(threads))


def run_job(spec: dict, out_dir: str, key: str, attempt: int = 1) -> dict:
    """Run one job (on a worker): read, reconstruct, write the mesh, the topology file, the
    mask if asked and the report; return the report.

    An error of the input (:class:`~toposlice.ToposliceError`) is the job's result: it is
    written to the report (``"status": "failed"``) and returned, not raised. Anything else is
    raised, for the scheduler to retry.
    """
    import platform
    import warnings

    import numpy as np

    from .io import load_with_notes
    from .io.mesh_files import write_mesh
    from .mesh.reconstruct import reconstruct, require_closed
    from .topology.topology_file import save_topology

    set_thread_limits()
    job = BatchJob(**spec)
    out = job.outputs(out_dir)
    o = job.options
    base = {"job": job.name, "key": key, "toposlice": __version__, "input": job.input, "structure": job.structure,
            "label": job.label, "options": o, "attempt": attempt, "host": platform.node(), "pid": os.getpid()}
    times: dict = {}
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            load_opts = {}
            if job.structure is not None:
                load_opts["structure"] = job.structure
            if job.label is not None:
                load_opts["label"] = job.label
            if "every" in o:
                load_opts["every"] = o["every"]
            if o.get("repair"):
                load_opts["repair"] = True
            if o.get("allow_external_files"):
                load_opts["allow_external"] = True
            stack, notes = load_with_notes(job.input, format=o.get("format"), min_area=o.get("min_area", 0.0),
                                           **load_opts)
            times["load"] = time.perf_counter() - t0
            t1 = time.perf_counter()
            r = reconstruct(stack, o.get("topology", "auto"), objective=o.get("objective", "overlap"),
                            smoothing=o.get("smoothing", "interpolating"), end_caps=o.get("end_caps", "smooth"),
                            joins=o.get("joins", "morph"), components=o.get("components"), genus=o.get("genus"),
                            thickness=o.get("thickness"), gaps=o.get("gaps", "split"), search_time=o.get("search_time"))
            times["reconstruct"] = time.perf_counter() - t1
            rep = r.report
            if o.get("end_caps", "smooth") != "none":
                require_closed(r, job.input)
            t2 = time.perf_counter()
            mask_doc = None
            if o.get("mask"):
                from .mesh.voxelize import ImageGrid, write_mask

                if o.get("reference"):
                    from .io.reference import read_grid

                    grid = read_grid(o["reference"])
                else:
                    grid = ImageGrid.covering(r.vertices, o.get("voxel", 1.0))
                m = r.mask_on(grid)
                write_mask(out["mask"], m, grid=grid)
                mask_doc = {"shape": list(grid.shape), "spacing": [float(x) for x in grid.spacing],
                            "voxels_inside": int(m.sum()), "volume": float(m.sum() * grid.voxel_volume)}
            write_mesh(out["mesh"], r.vertices, r.faces)
            save_topology(out["topology"], r.choices, r.singular_points)
            times["write"] = time.perf_counter() - t2
    except ToposliceError as e:
        times["total"] = time.perf_counter() - t0
        doc = {**base, "status": "failed", "error": type(e).__name__, "message": str(e), "timings": times}
        _write_json(out["report"], doc)
        return doc
    times["total"] = time.perf_counter() - t0
    doc = {**base, "status": "ok", "units": stack.units, "slices": len(stack.slices),
           "contours": int(sum(len(s) for s in stack.slices)), "volume": float(r.volume),
           "volume_cc": float(r.volume / 1000) if stack.units == "mm" else None,
           "components": rep.components, "cavities": rep.cavities, "genus": rep.genus, "vertices": int(len(r.vertices)),
           "faces": int(len(r.faces)),
           "checks": {"ok": rep.ok, "closed": rep.closed, "oriented": rep.oriented, "vertex_manifold": rep.vertex_manifold,
                      "self_intersections": rep.self_intersections, "degenerate_faces": rep.degenerate_faces,
                      "boundary_edges": rep.boundary_edges, "merged_vertices": rep.merged_vertices},
           "mask": mask_doc, "timings": times, "warnings": notes + list(r.warnings),
           "threads": {k: os.environ.get(k) for k in THREAD_VARIABLES},
           "files": {k: os.path.basename(v) for k, v in out.items()}}
    _write_json(out["report"], doc)
    return doc


# ---------------------------------------------------------------------------------------------
# running


def _require_dask():
    from .io._common import require

    require("distributed", purpose="toposlice batch on Dask (or --scheduler serial)", extra="batch")
    import distributed

    return distributed


def _thread_plugin(threads: int):
    from distributed.diagnostics.plugin import WorkerPlugin

    class ThreadLimits(WorkerPlugin):
        """Sets the thread variables on every worker before its first job (for clusters
        started elsewhere, whose processes were not spawned with them)."""

        name = "toposlice-thread-limits"

        def __init__(self, n):
            self.n = n

        def setup(self, worker):
            for k in THREAD_VARIABLES:
                os.environ.setdefault(k, str(self.n))

    return ThreadLimits(threads)


def _client(scheduler: str, workers: int | None, threads: int, dashboard: bool):
    """A Dask client, and the cluster it started (None when it connected to one)."""
    distributed = _require_dask()
    import dask
    import logging

    logging.getLogger("distributed").setLevel(logging.ERROR)
    if scheduler == "local":
        from .limits import usable_cores

        n = workers or usable_cores()
        env = {k: str(threads) for k in THREAD_VARIABLES}
        # a worker that dies fails its job at once: the retries are counted here, per job
        with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
            cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                               dashboard_address=":8787" if dashboard else None,
                                               silence_logs=logging.ERROR, env=env)
            client = distributed.Client(cluster, set_as_default=False)
        return client, cluster
    try:
        client = distributed.Client(scheduler, set_as_default=False, timeout="20s")
    except (OSError, TimeoutError, ValueError) as e:
        raise ToposliceError(f"--scheduler {scheduler}: cannot connect to a Dask scheduler there ({e})") from None
    client.register_plugin(_thread_plugin(threads))
    return client, None


def _failure_message(e: BaseException) -> str:
    name = type(e).__name__
    if name == "KilledWorker":
        return "the worker running it died (killed, or out of memory)"
    text = str(e).strip().splitlines()
    return f"{name}: {text[0] if text else ''}".strip()


def run_batch(jobs, out_dir, *, scheduler: str = "local", workers: int | None = None, retries: int = DEFAULT_RETRIES,
              force: bool = False, threads: int = 1, dashboard: bool = False, progress=None) -> BatchResult:
    """Run jobs, skipping those already done, and write ``summary.csv``.

    Parameters
    ----------
    jobs : list of BatchJob
        From :func:`expand_jobs`.
    out_dir : str or os.PathLike
        Created if needed.
    scheduler : {"local", "serial"} or str
        Or the address of a running Dask scheduler.
    workers : int, optional
        Worker processes of the local cluster (default: one a core).
    retries : int
        Tries after the first, for a crash or an unexpected error.
    force : bool
        Run jobs even when their outputs exist.
    threads : int
        Threads of each worker's numerical libraries and of toposlice's pools.
    dashboard : bool
        Serve the local cluster's dashboard (on 127.0.0.1:8787).
    progress : callable, optional
        ``progress(done, total, result)`` after each job.

    Returns
    -------
    BatchResult
    """
    if not isinstance(scheduler, str) or not scheduler:
        raise ArgumentError(f"scheduler must be one of {', '.join(SCHEDULERS)} or a Dask scheduler address")
    if not (isinstance(retries, int) and 0 <= retries <= 100):
        raise ArgumentError(f"retries must be an integer from 0 to 100, got {retries!r}")
    if workers is not None and not (isinstance(workers, int) and 1 <= workers <= 4096):
        raise ArgumentError(f"workers must be an integer from 1 to 4096, got {workers!r}")
    if not (isinstance(threads, int) and threads >= 1):
        raise ArgumentError(f"threads must be a positive integer, got {threads!r}")
    names = [j.name for j in jobs]
    if len(set(names)) != len(names):
        raise ArgumentError("two jobs have the same name; build them with expand_jobs")
    out = os.path.abspath(os.fspath(out_dir))
    try:
        os.makedirs(out, exist_ok=True)
    except OSError as e:
        raise ToposliceError(f"--out {out}: cannot create the folder: {e.strerror or e}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ToposliceError(f"--out {out}: the folder is not writable")
    t0 = time.perf_counter()
    cache: dict = {}
    results: list = [None] * len(jobs)
    todo = []
    done_count = 0

    def finished(k, res):
        nonlocal done_count
        results[k] = res
        done_count += 1
        if progress is not None:
            progress(done_count, len(jobs), res)

    for k, job in enumerate(jobs):
        try:
            key = job_key(job, cache)
        except OSError as e:
            finished(k, JobResult(job, "failed", 0, f"cannot read {e.filename}: {e.strerror or e}"))
            continue
        rep = None if force else _done(job, out, key)
        if rep is not None:
            finished(k, JobResult(job, "skipped", 0, None, rep))
        else:
            todo.append((k, job, key))

    def outcome(job, attempt, rep):
        if rep.get("status") == "ok":
            return JobResult(job, "ok", attempt, None, rep)
        return JobResult(job, "failed", attempt, rep.get("message"), rep)

    def give_up(k, job, key, attempt, msg):
        doc = {"job": job.name, "key": key, "toposlice": __version__, "input": job.input, "structure": job.structure,
               "label": job.label, "options": job.options, "status": "failed", "error": "crash", "message": msg,
               "attempt": attempt}
        try:
            _write_json(job.outputs(out)["report"], doc)
        except ToposliceError:
            pass
        finished(k, JobResult(job, "failed", attempt, msg, doc))

    if scheduler == "serial":
        set_thread_limits(threads)
        for k, job, key in todo:
            for attempt in range(1, retries + 2):
                try:
                    rep = run_job(job.spec(), out, key, attempt)
                except Exception as e:  # a bug or a resource: tried again, then reported
                    if attempt > retries:
                        give_up(k, job, key, attempt, _failure_message(e))
                    continue
                finished(k, outcome(job, attempt, rep))
                break
    elif todo:
        client, cluster = _client(scheduler, workers, threads, dashboard)
        try:
            with client.as_current():
                _on_dask(client, todo, out, retries, give_up,
                         lambda k, job, attempt, rep: finished(k, outcome(job, attempt, rep)))
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    summary = write_summary(out, results)
    return BatchResult(results=tuple(results), summary=summary, seconds=time.perf_counter() - t0)


def _on_dask(client, todo, out, retries, give_up, done) -> None:
    """Run ``todo`` on the cluster, as many jobs at once as it has worker threads (a worker
    holds one job at a time: one that dies loses only the job it was running, and the jobs
    spread over workers that join late). A job whose future raised (its worker died, or an
    unexpected error) is submitted again until its tries are spent."""
    from collections import deque

    from distributed import as_completed

    waiting = deque((k, job, key, 1) for k, job, key in todo)
    pending: dict = {}
    running = as_completed()

    def capacity() -> int:
        try:
            return max(1, sum(client.nthreads().values()))
        except Exception:  # the scheduler is going away: one at a time
            return 1

    def fill():
        n = capacity()
        while waiting and len(pending) < n:
            k, job, key, attempt = waiting.popleft()
            f = client.submit(run_job, job.spec(), out, key, attempt, pure=False,
                              key=f"toposlice-{job.name}-{key[:12]}-{attempt}")
            pending[f.key] = (k, job, key, attempt)
            running.add(f)

    fill()
    for fut in running:
        k, job, key, attempt = pending.pop(fut.key)
        try:
            rep = fut.result()
        except Exception as e:  # the worker died, or an unexpected error on it
            if attempt <= retries:
                waiting.appendleft((k, job, key, attempt + 1))
            else:
                give_up(k, job, key, attempt, _failure_message(e))
            rep = None
        finally:
            fut.release()
        if rep is not None:
            done(k, job, attempt, rep)
        fill()


SUMMARY_COLUMNS = ("job", "status", "attempts", "input", "structure", "label", "volume", "volume_cc", "components",
                   "cavities", "genus", "closed_manifold", "self_intersections", "faces", "seconds", "mesh", "message")


def write_summary(out_dir: str, results) -> str:
    """Write ``summary.csv`` (one row per job, :data:`SUMMARY_COLUMNS`) atomically."""
    from .io._common import atomic_output

    path = os.path.join(out_dir, "summary.csv")
    with atomic_output(path, "w") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(SUMMARY_COLUMNS)
        for r in results:
            rep = r.report or {}
            checks = rep.get("checks") or {}
            files = rep.get("files") or {}
            w.writerow([r.job.name, r.status, r.attempts, r.job.input, r.job.structure or "",
                        "" if r.job.label is None else r.job.label,
                        _num(rep.get("volume")), _num(rep.get("volume_cc")), rep.get("components", ""),
                        rep.get("cavities", ""), "" if rep.get("genus") is None else rep.get("genus"),
                        checks.get("ok", ""), checks.get("self_intersections", ""), rep.get("faces", ""),
                        _num((rep.get("timings") or {}).get("total")), files.get("mesh", ""),
                        (r.message or "").replace("\n", " ")])
    return path


def _num(v) -> str:
    return "" if v is None else f"{v:.6g}"
