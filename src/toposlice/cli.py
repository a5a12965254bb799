"""The ``toposlice`` command line.

Every user error ends with one line on standard error and exit status 2; no traceback.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
from collections.abc import Sequence

from . import __version__
from .errors import ToposliceError
from .topology import (
    candidate_census,
    count_candidates,
    enumerate_candidates,
    minimum_singularities,
)
from .limits import MAX_TOP
from .io import FORMATS
from .mesh.reconstruct import END_CAPS, GAPS, JOINS, TOPOLOGY_MODES, WHOLE_STACK_LIMIT
from .mesh.smoothing import SMOOTHING
from .topology.paper import TABLES
from .topology.ranking import OBJECTIVES, SEARCH_TIME_LIMIT, inexact_note

__all__ = ["main"]

EXIT_USAGE = 2
#: ``info`` marks interspaces with more candidates than this
LARGE_COUNT = 10**12


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one clear line, exit 2
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _tree_arg(text: str):
    """``6`` (six contours side by side) or ``-1,-1,0`` (a parent list)."""
    text = text.strip()
    bad = argparse.ArgumentTypeError(
        f"expected a number of contours (e.g. 6) or a comma-separated parent list (e.g. -1,-1,0), got {text!r}")
    if re.fullmatch(r"\d{1,6}", text):
        return int(text)
    inner = text[1:-1] if text.startswith("[") and text.endswith("]") else text
    if inner.strip() == "":
        return []
    parts = [p.strip() for p in inner.split(",")]
    if not all(re.fullmatch(r"-?\d{1,6}", p) for p in parts):  # no empty entry, no trailing comma
        raise bad
    return [int(p) for p in parts]


def _int_in(lo: int, hi: int, what: str):
    """An argparse type: an integer in [lo, hi] (one clear message otherwise)."""

    def conv(text: str) -> int:
        t = text.strip()
        if not re.fullmatch(r"[+-]?\d{1,19}", t) or not lo <= int(t) <= hi:
            raise argparse.ArgumentTypeError(f"{what} must be an integer from {lo} to {hi}, got {text!r}")
        return int(t)

    return conv


def _float_in(lo: float, hi: float, what: str, *, open_low: bool = False):
    def conv(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not math.isfinite(v) or v > hi or v < lo or (open_low and v <= lo):
            raise argparse.ArgumentTypeError(
                f"{what} must be a number {'above' if open_low else 'from'} {lo:g}{'' if open_low else f' to {hi:g}'}, "
                f"got {text!r}")
        return v

    return conv


def _cavities(rep) -> str:
    """The words after a mesh's component count that say how many of them are cavities
    (none where there are none)."""
    return f" ({rep.pieces} solid piece(s) and {rep.cavities} cavities)" if rep.cavities else ""


def _json_int(v: int) -> int | str:
    """Counts above 2**53 are written as decimal strings (exact in every JSON reader)."""
    return v if abs(v) < 2**53 else _digits(v)


def _digits(v: int) -> str:
    """The decimal digits of an exact count, however many (Python limits int -> str to 4300
    digits by default)."""
    old = sys.get_int_max_str_digits()
    sys.set_int_max_str_digits(0)
    try:
        return str(v)
    finally:
        sys.set_int_max_str_digits(old)


def _describe(tree) -> str:
    return f"{tree} flat" if isinstance(tree, int) else "[" + ",".join(map(str, tree)) + "]"


def _cmd_count(args) -> int:
    if args.json:
        census = candidate_census(args.lower, args.upper)
        s = args.singularities
        out = {
            "lower": args.lower,
            "upper": args.upper,
            "minimum_singularities": next(iter(census)),
            "census": {str(k): _json_int(v) for k, v in census.items()},
        }
        if s is not None:
            out["singularities"] = s
            out["count"] = _json_int(count_candidates(args.lower, args.upper, singularities=s))
        print(json.dumps(out))
    else:
        print(_digits(count_candidates(args.lower, args.upper, singularities=args.singularities)))
    return 0


def _cmd_candidates(args) -> int:
    it = enumerate_candidates(args.lower, args.upper, singularities=args.singularities)
    shown = 0
    if args.json:
        out = []
        for c in it:
            if shown >= args.limit:
                break
            out.append(c.to_dict())
            shown += 1
        print(json.dumps(out))
        return 0
    s = args.singularities if args.singularities is not None else minimum_singularities(args.lower, args.upper)
    total = count_candidates(args.lower, args.upper, singularities=s)
    print(f"lower {_describe(args.lower)}, upper {_describe(args.upper)}: {_digits(total)} "
          f"candidate{'s' if total != 1 else ''} with {s} singular point{'s' if s != 1 else ''}")
    for c in it:
        if shown >= args.limit:
            print(f"... ({total - shown} more; --limit N to see more)")
            break
        comps = "  ".join(
            f"{list(lo) if lo else '-'}~{list(up) if up else '-'}" for lo, up in c.components
        )
        pts = ", ".join(f"{p.kind}({p.side[0]}{list(p.contours)})" for p in c.singular_points)
        print(f"#{c.index:<6} {comps}   {pts}")
        shown += 1
    return 0


_FORMAT_OPTIONS = {  # which source options each format takes (CLI words)
    "structure": ("rtstruct", "vtm", "seg"),
    "label": ("labels", "seg"),
    "every": ("labels", "seg"),
}


def _kind(args) -> str:
    from .io import detect_format

    fmt = args.format or detect_format(args.input)
    return "vtm" if fmt == "vtp" and str(args.input).lower().endswith(".vtm") else fmt


def _load_input(args):
    from .io import load_with_notes

    kind = _kind(args)
    opts = {}
    for name, kinds in _FORMAT_OPTIONS.items():
        value = getattr(args, name, None)
        if value is None:
            continue
        if kind not in kinds:
            what = {"rtstruct": "an RTSTRUCT", "vtm": "a .vtm multiblock", "labels": "a label volume",
                    "seg": "a DICOM SEG",
                    "json": "a toposlice JSON stack", "csl": "a CSL file", "vtp": "a .vtp file"}
            raise ToposliceError(f"{args.input}: --{name} applies to {' or '.join(what[k] for k in kinds)} only; "
                                 f"this input is {what.get(kind, kind)}")
        opts[name] = value
    if getattr(args, "repair", False):
        opts["repair"] = True
    if getattr(args, "allow_external_files", False) and kind in ("vtm", "labels"):
        opts["allow_external"] = True
    stack, notes = load_with_notes(args.input, format=args.format, min_area=getattr(args, "min_area", None) or 0.0,
                                   **opts)
    for note in notes:
        _warn(note)
    return stack


def _warn(text: str) -> None:
    print(f"toposlice: warning: {_cli_words(text)}", file=sys.stderr)


_API_WORDS = [  # the API's words in an error message, and the CLI's
    (r"\bchoose one with label=N\b", "choose one with --label N"),
    (r"\bstructure=NAME or NUMBER\b", "--structure NAME or NUMBER"),
    (r"\bstructure=NAME\b", "--structure NAME"),
    (r"\blabel=N\b", "--label N"),
    (r"\bload with repair=True \(the CLI's --repair\)", "add --repair"),
    (r"\(--thickness MM, thickness=\.\.\.\)", "(--thickness MM)"),
    (r"\(--voxel\)", "(--voxel SIZE)"),
    (r"\bthickness must be\b", "--thickness must be"),
    (r"\ballow_external=True\b", "--allow-external-files"),
    (r"\bsearch_time\b", "--search-time"),
    (r"\bmin_area\b", "--min-area"),
    (r"\bgaps='error'", "--gaps error"),
]


def _cli_words(text: str) -> str:
    for a, b in _API_WORDS:
        text = re.sub(a, b, text)
    return " ".join(text.split())  # one line


def _is_multi(args) -> bool:
    return _kind(args) in ("rtstruct", "vtm")


def _listing(args, what: str, choose: str, items, columns) -> int:
    """``info`` on a file of several structures (segments, labels): a table, or JSON.
    ``columns``: (title, width (negative: left-aligned; 0: last, free), attribute)."""
    if args.json:
        print(json.dumps({"path": str(args.input), what: [{attr: getattr(x, attr) for _, _, attr in columns}
                                                          for x in items]}))
        return 0
    print(f"{args.input}: {len(items)} {what} (choose one with {choose})")

    def row(cells):
        return "  " + "  ".join(f"{c:<{-w}}" if w < 0 else (f"{c:>{w}}" if w else f"{c}")
                                for c, (_, w, _) in zip(cells, columns))

    print(row([t for t, _, _ in columns]))
    for x in items:
        print(row([getattr(x, attr) for _, _, attr in columns]))
    return 0


def _cmd_info(args) -> int:
    from .io import list_structures

    if _kind(args) == "labels" and args.label is None and getattr(args, "every", None) is None:
        from .io.labels import list_labels

        labels = list_labels(args.input, allow_external=args.allow_external_files)
        if len(labels) != 1:
            if args.json:
                print(json.dumps({"path": str(args.input), "labels": [{"label": v, "voxels": n} for v, n in labels]}))
                return 0
            print(f"{args.input}: {len(labels)} labels (choose one with --label N)")
            print(f"  {'label':>8}  {'voxels':>10}")
            for v, n in labels:
                print(f"  {v:>8}  {n:>10}")
            return 0
    if _kind(args) == "seg" and args.label is None and args.structure is None:
        from .io.dicom_seg import list_segments

        segments = list_segments(args.input)
        if len(segments) != 1:
            return _listing(args, "segments", "--label NUMBER or --structure LABEL", segments,
                            [("number", 6, "number"), ("frames", 6, "frames"), ("type", -10, "kind"),
                             ("label", 0, "label")])
    if args.structure is None and _is_multi(args):
        infos = list_structures(args.input, format=args.format)
        if len(infos) != 1:
            return _listing(args, "structures", "--structure NAME", infos,
                            [("number", 6, "number"), ("slices", 6, "slices"), ("contours", 8, "contours"),
                             ("name", 0, "name")])
    from .topology.stack_topology import IN_CONTEXT_LISTS, in_context_or_none

    stack = _load_input(args)
    rows, rankings = [], []
    for it in stack.interspaces:
        row = {"index": it.index, "lower_z": it.lower.z, "upper_z": it.upper.z,
               "lower_contours": len(it.lower), "upper_contours": len(it.upper)}
        try:
            s = it.minimum_singularities()
            row["minimum_singularities"] = s
            row["count"] = it.count(singularities=s)
            row["confidence"] = None
            if row["count"] <= LARGE_COUNT:  # beyond, the ranking is a search of seconds: info stays quick
                # (the lists the ranking in context is calibrated on; the confidence reads the first two)
                r = it.ranked(IN_CONTEXT_LISTS, time_limit=args.search_time)
                rankings.append(r)
                row["confidence"] = {"margin": None if r.margin in (None, float("inf")) else r.margin,
                                     "probability": r.confidence}
        except ToposliceError as e:
            row["minimum_singularities"] = None
            row["count"] = None
            row["confidence"] = None
            row["error"] = str(e)
        rows.append(row)
    # where every interspace was ranked
    contexts = (in_context_or_none(stack, rankings, time_limit=args.search_time, limit=WHOLE_STACK_LIMIT)
                if len(rankings) == len(rows) else [None] * len(rows))
    for row, ctx in zip(rows, contexts):
        row["in_context"] = None if ctx is None else {
            "margin": None if ctx.margin == float("inf") else ctx.margin, "probability": ctx.confidence}
    depths = [s.max_depth for s in stack.slices]
    counts = [len(s) for s in stack.slices]
    if args.json:
        out = {
            "source": {k: v for k, v in stack.source.items() if isinstance(v, (str, int, float, list))},
            "units": stack.units,
            "slices": [{"index": i, "z": s.z, "contours": len(s), "depth": s.max_depth, "tree": s.contour_tree()}
                       for i, s in enumerate(stack.slices)],
            "interspaces": [dict(r, count=None if r["count"] is None else _json_int(r["count"])) for r in rows],
        }
        print(json.dumps(out))
        return 0
    name = stack.source.get("structure")
    print(f"{args.input}" + (f": structure {name!r}" if name else ""))
    if stack.slices:
        z = stack.z
        print(f"  {len(stack)} slices, z from {z[0]:.6g} to {z[-1]:.6g} {stack.units}; "
              f"{sum(counts)} contours, up to {max(counts)} a slice; nesting depth up to {max(depths)}"
              f" ({sum(1 for s in stack.slices for d in s.depths() if d >= 2)} nested contours)")
        if stack.source.get("frame") is not None:
            n = [row[2] for row in stack.source["frame"][:3]]
            print(f"  planes not axial: normal ({', '.join(f'{x:.4f}' for x in n)}) in patient coordinates; z is the "
                  "height along it; meshes are written in patient coordinates")
    else:
        print("  no slices")
        return 0
    print(f"  {'Id':>4}  {'#Contours':>9}  {'#Singularities':>14}  {'#Candidates':>14}  {'Confidence':>10}  "
          f"{'In context':>10}   (upper-lower, as the paper)")
    huge = 0
    for r in rows:
        cnt = "too large" if r["count"] is None else _digits(r["count"])
        big = r["count"] is None or r["count"] > LARGE_COUNT
        huge += big
        sing = "-" if r["minimum_singularities"] is None else str(r["minimum_singularities"])
        p = (r.get("confidence") or {}).get("probability")
        conf = "-" if p is None else f"{p:.3f}"
        q = (r.get("in_context") or {}).get("probability")
        ctx = "-" if q is None else f"{q:.3f}"
        print(f"  {r['index']:>4}  {str(r['upper_contours']) + '-' + str(r['lower_contours']):>9}  {sing:>14}  {cnt:>14}"
              f"  {conf:>10}  {ctx:>10}" + ("  *" if big else ""))
    if huge:
        print(f"  * {huge} interspace(s) with more than 10^{round(math.log10(LARGE_COUNT))} candidates: the exact "
              "ranking of one interspace stops after --search-time SECONDS (default "
              f"{SEARCH_TIME_LIMIT:g}) and then ranks clusters of nearby contours (not exact); --min-area AREA "
              "drops small islands")
    print("  Confidence: the calibrated probability that the best-ranked candidate is the right one; in context: "
          "that the automatic (whole-stack) choice is (benchmarks/RESULTS.md)")
    if stack.describe_gaps():
        print(f"  {stack.describe_gaps()} (reconstruct --gaps split|bridge|error)")
    return 0


def _cmd_enumerate(args) -> int:
    stack = _load_input(args)
    n = len(stack.interspaces)
    if n == 0:
        raise ToposliceError(f"{args.input}: fewer than two slices, no interspace to enumerate")
    if args.interspace is not None:
        if not -n <= args.interspace < n:
            raise ToposliceError(f"--interspace {args.interspace} does not exist: the stack has {n} (0..{n - 1})")
        chosen = [stack.interspace(args.interspace)]
    else:
        chosen = stack.interspaces
    if args.components is not None or args.genus is not None:
        return _enumerate_constrained(args, stack, chosen)
    out = []
    if stack.describe_gaps():
        _warn(stack.describe_gaps())
    bar = _progress_bar(getattr(args, "progress", "auto"))
    whole = args.topology == "auto" and args.singularities is None and args.interspace is None
    # (lists of 20 in the whole stack: the confidence in context is calibrated on those)
    from .topology.stack_topology import IN_CONTEXT_LISTS

    depth = max(args.top, 2, IN_CONTEXT_LISTS if whole else 0)
    for n_done, it in enumerate(chosen):
        if bar is not None:
            bar(n_done, len(chosen), "ranking")
        r = it.ranked(depth, singularities=args.singularities, objective=args.objective,
                      time_limit=args.search_time)
        if not r.exhaustive:
            _warn(inexact_note(it, r, args.search_time))
        s = args.singularities if args.singularities is not None else (r.best.singularities if r.best else None)
        count = it.count(singularities=s) if s is not None else 0
        out.append((it, r, s, count))
    if bar is not None:
        bar(None, None)
    summary, picks, contexts = None, [None] * len(out), [None] * len(out)
    if whole:
        from .topology.stack_topology import best_priced

        res = best_priced(stack, objective=args.objective, time_limit=args.search_time,
                          rankings=[r for _, r, _, _ in out], limit=WHOLE_STACK_LIMIT, in_context=True)
        topo = res.topology
        contexts = res.in_context or contexts
        summary = {"mode": "auto", "components": topo.components, "genus": topo.genus,
                   "short_handles": topo.short_handles, "cost": topo.cost, "exact": res.exact}
        for k, ((it, r, _, _), c) in enumerate(zip(out, topo.choices)):
            key = tuple(c.components)
            rank = next((x.rank for x in r.candidates if tuple(x.components) == key), None)
            picks[k] = (rank, c)

    def conf(r):
        return {"margin": None if r.margin is None or r.margin == float("inf") else r.margin,
                "probability": r.confidence}

    def in_context(ctx):
        # the listed candidates by their least whole-stack cost: their own ranks, those costs
        return {"ranks": [c.rank for c in ctx.candidates[:args.top]],
                "stack_costs": list(ctx.stack_costs[:args.top]),
                "margin": None if ctx.margin == float("inf") else ctx.margin,
                "probability": ctx.confidence}

    if args.json:
        doc = {"source": {k: v for k, v in stack.source.items() if isinstance(v, (str, int, float))},
               "objective": args.objective,
               "topology": summary or {"mode": "local" if args.singularities is None else "given singularities"},
               "interspaces": [dict({
                   "index": it.index, "lower_contours": len(it.lower), "upper_contours": len(it.upper),
                   "singularities": s, "count": _json_int(count),
                   "exhaustive": r.exhaustive, "method": r.method, "confidence": conf(r),
                   "candidates": [{"rank": c.rank, "cost": c.cost, "singularities": c.singularities,
                                   "components": [[list(a), list(b)] for a, b in c.components],
                                   "singular_points": [{"kind": p.kind, "side": p.side, "contours": list(p.contours)}
                                                       for p in c.singular_points]} for c in r.candidates[:args.top]],
               }, **({"chosen": {"rank": pick[0], "cost": pick[1].cost, "singularities": pick[1].singularities,
                                 "components": [[list(a), list(b)] for a, b in pick[1].components]}}
                     if pick is not None else {}),
                  **({"in_context": in_context(ctx)} if ctx is not None else {}))
                   for (it, r, s, count), pick, ctx in zip(out, picks, contexts)]}
        print(json.dumps(doc))
        return 0
    if summary is not None:
        print(f"whole-stack choice (prices per handle and per extra component): {summary['components']} component(s), "
              f"genus {summary['genus']} ({summary['short_handles']} of its holes on one slice only), "
              f"cost {summary['cost']:.4f}" + ("" if summary["exact"] else
                                                                         " (not proved optimal beyond the lists)"))
    for (it, r, s, count), pick, ctx in zip(out, picks, contexts):
        how = "given" if args.singularities is not None else "chosen by the objective"
        p = r.confidence
        print(f"interspace {it.index} (z {it.lower.z:.6g} -> {it.upper.z:.6g}): {len(it.upper)}-{len(it.lower)} contours, "
              f"{s} singular points ({how}), {count} candidates; top {min(len(r), args.top)} by {args.objective}"
              + ("" if r.exhaustive else " (search stopped early: not exact)")
              + ("" if p is None else f"; confidence {p:.3f}")
              + ("" if ctx is None else f", in the whole stack {ctx.confidence:.3f}"))
        for c in r.candidates[:args.top]:
            comps = "  ".join(f"{list(lo) if lo else '-'}~{list(up) if up else '-'}" for lo, up in c.components)
            mark = "  <- whole-stack choice" if pick is not None and pick[0] == c.rank and c.rank != 0 else ""
            print(f"  #{c.rank:<3} cost {c.cost:8.4f}  s={c.singularities}  {comps}{mark}")
        if pick is not None and (pick[0] is None or pick[0] >= args.top):
            comps = "  ".join(f"{list(lo) if lo else '-'}~{list(up) if up else '-'}" for lo, up in pick[1].components)
            print(f"  whole-stack choice: rank {pick[0] if pick[0] is not None else '>' + str(len(r) - 1)} "
                  f"cost {pick[1].cost:8.4f}  {comps}")
    return 0


def _enumerate_constrained(args, stack, chosen) -> int:
    res = stack.best_topology(components=args.components, genus=args.genus, objective=args.objective,
                              time_limit=args.search_time)
    topo = res.topology
    rows = [(it, topo.choices[it.index]) for it in chosen]
    if args.json:
        print(json.dumps({
            "source": {k: v for k, v in stack.source.items() if isinstance(v, (str, int, float))},
            "objective": args.objective,
            "topology": {"components": topo.components, "genus": topo.genus, "cost": topo.cost, "exact": res.exact},
            "interspaces": [{
                "index": it.index, "lower_contours": len(it.lower), "upper_contours": len(it.upper),
                "singularities": c.singularities, "count": _json_int(it.count(singularities=c.singularities)),
                "candidates": [{"rank": c.rank, "cost": c.cost, "singularities": c.singularities,
                                "components": [[list(a), list(b)] for a, b in c.components],
                                "singular_points": [{"kind": p.kind, "side": p.side, "contours": list(p.contours)}
                                                    for p in c.singular_points]}],
            } for it, c in rows]}))
        return 0
    print(f"best topology with {topo.components} component(s) and genus {topo.genus}: total cost {topo.cost:.4f} "
          f"(objective {args.objective}{', exact' if res.exact else ''})")
    for it, c in rows:
        comps = "  ".join(f"{list(lo) if lo else '-'}~{list(up) if up else '-'}" for lo, up in c.components)
        print(f"  interspace {it.index:<4} rank {c.rank:<4} cost {c.cost:8.4f}  s={c.singularities}  {comps}")
    return 0


def _progress_bar(mode: str):
    """A progress callback ``(done, total, what)`` drawing one line on standard error, or None
    (``mode``: "auto" draws it only on a terminal, "on" always, "off" never)."""
    if mode == "off" or (mode == "auto" and not sys.stderr.isatty()):
        return None
    state = {"shown": False}

    def bar(done, total, what=""):
        if done is None:
            if state["shown"]:
                sys.stderr.write("\n")
                sys.stderr.flush()
            return
        width = 30
        k = int(width * done / max(total, 1))
        sys.stderr.write(f"\r[{'#' * k}{'.' * (width - k)}] {done}/{total} {what:<24s}")
        sys.stderr.flush()
        state["shown"] = True

    return bar


def _cmd_reconstruct(args) -> int:
    from .io.mesh_files import write_mesh
    from .mesh.reconstruct import reconstruct, require_closed
    from .topology.topology_file import save_topology

    from .io._common import check_output

    mode = args.topology in TOPOLOGY_MODES and not os.path.isfile(args.topology or "")
    check_output(args.output, "mesh", inputs=(args.input, None if mode else args.topology))
    if args.save_topology:
        check_output(args.save_topology, "json", inputs=(args.input,), option="--save-topology")
    if args.mask:
        check_output(args.mask, "mask", inputs=(args.input,), option="--mask")
    grid = None
    if args.reference is not None:
        if not args.mask:
            raise ToposliceError("--reference gives the grid of the --mask; give --mask OUT.nii.gz as well")
        from .io.reference import read_grid

        if args.voxel is not None:
            raise ToposliceError("--voxel and --reference both set the mask's grid; give one of them")
        grid = read_grid(args.reference)  # before the work: a bad reference is refused at once
    if args.topology and not mode and not os.path.isfile(args.topology):
        raise ToposliceError(f"--topology {args.topology}: no such file (or one of {', '.join(TOPOLOGY_MODES)})")
    stack = _load_input(args)
    bar = _progress_bar(args.progress)
    try:
        r = reconstruct(stack, args.topology or "auto", objective=args.objective, smoothing=args.smoothing,
                        end_caps=args.end_caps, joins=args.joins, components=args.components, genus=args.genus,
                        progress=bar, thickness=args.thickness, gaps=args.gaps, search_time=args.search_time)
    finally:
        if bar is not None:
            bar(None, None)
    for w in r.warnings:
        _warn(w)
    if args.end_caps != "none":
        require_closed(r, args.input)
    if args.mask:  # before any file is written: a mask too large is refused here
        if grid is None:
            from .mesh.voxelize import ImageGrid

            grid = ImageGrid.covering(r.vertices, args.voxel or 1.0)
        m = r.mask_on(grid)
    write_mesh(args.output, r.vertices, r.faces)
    if args.save_topology:
        save_topology(args.save_topology, r.choices, r.singular_points)
    if args.mask:
        from .mesh.voxelize import write_mask

        write_mask(args.mask, m, grid=grid)
        size = "x".join(f"{x:.4g}" for x in grid.spacing)
        print(f"wrote {args.mask}: {m.shape[0]}x{m.shape[1]}x{m.shape[2]} voxels of {size} {stack.units}"
              + (f" (the grid of {args.reference})" if args.reference else "")
              + f", {int(m.sum())} inside ({m.sum() * grid.voxel_volume:.6g} {stack.units}^3)")
    rep = r.report
    state = ("closed, oriented, manifold" + (f", {rep.self_intersections} crossing face pairs" if rep.self_intersections
             else ", no self-intersection")) if rep.ok else (
        f"NOT a closed manifold (closed={rep.closed}, oriented={rep.oriented}, vertex-manifold={rep.vertex_manifold})")
    print(f"wrote {args.output}: {len(r.vertices)} vertices, {len(r.faces)} faces; {state}; "
          f"{rep.components} component(s){_cavities(rep)}, genus {rep.genus}; volume {r.volume:.6g} {stack.units}^3"
          + (f" ({r.volume / 1000:.2f} cc)" if stack.units == "mm" else ""))
    return 0


def default_topology_path(args, stack) -> str:
    """Where ``select`` saves without ``--save-topology``: the current directory, named after
    the input and the structure (or label)."""
    stem = os.path.basename(os.path.normpath(str(args.input)))
    for ext in (".nii.gz", ".json", ".dcm", ".nii", ".nrrd", ".mha", ".mhd", ".vtp", ".vtm", ".csl"):
        if stem.lower().endswith(ext):
            stem = stem[: -len(ext)]
            break
    what = args.structure if args.structure is not None else (f"label{args.label}" if args.label is not None else "")
    name = f"{stem}-{what}" if what else stem
    name = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._") or "stack"
    return os.path.join(os.getcwd(), f"{name}.topology.json")


def _cmd_select(args) -> int:
    from .io._common import check_output
    from .web.server import _require_server, serve
    from .web.session import SelectorSession

    _require_server()  # before any work: a missing extra is one line
    if args.topology and not os.path.isfile(args.topology):
        raise ToposliceError(f"--topology {args.topology}: no such file")
    stack = _load_input(args)
    if len(stack.slices) < 2:
        raise ToposliceError(f"{args.input}: the selector needs at least two slices; this stack has {len(stack.slices)}")
    save = args.save_topology or default_topology_path(args, stack)
    check_output(save, "json", inputs=(args.input,), option="--save-topology")
    print("toposlice: building the surface of the " + ("automatic topology" if not args.topology else "topology file")
          + " ...", file=sys.stderr, flush=True)
    session = SelectorSession(stack, args.topology or "auto", save_path=save, objective=args.objective,
                              search_time=args.search_time)
    code = serve(session, port=args.port, open_browser=not args.no_browser,
                 announce=lambda line: print(line, flush=True))
    print("toposlice selector: stopped", file=sys.stderr)
    return code


def _cmd_batch(args) -> int:
    from .batch import MESH_EXTENSIONS, expand_jobs, read_manifest, run_batch

    one_input = args.all or args.structure is not None or args.label is not None
    if one_input:
        if not os.path.isfile(args.source):
            raise ToposliceError(f"{args.source}: no such input")
        row = {"input": os.path.abspath(args.source), "where": os.path.basename(args.source)}
        if args.all:
            if args.structure is not None or args.label is not None:
                raise ToposliceError("--all and --structure / --label exclude each other")
            row["all"] = True
        elif args.structure is not None:
            row["structure"] = args.structure
        else:
            row["label"] = args.label
        rows, base = [row], os.getcwd()
    else:
        low = str(args.source).lower()
        if not low.endswith((".csv", ".json")) and os.path.isfile(args.source):
            raise ToposliceError(f"{args.source}: a manifest is a .csv or .json file; to run every structure of "
                                 "this input, add --all")
        rows, base = read_manifest(args.source), os.path.dirname(os.path.abspath(args.source))
    defaults = {k: getattr(args, k) for k in ("objective", "smoothing", "end_caps", "joins", "topology", "search_time",
                                              "format", "every", "min_area", "voxel")
                if getattr(args, k, None) is not None}
    if args.repair:
        defaults["repair"] = True
    if args.mask:
        defaults["mask"] = True
    if args.mesh_format:
        defaults["mesh"] = args.mesh_format
    if args.reference is not None:  # relative to the working directory, not to the manifest
        defaults["reference"] = os.path.abspath(args.reference)
    jobs = expand_jobs(rows, base_dir=base, defaults=defaults)
    print(f"toposlice batch: {len(jobs)} job(s) -> {os.path.abspath(args.out)} "
          f"(scheduler {args.scheduler}{f', {args.workers} workers' if args.workers else ''})", file=sys.stderr)
    bar = _batch_progress(args.progress, len(jobs))
    try:
        res = run_batch(jobs, args.out, scheduler=args.scheduler, workers=args.workers, retries=args.retries,
                        force=args.force, threads=args.threads, dashboard=args.dashboard, progress=bar)
    finally:
        if bar is not None:
            bar(None, None, None)
    _print_batch_table(res)
    return 0 if res.ok else 1


def _batch_progress(mode: str, total: int):
    """A tqdm bar over the jobs on standard error (a plain line each when tqdm is missing)."""
    if mode == "off" or (mode == "auto" and not sys.stderr.isatty()):
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        def plain(done, n, res):
            if done is not None:
                print(f"[{done}/{n}] {res.job.name}: {res.status}", file=sys.stderr)
        return plain
    t = tqdm(total=total, unit="job", file=sys.stderr, dynamic_ncols=True)

    def bar(done, n, res):
        if done is None:
            t.close()
            return
        t.set_postfix_str(f"{res.job.name}: {res.status}", refresh=False)
        t.update(done - t.n)

    return bar


def _print_batch_table(res) -> None:
    rows = [("job", "status", "volume", "comp", "genus", "seconds", "message")]
    for r in res.results:
        rep = r.report or {}
        vol = rep.get("volume_cc")
        vol = f"{vol:.2f} cc" if vol is not None else (f"{rep['volume']:.6g}" if rep.get("volume") is not None else "")
        secs = (rep.get("timings") or {}).get("total")
        msg = (r.message or "").replace("\n", " ")
        rows.append((r.job.name, r.status + (f" ({r.attempts} tries)" if r.attempts > 1 else ""), vol,
                     str(rep.get("components", "")), "" if rep.get("genus") is None else str(rep["genus"]),
                     "" if secs is None else f"{secs:.2f}", msg[:100] + ("..." if len(msg) > 100 else "")))
    widths = [max(len(row[c]) for row in rows) for c in range(len(rows[0]) - 1)]
    for row in rows:
        print("  ".join(x.ljust(w) for x, w in zip(row, widths)) + "  " + row[-1])
    n_ok = sum(r.status == "ok" for r in res.results)
    n_skip = sum(r.status == "skipped" for r in res.results)
    n_bad = len(res.results) - n_ok - n_skip
    print(f"{len(res.results)} job(s): {n_ok} done, {n_skip} already done (skipped), {n_bad} failed; "
          f"{res.seconds:.1f} s; summary in {res.summary}")


def _cmd_demo(args) -> int:
    from .demo import sample_stacks
    from .io.mesh_files import write_mesh
    from .mesh.reconstruct import reconstruct

    os.makedirs(args.output, exist_ok=True)
    bad = 0
    for name, st in sample_stacks().items():
        r = reconstruct(st)
        out = os.path.join(args.output, f"{name}.stl")
        write_mesh(out, r.vertices, r.faces)
        st.save(os.path.join(args.output, f"{name}.json"))
        rep = r.report
        bad += not rep.ok
        print(f"{name:7s} {len(st)} slices -> {out}: {len(r.faces)} faces, "
              f"{'closed manifold' if rep.ok else 'NOT closed/manifold'}, {rep.components} component(s){_cavities(rep)}, "
              f"genus {rep.genus}, volume {r.volume:.1f} mm^3")
    return 1 if bad else 0


def _cmd_convert(args) -> int:
    from .io._common import check_output

    check_output(args.output, "json", inputs=(args.input,))
    stack = _load_input(args)
    stack.save(args.output)
    print(f"wrote {args.output}: {len(stack)} slices, {sum(len(s) for s in stack.slices)} contours")
    return 0


def _cmd_tables(args) -> int:
    all_ok = True
    report = {}
    for title, rows in TABLES.items():
        lines = []
        for ident, upper, lower, s, paper, correct in rows:
            ours = count_candidates(lower, upper, singularities=s)
            ok = ours == paper
            all_ok &= ok
            lines.append((ident, f"{upper}-{lower}", s, paper, ours, ok))
        report[title] = lines
    if args.json:
        print(json.dumps({t: [dict(zip(("id", "contours", "singularities", "paper", "toposlice", "equal"), r))
                              for r in rows] for t, rows in report.items()}))
        return 0 if all_ok else 1
    for title, lines in report.items():
        print(title)
        print(f"  {'Id':>3}  {'#Contours':>9}  {'#Sing.':>6}  {'paper':>8}  {'toposlice':>9}")
        for ident, contours, s, paper, ours, ok in lines:
            print(f"  {ident:>3}  {contours:>9}  {s:>6}  {paper:>8}  {ours:>9}  {'ok' if ok else 'DIFFERENT'}")
        print()
    n = sum(len(v) for v in report.values())
    same = sum(r[-1] for v in report.values() for r in v)
    print(f"{same} of {n} rows reproduced exactly (upper-lower contours, flat slices).")
    return 0 if all_ok else 1


def _build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="toposlice",
        description="Enumerate, count and choose how the contours of adjacent slices connect.",
        epilog="Trees: a number N is N contours side by side; a comma-separated parent list "
        "(-1 = outside everything) gives nesting, e.g. --lower=-1,-1,0 (use '=' for lists "
        "that start with '-').",
    )
    p.add_argument("--version", action="version", version=f"toposlice {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    def interspace(q):
        q.add_argument("--lower", type=_tree_arg, required=True, metavar="TREE",
                       help="contours of the lower slice: a count or a parent list")
        q.add_argument("--upper", type=_tree_arg, required=True, metavar="TREE",
                       help="contours of the upper slice: a count or a parent list")
        q.add_argument("--singularities", "-s", type=_int_in(0, 10**6, "--singularities"), default=None, metavar="S",
                       help="number of singular points (default: the minimum)")
        q.add_argument("--json", action="store_true", help="machine-readable output")

    q = sub.add_parser("count", help="count the candidates of an interspace exactly",
                       description="Count the candidates of an interspace exactly, without "
                       "enumerating them. With --json, print every feasible number of "
                       "singular points and its count (counts of 2**53 and above as "
                       "decimal strings).")
    interspace(q)
    q.set_defaults(func=_cmd_count)

    q = sub.add_parser("candidates", help="list the candidates of an interspace",
                       description="List candidates in enumeration order: components as "
                       "lower~upper contours, and singular points.")
    interspace(q)
    q.add_argument("--limit", type=_int_in(0, MAX_TOP, "--limit"), default=20, metavar="N",
                   help="show at most N (default 20)")
    q.set_defaults(func=_cmd_candidates)

    def search(q):
        q.add_argument("--search-time", type=_float_in(0, 1e6, "--search-time", open_low=True), dest="search_time",
                       metavar="SECONDS", help=f"time for the exact ranking of one interspace (default "
                       f"{SEARCH_TIME_LIMIT:g}); past it, interspaces of many islands are ranked by clusters of "
                       "nearby contours (not exact, with a warning)")

    def source(q):
        q.add_argument("input", metavar="INPUT", help="contour stack: .json, RTSTRUCT .dcm, .nii[.gz], "
                       ".nrrd/.mha, .csl, .vtp/.vtm")
        q.add_argument("--structure", metavar="NAME", help="structure (ROI name or number) of an RTSTRUCT or .vtm")
        q.add_argument("--label", type=_int_in(-2**63, 2**63 - 1, "--label"), metavar="N",
                       help="label of a label volume")
        q.add_argument("--every", type=_int_in(1, 10**6, "--every"), metavar="K",
                       help="label volumes: keep every K-th slice")
        q.add_argument("--format", choices=FORMATS,
                       help="input format (default: from the file)")
        q.add_argument("--repair", action="store_true",
                       help="make invalid contours valid (GEOS; overlaps of one structure by the even-odd rule) "
                       "instead of refusing them; each change is reported")
        q.add_argument("--min-area", type=_float_in(0, math.inf, "--min-area"), default=0.0, metavar="AREA",
                       dest="min_area", help="drop contours enclosing less than AREA (units^2), with what they "
                       "contain (default 0: keep every contour)")
        q.add_argument("--allow-external-files", action="store_true", dest="allow_external_files",
                       help="let a .vtm or a detached header (.mhd, .nhdr) name files outside its own folder")

    q = sub.add_parser("info", help="slices, contours, nesting and candidates per interspace",
                       description="Describe a contour stack: slices, contours a slice, nesting depth, "
                       "and for every interspace its contour counts, minimum number of singular points "
                       "and number of candidates at that minimum. An RTSTRUCT without --structure "
                       "lists its structures.")
    source(q)
    q.add_argument("--json", action="store_true", help="machine-readable output")
    search(q)
    q.set_defaults(func=_cmd_info)

    q = sub.add_parser("enumerate", help="the best candidates of each interspace, ranked",
                       description="Rank the candidates of every interspace (or one) by an objective "
                       "and print the best, exactly. Without --singularities the objective chooses "
                       "the number of singular points too.")
    source(q)
    q.add_argument("--interspace", type=_int_in(-10**9, 10**9, "--interspace"), metavar="I",
                   help="only interspace I (between slices I and I+1)")
    q.add_argument("--top", type=_int_in(1, MAX_TOP, "--top"), default=5, metavar="K",
                   help=f"how many candidates per interspace (default 5, at most {MAX_TOP})")
    q.add_argument("--singularities", "-s", type=_int_in(0, 10**6, "--singularities"), metavar="N",
                   help="fix the number of singular points")
    q.add_argument("--objective", default="overlap", choices=OBJECTIVES,
                   help="ranking objective (default overlap)")
    q.add_argument("--components", type=_int_in(1, 10**6, "--components"), metavar="C",
                   help="whole stack: the best topology whose surface has C connected components")
    q.add_argument("--genus", type=_int_in(0, 10**6, "--genus"), metavar="G",
                   help="whole stack: the best topology of total genus G")
    q.add_argument("--topology", default="auto", choices=TOPOLOGY_MODES,
                   help="auto (default): also mark the whole-stack choice (interspace costs plus a price per handle "
                   "and per extra component); local: each interspace alone")
    search(q)
    q.add_argument("--json", action="store_true", help="machine-readable output")
    q.set_defaults(func=_cmd_enumerate)

    q = sub.add_parser("reconstruct", help="build the closed surface and write STL/OBJ/PLY",
                       description="Choose the topology (automatically, under constraints, or from a "
                       "file written by --save-topology) and build the closed surface.")
    source(q)
    q.add_argument("-o", "--output", required=True, metavar="OUT.{stl,obj,ply,vtp}", help="mesh file to write (binary STL, OBJ, binary PLY or "
                   "VTK PolyData; OBJ, PLY and VTP with vertex normals)")
    q.add_argument("--topology", metavar="FILE", help="replay the per-interspace choices of a topology file; or "
                   "auto (default: the whole-stack choice, interspace costs plus a price per handle and per extra "
                   "piece) or local (each interspace's own best)")
    q.add_argument("--save-topology", metavar="FILE", help="write the choices used, to replay them later")
    q.add_argument("--objective", default="overlap", choices=OBJECTIVES)
    q.add_argument("--smoothing", default="interpolating", choices=SMOOTHING,
                   help="interpolating (default) keeps the surface on the input contours")
    q.add_argument("--end-caps", default="smooth", choices=END_CAPS, dest="end_caps",
                   help="smooth: a dome over each end region; flat: each end region closed in its "
                   "plane (a ring stays a ring either way); none: open")
    q.add_argument("--joins", default="morph", choices=JOINS,
                   help="morph (default): joins, vanishing contours and domes follow a morph of the "
                   "component's signed distances; bridge: SPEC section 7 literally (closest-point bridges)")
    q.add_argument("--progress", default="auto", choices=("auto", "on", "off"),
                   help="a progress bar on standard error (auto: when it is a terminal)")
    q.add_argument("--components", type=_int_in(1, 10**6, "--components"), metavar="C",
                   help="ask for C connected components")
    q.add_argument("--genus", type=_int_in(0, 10**6, "--genus"), metavar="G", help="ask for total genus G")
    q.add_argument("--mask", metavar="OUT.nii.gz", help="also write a voxel mask of the surface (.nii, .nii.gz, "
                   ".nrrd, .mha)")
    q.add_argument("--reference", metavar="IMAGE", help="the mask on this image's grid (origin, spacing, "
                   "direction): a .nii[.gz], .nrrd, .mha or a DICOM series folder (default: an axis-aligned "
                   "grid of --voxel)")
    q.add_argument("--voxel", type=_float_in(0, 1e6, "--voxel", open_low=True), default=None, metavar="SIZE",
                   help="voxel size of --mask without --reference (default 1)")
    q.add_argument("--thickness", type=_float_in(0, 1e6, "--thickness", open_low=True), metavar="MM",
                   help="a structure on a single plane: the thickness of its slab (default: the voxel size of a "
                   "label volume, the plane spacing of an RTSTRUCT's other structures)")
    q.add_argument("--gaps", default="split", choices=GAPS,
                   help="an interspace far wider than the stack's usual spacing (planes left out): split (default: "
                   "the surface is closed on both sides of the gap), bridge (joined across it), error (refuse)")
    search(q)
    q.set_defaults(func=_cmd_reconstruct)

    q = sub.add_parser("select", help="choose the topology in the browser (a local page)",
                       description="Start the topology selector: a local web page listing every "
                       "interspace's ranked candidates, the slice pair, the Reeb graph and the 3D surface, "
                       "rebuilt after each choice. Prints its address first, opens it in the default "
                       "browser and serves until Ctrl-C. Save writes the topology file, which "
                       "'toposlice reconstruct --topology FILE' replays.")
    source(q)
    q.add_argument("--topology", metavar="FILE", help="start from the choices of a topology file")
    q.add_argument("--save-topology", metavar="FILE", help="where Save writes the topology file (default: "
                   "INPUT-STRUCTURE.topology.json in the current directory)")
    q.add_argument("--port", type=_int_in(0, 65535, "--port"), default=0, metavar="P",
                   help="port on 127.0.0.1 (default 0: a free one)")
    q.add_argument("--no-browser", action="store_true", dest="no_browser", help="do not open a browser")
    q.add_argument("--objective", default="overlap", choices=OBJECTIVES)
    search(q)
    q.set_defaults(func=_cmd_select)

    q = sub.add_parser("batch", help="reconstruct many structures (a manifest, or every one of an input) on Dask",
                       description="Run the jobs of a manifest (CSV or JSON: one row per job, with input and "
                       "structure, label or all, and any reconstruct option) or every structure of one input "
                       "(INPUT --all), on a local Dask cluster or a running one. Each job writes its mesh, "
                       "topology file and JSON report to DIR; DIR/summary.csv lists them all. Jobs already done "
                       "with the same inputs and options are skipped. Exit status 0 when every job succeeded, "
                       "1 when some failed, 2 for a bad manifest or option.")
    q.add_argument("source", metavar="MANIFEST|INPUT", help="a .csv or .json manifest; or an input with --all, "
                   "--structure or --label")
    q.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    q.add_argument("--all", action="store_true", help="every non-empty structure or label of INPUT")
    q.add_argument("--structure", metavar="NAME", help="one structure of INPUT")
    q.add_argument("--label", type=_int_in(-2**63, 2**63 - 1, "--label"), metavar="N", help="one label of INPUT")
    q.add_argument("--scheduler", default="local", metavar="local|serial|ADDRESS",
                   help="local (default): a Dask LocalCluster on this machine; ADDRESS (tcp://host:8786): a running "
                   "Dask scheduler; serial: one job after another in this process, without Dask")
    q.add_argument("--workers", type=_int_in(1, 4096, "--workers"), metavar="N",
                   help="worker processes of the local cluster (default: one a core)")
    q.add_argument("--retries", type=_int_in(0, 100, "--retries"), default=2, metavar="K",
                   help="tries after the first for a job whose worker crashed or that failed unexpectedly "
                   "(default 2; an error of the input is not retried)")
    q.add_argument("--force", action="store_true", help="run every job again, even where its outputs exist")
    q.add_argument("--threads", type=_int_in(1, 1024, "--threads"), default=1, metavar="N",
                   help="threads of each worker (OMP, OpenBLAS, MKL, Rayon; default 1)")
    q.add_argument("--dashboard", action="store_true", help="serve the local cluster's dashboard on 127.0.0.1:8787")
    q.add_argument("--progress", default="auto", choices=("auto", "on", "off"),
                   help="a progress bar over the jobs (auto: on a terminal)")
    g = q.add_argument_group("defaults for every job (a manifest's columns override them)")
    g.add_argument("--format", choices=FORMATS, help="input format (default: from the extension or the content)")
    g.add_argument("--every", type=_int_in(1, 10**6, "--every"), metavar="K", help="label volumes: every K-th plane")
    g.add_argument("--repair", action="store_true", help="repair invalid contours")
    g.add_argument("--min-area", type=_float_in(0, math.inf, "--min-area"), dest="min_area", metavar="AREA",
                   help="drop contours enclosing less than AREA")
    g.add_argument("--topology", choices=TOPOLOGY_MODES, help="auto (default) or local")
    g.add_argument("--objective", choices=OBJECTIVES)
    g.add_argument("--smoothing", choices=SMOOTHING)
    g.add_argument("--end-caps", choices=END_CAPS, dest="end_caps")
    g.add_argument("--joins", choices=JOINS)
    g.add_argument("--search-time", type=_float_in(0, 1e6, "--search-time", open_low=True), dest="search_time",
                   metavar="SECONDS")
    g.add_argument("--mesh-format", choices=("stl", "obj", "ply", "vtp"), dest="mesh_format",
                   help="the mesh files written (default stl)")
    g.add_argument("--mask", action="store_true", help="also write NAME.mask.nii.gz")
    g.add_argument("--reference", metavar="IMAGE", help="the masks on this image's grid")
    g.add_argument("--voxel", type=_float_in(0, 1e6, "--voxel", open_low=True), metavar="SIZE",
                   help="voxel size of the masks without --reference (default 1)")
    q.set_defaults(func=_cmd_batch)

    q = sub.add_parser("demo", help="reconstruct the embedded samples (no download)",
                       description="Reconstruct the samples the project generates itself (a branching "
                       "tube, a ring, a hollow cup) and write their meshes and stacks.")
    q.add_argument("--output", default="demo-output", metavar="DIR", help="directory to write (default demo-output)")
    q.set_defaults(func=_cmd_demo)

    q = sub.add_parser("convert", help="convert an input to toposlice JSON",
                       description="Read any supported input, validate it, and write toposlice JSON.")
    source(q)
    q.add_argument("-o", "--output", required=True, metavar="OUT.json", help="output file")
    q.set_defaults(func=_cmd_convert, search_time=None)

    q = sub.add_parser("tables", help="recompute the paper's Tables 1 and 2",
                       description="Recompute the candidate counts of the paper's Tables 1 and 2 "
                       "and print them beside the published values.")
    q.add_argument("--json", action="store_true", help="machine-readable output")
    q.set_defaults(func=_cmd_tables)
    return p


def _join_negative_values(argv: list[str]) -> list[str]:
    """Let ``--lower -1,0`` work like ``--lower=-1,0`` (argparse would take it for an option)."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        a = argv[i]
        if a in ("--lower", "--upper") and i + 1 < len(argv) and re.fullmatch(r"-\d[\d,\s\-]*", argv[i + 1]):
            out.append(f"{a}={argv[i + 1]}")
            i += 2
            continue
        out.append(a)
        i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status."""
    argv = _join_negative_values(list(sys.argv[1:] if argv is None else argv))
    parser = _build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return EXIT_USAGE
    import logging
    import warnings

    import numpy as np

    logging.getLogger("pydicom").setLevel(logging.CRITICAL)
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")  # library warnings never reach the user as extra lines
            return args.func(args)
    except ToposliceError as e:
        print(f"toposlice: error: {_cli_words(str(e))}", file=sys.stderr)
        return EXIT_USAGE
    except RecursionError:
        print("toposlice: error: the input is nested too deeply", file=sys.stderr)
        return EXIT_USAGE
    except MemoryError:
        print("toposlice: error: not enough memory for this input (see toposlice.limits)", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # e.g. piped into head
        return 0
    except KeyboardInterrupt:
        print("toposlice: interrupted", file=sys.stderr)
        return 130
    except OSError as e:  # a file that cannot be read or written
        where = f"{e.filename}: " if getattr(e, "filename", None) else ""
        why = "the disk is full" if getattr(e, "errno", None) == 28 else (e.strerror or str(e))
        print(f"toposlice: error: {where}{_cli_words(str(why))}", file=sys.stderr)
        return EXIT_USAGE
    except Exception as e:  # a bug: one line for the user, the traceback on request
        if os.environ.get("TOPOSLICE_DEBUG"):
            raise
        print(f"toposlice: internal error: {type(e).__name__}: {e} (please report it; "
              "TOPOSLICE_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
