"""Accuracy of the topology choice on meshes with known ground truth (issue 4, SPEC §8).

Cuts each mesh of ../shared/data/meshes (the level-set volume through marching cubes at 0) by
10, 15, 20 and 30 parallel planes along each of the three axes, computes the true components
of every interspace, and prints for each objective: interspaces in the model (and outside),
top-1 and top-5 hit rates with the number of singular points given (as the paper) and chosen
automatically. A hit: the candidate's components equal the true ones.

    .venv/bin/python benchmarks/topology_accuracy.py [--planes 10,15,20,30] [--json]
    .venv/bin/python benchmarks/topology_accuracy.py --cross-validate [--json]

``--cross-validate`` (issue 13): leave one mesh out. For each mesh in turn (the aorta's surface
and level set count as one), the objective's weights, the whole-stack prices and the
confidence's calibration are fitted on the other meshes only (see ``topology_cv.py``), and
the held-out mesh is scored, cut along x, y and z by 10, 12, 15, 20, 25 and 30 planes: top-1
and top-5 with the number of singular points chosen automatically (the exact ranking with the
fitted weights), the whole-stack (components, genus) against the truth, and the confidence's
reliability. Last, everything is fitted on all meshes: the values to ship.

Each held-out interspace is also scored *in context*: its 20 best candidates ordered by the
least priced whole-stack cost through them (the programme's max-marginals with the fold's
prices), whose first is the automatic choice's candidate; that ranking's confidence has its own
calibration (fitted on the training cuts' pools). ``--in-context`` then fits, fold by fold, the
weights for that ranking on the training meshes' pools (``topology_cv.fit_in_context``; the
join weight stays), under the prices fitted before it, then the prices again for them by a
coordinate search from those (``topology_cv.refit_prices``; the full grid again would take
about 20 minutes a fold).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np

from toposlice.errors import ToposliceError
from toposlice.evaluation import slice_mesh

MESHES = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data" / "meshes"
OBJECTIVES = ("overlap", "paper")


def load_meshes():
    import trimesh

    out = {}
    for p in sorted(MESHES.glob("*")):
        if p.suffix in (".off", ".stl", ".obj", ".ply"):
            m = trimesh.load(p, force="mesh")
            out[p.name] = (np.asarray(m.vertices), np.asarray(m.faces))
        elif p.suffix == ".mha":
            import SimpleITK as sitk
            from skimage import measure

            img = sitk.ReadImage(str(p))
            a = np.transpose(sitk.GetArrayFromImage(img), (2, 1, 0)).astype(np.float64)
            v, f, _, _ = measure.marching_cubes(a, 0.0, spacing=img.GetSpacing())
            out[p.name] = (v + np.asarray(img.GetOrigin()), f[:, ::-1])
    if not out:
        raise SystemExit(f"no meshes in {MESHES} (the shared data must sit beside the repository, as ../shared)")
    return out


def evaluate(meshes, plane_counts):
    rows = {o: dict(in_model=0, out=0, given1=0, given5=0, auto1=0, auto5=0) for o in OBJECTIVES}
    skipped = []
    for name, (v, f) in meshes.items():
        for axis in range(3):
            for n in plane_counts:
                ms = slice_mesh(v, f, axis=axis, planes=n)
                try:
                    st = ms.stack()
                except ToposliceError as e:
                    skipped.append(f"{name} axis {axis} {n} planes: {e}")
                    continue
                for t, it in zip(ms.truths, st.interspaces):
                    for o in OBJECTIVES:
                        if not t.in_model:
                            rows[o]["out"] += 1
                            continue
                        rows[o]["in_model"] += 1
                        truth = t.components
                        for mode, s in (("given", t.singularities), ("auto", None)):
                            r = it.ranked(5, singularities=s, objective=o)
                            hits = [frozenset(c.components) == truth for c in r]
                            rows[o][mode + "1"] += bool(hits and hits[0])
                            rows[o][mode + "5"] += any(hits)
    return rows, skipped


#: Where each fold's search starts: every weight 1 (nothing learnt from any mesh).
START_WEIGHTS = {"singular_point": 1.0, "overlap": 1.0, "cover": 1.0, "buried": 1.0, "join": 1.0, "vanish": 1.0,
                 "distance": 1.0, "cover_radius": 1.0, "cover_reach": 0.0, "continuation": 1.0, "drift": 1.0,
                 "area_change": 1.0}
#: The weights shipped before the cross-validation (session 2, tuned on 3holes, fertility and the
#: aorta; no continuation, drift or area change term), scored beside the fitted ones for
#: comparison. With ``--fixed-weights`` each fold keeps them and fits the continuation, drift and
#: area change weights alone.
PREVIOUS_WEIGHTS = {"singular_point": 0.6, "overlap": 0.0, "cover": 1.0, "buried": 3.0, "join": 0.2, "vanish": 0.5,
                    "distance": 0.5, "cover_radius": 1.0, "cover_reach": 0.0, "continuation": 0.0, "drift": 0.0,
                    "area_change": 0.0}
BINS = (0.0, 0.5, 0.7, 0.8, 0.9, 0.95, 0.99, 1.0000001)


def shipped_choice(cut, weights: dict, prices: dict) -> tuple:
    """(top-1 hits, top-5 hits, (components, genus)) of a cut's interspaces in the model under
    what ``reconstruct(topology="auto")`` and ``enumerate`` run: ``best_priced`` with these
    weights and prices (its lists grown until its choice is proved), ranked in context over
    those lists. Where the ranking in context is not made (past its time), the choice counts
    for top-1 and top-5."""
    import toposlice.topology.stack_topology as stt

    saved = stt.PIECE_MIN_RADIUS
    stt.PIECE_MIN_RADIUS = prices["piece_radius"]  # (read when best_priced prices the pieces)
    try:
        chosen = stt.best_priced(cut.stack, prices={k: prices[k] for k in stt.PRICES}, weights=weights,
                                 in_context=True)
    finally:
        stt.PIECE_MIN_RADIUS = saved
    h1 = h5 = 0
    for x in cut.items:
        if x is None:
            continue
        if chosen.in_context is not None:
            top = [frozenset(c.components) for c in chosen.in_context[x.index].candidates[:5]]
        else:
            top = [frozenset(chosen.topology.choices[x.index].components)]
        h1 += bool(top) and top[0] == x.truth
        h5 += x.truth in top
    return h1, h5, (chosen.topology.components, chosen.topology.genus)


def cross_validate(meshes, planes, log, fixed_weights=None, in_context=False, fixed_prices=None):
    import topology_cv as cv
    from toposlice.topology.stack_topology import _priced_dp, end_regions, piece_levels, surface_summary

    t0 = time.perf_counter()
    cuts = cv.collect(meshes, planes)
    log(f"collected {len(cuts)} cuts, {sum(1 for c in cuts for x in c.items if x)} interspaces in the model "
        f"in {time.perf_counter() - t0:.0f} s")
    groups = sorted({c.mesh for c in cuts})
    per, calib_rows, stack_calib = {}, [], []

    def fit(train_cuts_idx):
        items = [x for ci in train_cuts_idx for x in cuts[ci].items if x is not None]
        w = cv.fit_continuation(items, fixed_weights) if fixed_weights is not None else cv.fit_weights(items, START_WEIGHTS)
        if fixed_prices is not None:  # the prices given, not fitted (the weights and calibrations are)
            prices = dict(fixed_prices)
        else:
            radius, prices = cv.fit_pieces_and_prices(cuts, train_cuts_idx, lambda ci: cv.pool_rankings(cuts[ci].items, w),
                                                      tag=tuple(sorted(w.items())))
            prices = dict(prices, piece_radius=radius)
        if in_context and fixed_prices is None:  # then the weights for the ranking in context, under those prices, and the prices again
            w = cv.fit_in_context(cuts, train_cuts_idx, w, prices, log=log)
            prices = cv.refit_prices(cuts, train_cuts_idx, lambda ci: cv.pool_rankings(cuts[ci].items, w), prices,
                                     tag=tuple(sorted(w.items())))
        ranks, margins = [], []
        for x, lst in zip(items, cv.pool_rankings(items, w, k=2)):
            ranks.append(frozenset(lst[0][1]) == x.truth)
            margins.append(lst[1][0] - lst[0][0] if len(lst) > 1 else 50.0)
        beta = cv.fit_logistic(cv.calibration_features(np.array(margins)), np.array(ranks, dtype=float))
        # the confidence of the ranking in context: its margins on the training cuts whose
        # interspaces all have pools
        s_hits, s_margins = [], []
        for ci in train_cuts_idx:
            if cuts[ci].truth_cg is not None:
                for h1, _, m in cv.stack_scores(cuts[ci], cv.pool_rankings(cuts[ci].items, w), prices):
                    s_hits.append(h1)
                    s_margins.append(min(m, 50.0))
        beta_s = cv.fit_logistic(cv.calibration_features(np.array(s_margins)), np.array(s_hits, dtype=float))
        return w, prices, beta, beta_s

    for g in groups:
        train = [ci for ci, c in enumerate(cuts) if c.mesh != g]
        test = [ci for ci, c in enumerate(cuts) if c.mesh == g]
        t1 = time.perf_counter()
        w, prices, beta, beta_s = fit(train)
        row = dict(n=0, top1=0, top5=0, cuts=0, whole=0, local=0, top1_default=0, top5_default=0,
                   stack_top1=0, stack_top5=0, shipped_top1=0, shipped_top5=0, shipped_whole=0, shipped_cuts=0,
                   weights=w, prices=prices, calibration=beta.tolist(), stack_calibration=beta_s.tolist())
        for ci in test:
            cut = cuts[ci]
            items = [x for x in cut.items if x is not None]
            scored = cv.exact_scores(items, w)
            dflt = cv.exact_scores(items, PREVIOUS_WEIGHTS)
            for (h1, h5, m, _), (d1, d5, _, _) in zip(scored, dflt):
                row["n"] += 1
                row["top1"] += h1
                row["top5"] += h5
                row["top1_default"] += d1
                row["top5_default"] += d5
                p = float(cv.probability([m], beta)[0])
                calib_rows.append((p, h1, m))
            st = cut.stack
            lists = [[(c.cost, c.components) for c in it.ranked(20, weights=w).candidates] for it in st.interspaces]
            for h1, h5, m in cv.stack_scores(cut, lists, prices):
                row["stack_top1"] += h1
                row["stack_top5"] += h5
                stack_calib.append((float(cv.probability([min(m, 50.0)], beta_s)[0]), h1, m))
            # the product's own choice: best_priced with the fold's weights and prices, its lists
            # grown until the choice is proved, ranked in context over them
            h1, h5, cg = shipped_choice(cut, w, prices)
            row["shipped_top1"] += h1
            row["shipped_top5"] += h5
            if cut.truth_cg is not None:
                row["shipped_cuts"] += 1
                row["shipped_whole"] += cg == cut.truth_cg
            if cut.truth_cg is not None:
                sizes = [len(s) for s in st.slices]
                _, idx, _ = _priced_dp(sizes, lists, prices, end_regions(st), piece_levels(st, prices["piece_radius"]))
                k, _, gg = surface_summary(sizes, [lists[i][j][1] for i, j in enumerate(idx)], end_regions(st))
                kl, _, gl = surface_summary(sizes, [lst[0][1] for lst in lists], end_regions(st))
                row["cuts"] += 1
                row["whole"] += (k, gg) == cut.truth_cg
                row["local"] += (kl, gl) == cut.truth_cg
        per[g] = row
        log(f"held out {g}: {row['n']} interspaces, top-1 {100 * row['top1'] / max(row['n'], 1):.1f}% "
            f"(previous weights {100 * row['top1_default'] / max(row['n'], 1):.1f}%), top-5 {100 * row['top5'] / max(row['n'], 1):.1f}%, "
            f"in context top-1 {100 * row['stack_top1'] / max(row['n'], 1):.1f}% top-5 {100 * row['stack_top5'] / max(row['n'], 1):.1f}%, "
            f"whole stack {row['whole']}/{row['cuts']} (local {row['local']}/{row['cuts']}), "
            f"as shipped: top-1 {row['shipped_top1']}, top-5 {row['shipped_top5']}, whole {row['shipped_whole']}/{row['shipped_cuts']}, "
            f"continuation weight {w['continuation']}, drift weight {w.get('drift')}, area change weight {w.get('area_change')}, prices {prices}, {time.perf_counter() - t1:.0f} s")
    w_all, prices_all, beta_all, beta_s_all = fit(list(range(len(cuts))))

    def reliability(rows):
        table = []
        ps = np.array([r[0] for r in rows])
        hs = np.array([r[1] for r in rows], dtype=float)
        for lo, hi in zip(BINS[:-1], BINS[1:]):
            sel = (ps >= lo) & (ps < hi)
            table.append(dict(lo=lo, hi=min(hi, 1.0), n=int(sel.sum()), mean_p=float(ps[sel].mean()) if sel.any() else None,
                              top1=float(hs[sel].mean()) if sel.any() else None))
        hi_sel = ps >= 0.9
        return table, dict(n=int(hi_sel.sum()), top1=float(hs[hi_sel].mean()) if hi_sel.any() else None,
                           share=float(hi_sel.mean()))

    table, confident = reliability(calib_rows)
    s_table, s_confident = reliability(stack_calib)
    return dict(per_mesh=per, reliability=table, confident=confident, stack_reliability=s_table,
                stack_confident=s_confident,
                shipped=dict(weights=w_all, prices=prices_all, calibration=beta_all.tolist(),
                             stack_calibration=beta_s_all.tolist()),
                fixed_weights=fixed_weights is not None, in_context=in_context, fixed_prices=fixed_prices,
                seconds=time.perf_counter() - t0)


def print_cv(out):
    per = out["per_mesh"]
    tot = {k: sum(r[k] for r in per.values()) for k in ("n", "top1", "top5", "cuts", "whole", "local",
                                                         "top1_default", "top5_default", "stack_top1", "stack_top5",
                                                         "shipped_top1", "shipped_top5", "shipped_whole", "shipped_cuts")}
    print("leave-one-mesh-out cross-validation (fitted on the other meshes, scored on the held-out one)")
    print(f"{'held out':10s} {'interspaces':>11s} {'top-1':>7s} {'top-5':>7s} {'top-1 prev':>10s} {'in context 1':>12s} {'5':>6s} "
          f"{'whole (C,G)':>12s} {'local (C,G)':>12s}  prices")
    for g, r in list(per.items()) + [("overall", tot)]:
        n = max(r["n"], 1)
        c = max(r["cuts"], 1)
        pr = r.get("prices", "")
        print(f"{g:10s} {r['n']:11d} {100 * r['top1'] / n:6.1f}% {100 * r['top5'] / n:6.1f}% {100 * r['top1_default'] / n:9.1f}% "
              f"{100 * r['stack_top1'] / n:11.1f}% {100 * r['stack_top5'] / n:5.1f}% "
              f"{100 * r['whole'] / c:5.1f}% ({r['whole']}/{r['cuts']}) {100 * r['local'] / c:5.1f}% ({r['local']}/{r['cuts']})  {pr}")
    print("as shipped (best_priced, its lists grown until the choice is proved): held out, top-1 / top-5 in context, whole stack")
    for g, r in list(per.items()) + [("overall", tot)]:
        n = max(r["n"], 1)
        print(f"{g:10s} {r['shipped_top1']:5d} ({100 * r['shipped_top1'] / n:.2f}%) {r['shipped_top5']:5d} "
              f"({100 * r['shipped_top5'] / n:.2f}%)  {r['shipped_whole']}/{r['shipped_cuts']}")
    print("reliability of the confidence (held out): bin, interspaces, mean confidence, top-1 right")
    for b in out["reliability"]:
        if b["n"]:
            print(f"  [{b['lo']:.2f}, {b['hi']:.2f}) {b['n']:6d}  {b['mean_p']:.3f}  {b['top1']:.3f}")
    cf = out["confident"]
    print(f"confidence >= 0.9: {cf['n']} interspaces ({100 * cf['share']:.1f}%), top-1 right {100 * (cf['top1'] or 0):.2f}%")
    print("reliability of the confidence in context (held out): bin, interspaces, mean confidence, top-1 in context right")
    for b in out["stack_reliability"]:
        if b["n"]:
            print(f"  [{b['lo']:.2f}, {b['hi']:.2f}) {b['n']:6d}  {b['mean_p']:.3f}  {b['top1']:.3f}")
    cf = out["stack_confident"]
    print(f"confidence in context >= 0.9: {cf['n']} interspaces ({100 * cf['share']:.1f}%), top-1 in context right "
          f"{100 * (cf['top1'] or 0):.2f}%")
    print(f"fitted on all meshes (to ship): {out['shipped']}")
    print(f"{out['seconds']:.0f} s; command: python benchmarks/topology_accuracy.py --cross-validate"
          + (" --fixed-weights" if out.get("fixed_weights") else "") + (" --in-context" if out.get("in_context") else "")
          + (" --prices shipped" if out.get("fixed_prices") else ""))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planes", default="10,15,20,30")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--cross-validate", action="store_true", dest="cv")
    ap.add_argument("--fixed-weights", action="store_true",
                    help="with --cross-validate: keep the previous weights (fit only the continuation and drift weights, the "
                         "prices and the calibration)")
    ap.add_argument("--in-context", action="store_true", dest="in_context",
                    help="with --cross-validate: then fit the weights for the ranking in context (the whole-stack "
                         "choice), on the training meshes' pools")
    ap.add_argument("--prices", choices=["fit", "shipped"], default="fit",
                    help="with --cross-validate: fit the prices in each fold (fit), or keep the shipped ones "
                         "(stack_topology.PRICES and PIECE_MIN_RADIUS: the prices the real structure sets were "
                         "checked with), fitting the rest")
    args = ap.parse_args()
    if args.cv:
        import sys

        sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
        import topology_cv as cv

        fixed_prices = None
        if args.prices == "shipped":
            from toposlice.topology.stack_topology import PIECE_MIN_RADIUS, PRICES

            fixed_prices = dict(PRICES, piece_radius=PIECE_MIN_RADIUS)
        out = cross_validate(load_meshes(), cv.PLANES, log=(lambda m: None) if args.json else print,
                             fixed_weights=PREVIOUS_WEIGHTS if args.fixed_weights else None, in_context=args.in_context,
                             fixed_prices=fixed_prices)
        if args.json:
            print(json.dumps(out, default=str))
        else:
            print_cv(out)
        return
    counts = [int(x) for x in args.planes.split(",")]
    t0 = time.perf_counter()
    meshes = load_meshes()
    rows, skipped = evaluate(meshes, counts)
    dt = time.perf_counter() - t0
    if args.json:
        print(json.dumps({"rows": rows, "skipped": skipped, "seconds": dt}))
        return
    print(f"meshes: {', '.join(meshes)}; planes {counts} along x, y, z; {dt:.1f} s")
    print(f"{'objective':10s} {'in model':>8s} {'outside':>8s} {'top-1 s given':>14s} {'top-5 s given':>14s} {'top-1 auto':>11s} {'top-5 auto':>11s}")
    for o, r in rows.items():
        n = max(r["in_model"], 1)
        print(f"{o:10s} {r['in_model']:8d} {r['out']:8d} {100 * r['given1'] / n:13.1f}% {100 * r['given5'] / n:13.1f}% "
              f"{100 * r['auto1'] / n:10.1f}% {100 * r['auto5'] / n:10.1f}%")
    if skipped:
        print(f"{len(skipped)} configurations skipped (invalid sections):")
        for s in skipped[:10]:
            print("  " + s)
    print("command: python benchmarks/topology_accuracy.py" + (f" --planes {args.planes}" if args.planes != "10,15,20,30" else ""))


if __name__ == "__main__":
    main()
