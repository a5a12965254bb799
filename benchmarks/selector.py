"""Benchmark of the topology selector in headless Chromium (issue 12), on the breast Lt Lung.

- page load to the first 3D frame: from ``page.goto`` (the address with the token, its redirect
  included) to the first frame that shows the surface, wall clock; best of ``--runs`` fresh pages;
- a choice to the updated 3D surface: from the click on a candidate to the frame that shows the
  rebuilt surface (the page's own clock, ``window.__toposlice.updates``); over ``--choices``
  clicks on the ambiguous interspaces, alternating their second and first candidates;
- the candidate list: from selecting an interspace to its ranked list drawn (the request
  included), for every interspace, on a warm session (rankings computed once, as on first use).

    .venv/bin/python benchmarks/selector.py [--runs 3] [--choices 20] [--json] [--screenshot FILE]

Needs Chromium (``apt-get install chromium``) and Playwright (``requirements-dev.txt``).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import statistics
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))

import toposlice  # noqa: E402
from toposlice.web.session import SelectorSession  # noqa: E402

from selector_browser import browser, served, wait_ready, wait_updates  # noqa: E402

RS = HERE.parents[1] / "shared" / "data" / "rtstruct" / "dicompyler-breast-rtss.dcm"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--choices", type=int, default=20)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--screenshot", metavar="FILE", help="also write a screenshot of the page after a choice")
    ap.add_argument("--structure", default="Lt Lung")
    args = ap.parse_args()
    if not RS.exists():
        print(f"shared data not found at {RS}", file=sys.stderr)
        return 2
    t = time.perf_counter()
    stack = toposlice.load(RS, structure=args.structure)
    session = SelectorSession(stack, save_path=pathlib.Path("/tmp") / "selector-bench.topology.json")
    start_s = time.perf_counter() - t
    loads, updates, lists, answers = [], [], [], []
    with served(session) as url, browser() as b:
        for run in range(args.runs):
            page = b.new_page(viewport={"width": 1500, "height": 900})
            t = time.perf_counter()
            page.goto(url)
            wait_ready(page)
            loads.append(1000 * (time.perf_counter() - t))
            if run < args.runs - 1:
                page.close()
        # the candidate list of every interspace
        n_its = page.locator("[data-testid=interspace]").count()
        for i in range(n_its):
            k = page.evaluate("() => window.__toposlice.candidatesMs.length")
            page.locator("[data-testid=interspace]").nth(i).click()
            page.wait_for_function("(k) => window.__toposlice.candidatesMs.length > k", arg=k)
        lists = page.evaluate("() => window.__toposlice.candidatesMs")[-n_its:]
        # choices on the ambiguous interspaces
        amb = [int(x) for x in page.eval_on_selector_all("[data-testid=interspace].ambiguous",
                                                         "els => els.map(e => e.dataset.index)")]
        amb = [i for i in amb if int(session.overview()["interspaces"][i]["count"] or 0) > 1] or [0]
        done = page.evaluate("() => window.__toposlice.updates.length")
        for c in range(args.choices):
            i = amb[(c // 2) % len(amb)]
            k = page.evaluate("() => window.__toposlice.candidatesMs.length")
            page.locator("[data-testid=interspace]").nth(i).click()
            page.wait_for_function("(k) => window.__toposlice.candidatesMs.length > k", arg=k)
            cands = page.locator("[data-testid=candidate]")
            target = next((j for j in range(cands.count()) if "chosen" not in (cands.nth(j).get_attribute("class") or "")), None)
            if target is None:
                continue
            cands.nth(target).click()
            done += 1
            wait_updates(page, done)
            bd = page.evaluate("() => window.__toposlice.breakdown")
            answers.append(bd["answer"])
        updates = page.evaluate("() => window.__toposlice.updates")[-len(answers):]
        if args.screenshot:
            page.screenshot(path=args.screenshot)
    out = {
        "structure": args.structure, "interspaces": n_its, "session_start_s": round(start_s, 2),
        "page_load_to_first_frame_ms": {"best": round(min(loads), 1), "all": [round(x, 1) for x in loads]},
        "choice_to_updated_3d_ms": {"median": round(statistics.median(updates), 1), "max": round(max(updates), 1),
                                    "n": len(updates),
                                    "of_which_api_answer_median": round(statistics.median(answers), 1)},
        "candidate_list_ms": {"median": round(statistics.median(lists), 1), "max": round(max(lists), 1), "n": len(lists)},
        "command": "python benchmarks/selector.py " + " ".join(sys.argv[1:]),
    }
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"selector on {args.structure} ({n_its} interspaces), headless Chromium (SwiftShader WebGL)")
    print(f"  session start (load + automatic surface + rankings): {start_s:.2f} s")
    print(f"  page load to first 3D frame: best {min(loads):.0f} ms of {[round(x) for x in loads]}  (target <= 3000)")
    print(f"  choice to updated 3D surface: median {statistics.median(updates):.0f} ms, max {max(updates):.0f} ms, "
          f"n={len(updates)} (API answer median {statistics.median(answers):.0f} ms)  (target median <= 500)")
    print(f"  candidate list: median {statistics.median(lists):.0f} ms, max {max(lists):.0f} ms over {len(lists)} "
          f"interspaces  (target <= 200)")
    print(f"command: {out['command']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
