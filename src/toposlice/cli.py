"""The ``toposlice`` command line.

Every user error ends with one line on standard error and exit status 2; no traceback.
"""

from __future__ import annotations

import argparse
import json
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
from .topology.paper import TABLES

__all__ = ["main"]

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one clear line, exit 2
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _tree_arg(text: str):
    """``6`` (six contours side by side) or ``-1,-1,0`` (a parent list)."""
    text = text.strip()
    if re.fullmatch(r"\d+", text):
        return int(text)
    parts = [p.strip() for p in text.strip("[]").split(",") if p.strip()]
    if not parts and text.strip("[] ") == "":
        return []
    try:
        return [int(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number of contours (e.g. 6) or a comma-separated parent list "
            f"(e.g. -1,-1,0), got {text!r}"
        ) from None


def _json_int(v: int) -> int | str:
    """Counts above 2**53 are written as decimal strings (exact in every JSON reader)."""
    return v if abs(v) < 2**53 else str(v)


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
        print(count_candidates(args.lower, args.upper, singularities=args.singularities))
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
    print(f"lower {_describe(args.lower)}, upper {_describe(args.upper)}: {total} "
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
        q.add_argument("--singularities", "-s", type=int, default=None, metavar="S",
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
    q.add_argument("--limit", type=int, default=20, metavar="N", help="show at most N (default 20)")
    q.set_defaults(func=_cmd_candidates)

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
    try:
        return args.func(args)
    except ToposliceError as e:
        print(f"toposlice: error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:  # e.g. piped into head
        return 0
    except KeyboardInterrupt:
        print("toposlice: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
