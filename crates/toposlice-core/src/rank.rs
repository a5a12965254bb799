//! Ranking candidates by a geometric objective, and the exact k best by branch and bound.
//!
//! A candidate is a set of *parts* covering every contour of both slices: a matched part
//! `(A, B)` joins lower block `A` with upper block `B`; a vanishing contour is a part alone.
//! Every objective here is a sum over parts, which is what makes exact search possible.
//!
//! The search assigns the first unassigned contour (lower slice first, parents before
//! children) to a part, trying the cheapest options first; a branch is cut when its cost so far
//! plus an admissible bound on the rest (a min-cost assignment of the remaining contours in
//! which each is paired one-to-one, or pays a lower bound of its share of any larger part) is
//! above the k-th best complete candidate found. Nested slices are checked for validity (the
//! folds of SPEC §4 and the tree isomorphism) when a candidate is complete.

use std::cmp::Ordering;

use crate::error::{CoreError, Result};
use crate::geometry::{boundary_distance, centroid, intersection_area, signed_area, Pt, Tolerance};
use crate::tree::ContourTree;

/// Which objective to use (see the Python docstrings for the formulas).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObjectiveKind {
    /// The paper's: fewer singular points first, then shorter distances between the contours a
    /// candidate connects (centroids of matched blocks, gaps bridged by joins), in slice spacings.
    Paper,
    /// Overlap of the projected regions of matched blocks (1 − IoU), the gap each join must
    /// bridge, and the implausibility of a contour vanishing given its size and the spacing.
    Overlap,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Objective {
    pub kind: ObjectiveKind,
    /// Cost of each singular point.
    pub w_sing: f64,
    /// Weight of (1 − IoU) of a matched part (Overlap).
    pub w_overlap: f64,
    /// Weight of the join gaps (the minimum spanning tree of each block's boundary gaps), in slice
    /// spacings.
    pub w_join: f64,
    /// Weight of a vanishing contour's r / h, r its equivalent radius (Overlap).
    pub w_vanish: f64,
    /// Weight of the distance between matched blocks: between their centroids (Paper), or the
    /// gap between their projected regions, 0 where they overlap (Overlap); in slice spacings.
    pub w_dist: f64,
    /// Weight of Σ over the part's contours of the fraction of each not covered by the other
    /// side's block (Overlap): small contours count as much as large ones.
    pub w_cover: f64,
    /// With κ > 0, a contour's uncovered fraction counts times min(1, r / (κ h)), r its
    /// equivalent radius: a contour small against the spacing may shift sideways (Overlap).
    pub cover_radius: f64,
    /// With ρ > 0, a point of a contour counts as covered by the other side's block when it lies
    /// within ρ h of the block's region, not only inside it: a surface between two slices may
    /// lean, and a thin limb cut at a coarse spacing moves sideways by more than its width
    /// (Overlap; the fraction is measured on samples, see [`crate::reach`], made for the first
    /// reach the features are used with, [`Features::reach_cover`]).
    pub cover_reach: f64,
    /// Weight of a vanishing contour's *buried* fraction: how much of its interior the other
    /// slice covers with the same kind of region (material over a vanishing outer contour,
    /// void over a vanishing hole), so that its cap would run into the other slice's region.
    pub w_buried: f64,
    /// Weight of a vanishing contour's *continuation* ([`Features::continuation`]): how well
    /// the contour, carried on as it moves from the slice beyond, lands on a contour of the
    /// other slice of the interspace (Overlap), times min(1, r / (κ h)) as the cover term (a
    /// speck small against the spacing may end within the interspace).
    pub w_cont: f64,
    /// Weight of a matched contour's *drift* ([`Features::drift`]): how far from its partner
    /// block the contour lands, carried on as it moves from the slice beyond (Overlap), times
    /// min(1, r / (κ h)) as the cover term. A limb that goes straight on is not matched with a
    /// branch beside it.
    pub w_drift: f64,
    /// Weight of a matched part's *area change* ([`Model::area_change`]): |ln(A / B)| of its
    /// blocks' areas, times min(1, r / (κ h)) with r the equivalent radius of the smaller block
    /// (Overlap). A cross-section large against the spacing keeps its area from one slice to
    /// the next, so the contours a part joins should add up to what they join.
    pub w_area: f64,
}

/// The default weight of a vanishing contour's continuation (see [`Objective::w_cont`]), fitted
/// by `benchmarks/topology_accuracy.py --cross-validate --fixed-weights` on every shared mesh.
pub const CONTINUATION_WEIGHT: f64 = 1.5;
/// The default weight of a matched contour's drift (see [`Objective::w_drift`]), fitted by
/// `benchmarks/topology_accuracy.py --cross-validate --fixed-weights` on every shared mesh.
pub const DRIFT_WEIGHT: f64 = 0.75;
/// The default weight of a matched part's area change (see [`Objective::w_area`]), fitted by
/// `benchmarks/topology_accuracy.py --cross-validate --fixed-weights` on every shared mesh.
/// (It slows the exact search on contours of mixed sizes: pairs cost more, and its bound
/// charges parts of three or more no area change; see benchmarks/RESULTS.md.)
pub const AREA_CHANGE_WEIGHT: f64 = 0.75;
/// The default reach of the cover term, in slice spacings (see [`Objective::cover_reach`]):
/// fitted with the cover weight (1.5) by `benchmarks/topology_accuracy.py --cross-validate
/// --fixed-weights` on every shared mesh, from reaches of at most one spacing (at 1.5 and 2 the
/// real lungs come apart; see benchmarks/RESULTS.md).
pub const COVER_REACH: f64 = 1.0;

/// The objectives by name, as the Python API and the CLI offer them.
pub const OBJECTIVES: [&str; 2] = ["overlap", "paper"];
/// The weights an objective takes by name ([`Objective::by_name`]).
pub const WEIGHTS: [&str; 12] = ["singular_point", "overlap", "cover", "cover_radius", "cover_reach", "buried", "join", "vanish", "distance",
                                 "continuation", "drift", "area_change"];

fn quoted(names: &[&str]) -> String {
    names.iter().map(|n| format!("'{n}'")).collect::<Vec<_>>().join(", ")
}

impl Objective {
    /// The objective `name` (one of [`OBJECTIVES`]) with `weights` overriding its defaults
    /// (names from [`WEIGHTS`], each finite and ≥ 0).
    pub fn by_name(name: &str, weights: &[(String, f64)]) -> Result<Self> {
        let mut o = match name {
            "overlap" => Objective::overlap(),
            "paper" => Objective::paper(),
            other => return Err(CoreError::OutOfRange(format!("unknown objective {other:?}; allowed: {}", quoted(&OBJECTIVES)))),
        };
        for (k, v) in weights {
            let v = *v;
            if !(v.is_finite() && v >= 0.0) {
                return Err(CoreError::OutOfRange(format!("weight {k} must be a finite number >= 0, got {v}")));
            }
            let slot = match k.as_str() {
                "singular_point" => &mut o.w_sing,
                "overlap" => &mut o.w_overlap,
                "join" => &mut o.w_join,
                "vanish" => &mut o.w_vanish,
                "distance" => &mut o.w_dist,
                "cover" => &mut o.w_cover,
                "cover_radius" => &mut o.cover_radius,
                "cover_reach" => &mut o.cover_reach,
                "buried" => &mut o.w_buried,
                "continuation" => &mut o.w_cont,
                "drift" => &mut o.w_drift,
                "area_change" => &mut o.w_area,
                other => return Err(CoreError::OutOfRange(format!("unknown weight {other:?}; allowed: {}", quoted(&WEIGHTS)))),
            };
            *slot = v;
        }
        Ok(o)
    }

    pub fn paper() -> Self {
        Objective { kind: ObjectiveKind::Paper, w_sing: 1000.0, w_overlap: 0.0, w_join: 1.0, w_vanish: 0.0, w_dist: 1.0, w_cover: 0.0, cover_radius: 0.0, cover_reach: 0.0, w_buried: 0.0, w_cont: 0.0, w_drift: 0.0, w_area: 0.0 }
    }
    pub fn overlap() -> Self {
        // session 2's weights (those the cross-validation fits make the exact search several
        // times slower: joins nearly free weaken its bound, see benchmarks/RESULTS.md), and the
        // continuation's, the drift's and the area change's (issue 13 item 3), then the cover's
        // weight and reach, fitted with them fixed on every shared mesh
        Objective { kind: ObjectiveKind::Overlap, w_sing: 0.6, w_overlap: 0.0, w_join: 0.2, w_vanish: 0.5, w_dist: 0.5, w_cover: 1.5, cover_radius: 1.0, cover_reach: COVER_REACH, w_buried: 3.0,
                    w_cont: CONTINUATION_WEIGHT, w_drift: DRIFT_WEIGHT, w_area: AREA_CHANGE_WEIGHT }
    }
}

/// The geometric quantities of an interspace that the objectives use.
#[derive(Debug, Clone)]
pub struct Features {
    pub m: usize,
    pub n: usize,
    /// Slice spacing (> 0).
    pub h: f64,
    pub area: [Vec<f64>; 2],
    pub depth: [Vec<usize>; 2],
    pub centroid: [Vec<Pt>; 2],
    /// overlap[i * n + j]: area of (interior of lower i) ∩ (interior of upper j)
    pub overlap: Vec<f64>,
    /// gap[s][i * len + k]: distance between the boundaries of contours i and k of side s
    pub gap: [Vec<f64>; 2],
    /// cross[i * n + j]: distance between lower i and upper j projected on one plane (0 when
    /// their regions overlap)
    pub cross: Vec<f64>,
    /// continuation[s][x] in [0, 1]: how well contour x of side s, carried on across the
    /// interspace as it moves from the slice beyond, lands on a contour of the other side
    /// ([`continuation_scores`]); all 0 unless given ([`Features::with_continuation`]).
    pub continuation: [Vec<f64>; 2],
    /// drift[0][i * n + j] in [0, 1]: how far from upper contour j's region lower contour i
    /// lands, carried on across the interspace as it moves from the slice below
    /// (1 − exp(−d / r), see [`continuation`]); drift[1][j * m + i] alike for upper contour j
    /// toward lower contour i. 0 where the contour has no slice or contour beyond to move
    /// from, or the two differ in depth parity; all 0 unless given ([`Features::with_drift`]).
    pub drift: [Vec<f64>; 2],
    /// drift_least[s][x]: the least drift of contour x of side s toward a contour of the other
    /// side of its depth parity (0 without one): what x pays in any part ([`Model::drift`]).
    pub drift_least: [Vec<f64>; 2],
    /// The contours of the two sides (for the coverage within a reach, made when first asked
    /// for: [`Features::reach_cover`]).
    contours: std::sync::Arc<[Vec<Vec<Pt>>; 2]>,
    /// The coverage within a reach ([`Objective::cover_reach`]), once made.
    reach: std::sync::OnceLock<crate::reach::ReachCover>,
}

impl Features {
    pub fn new(lower: &[Vec<Pt>], lt: &ContourTree, upper: &[Vec<Pt>], ut: &ContourTree, h: f64) -> Result<Self> {
        if !(h.is_finite() && h > 0.0) {
            return Err(CoreError::OutOfRange(format!("the slice spacing must be positive, got {h}")));
        }
        if lower.len() != lt.len() || upper.len() != ut.len() {
            return Err(CoreError::OutOfRange("contours and trees differ in length".into()));
        }
        let all: Vec<&[Pt]> = lower.iter().chain(upper.iter()).map(|c| c.as_slice()).collect();
        let tol = Tolerance::for_contours(&all);
        let (m, n) = (lower.len(), upper.len());
        let mut overlap = vec![0.0; m * n];
        let mut cross = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                let o = intersection_area(&lower[i], &upper[j], tol);
                overlap[i * n + j] = o;
                if o <= 0.0 {
                    cross[i * n + j] = boundary_distance(&lower[i], &upper[j]);
                }
            }
        }
        let gaps = |cs: &[Vec<Pt>]| {
            let k = cs.len();
            let mut g = vec![0.0; k * k];
            for a in 0..k {
                for b in a + 1..k {
                    let d = boundary_distance(&cs[a], &cs[b]);
                    g[a * k + b] = d;
                    g[b * k + a] = d;
                }
            }
            g
        };
        Ok(Features {
            m,
            n,
            h,
            area: [lower.iter().map(|c| signed_area(c).abs()).collect(), upper.iter().map(|c| signed_area(c).abs()).collect()],
            depth: [(0..m).map(|j| lt.depth(j)).collect(), (0..n).map(|j| ut.depth(j)).collect()],
            centroid: [lower.iter().map(|c| centroid(c)).collect(), upper.iter().map(|c| centroid(c)).collect()],
            overlap,
            gap: [gaps(lower), gaps(upper)],
            cross,
            continuation: [vec![0.0; m], vec![0.0; n]],
            drift: [vec![0.0; m * n], vec![0.0; n * m]],
            drift_least: [vec![0.0; m], vec![0.0; n]],
            contours: std::sync::Arc::new([lower.to_vec(), upper.to_vec()]),
            reach: std::sync::OnceLock::new(),
        })
    }

    /// The same features with the coverage of every contour within `reach` slice spacings of
    /// the other side's contours made now (`reach` finite and >= 0; nothing is made at 0), for
    /// an objective of that [`Objective::cover_reach`]; without it, the first part costed
    /// makes it ([`Features::reach_cover`]).
    pub fn with_cover_reach(self, reach: f64) -> Result<Self> {
        if !(reach.is_finite() && reach >= 0.0) {
            return Err(CoreError::OutOfRange(format!("cover_reach must be a finite number >= 0, got {reach}")));
        }
        if reach > 0.0 {
            self.reach_cover(reach);
        }
        Ok(self)
    }

    /// The coverage within `reach` (> 0) slice spacings, made at the first call; a later call
    /// with another reach gets the first one's (see [`Model`]'s use of it).
    pub fn reach_cover(&self, reach: f64) -> &crate::reach::ReachCover {
        self.reach.get_or_init(|| {
            crate::reach::ReachCover::new([&self.contours[0], &self.contours[1]], [&self.depth[0], &self.depth[1]], self.h, reach)
        })
    }

    /// The same features with the contours' continuation scores (one per contour of each side,
    /// each in [0, 1]; see [`continuation_scores`]).
    pub fn with_continuation(mut self, lower: Vec<f64>, upper: Vec<f64>) -> Result<Self> {
        if lower.len() != self.m || upper.len() != self.n {
            return Err(CoreError::OutOfRange(format!(
                "continuation scores: {} and {} given for {} and {} contours", lower.len(), upper.len(), self.m, self.n)));
        }
        if let Some(x) = lower.iter().chain(&upper).find(|x| !(**x >= 0.0 && **x <= 1.0)) {
            return Err(CoreError::OutOfRange(format!("continuation scores must lie in [0, 1], got {x}")));
        }
        self.continuation = [lower, upper];
        Ok(self)
    }

    /// The same features with the contours' drifts (`lower`: m × n row-major, `upper`: n × m,
    /// each in [0, 1]; see [`Features::drift`] and [`continuation`]).
    pub fn with_drift(mut self, lower: Vec<f64>, upper: Vec<f64>) -> Result<Self> {
        if lower.len() != self.m * self.n || upper.len() != self.n * self.m {
            return Err(CoreError::OutOfRange(format!(
                "drifts: {} and {} given for {} x {} contours", lower.len(), upper.len(), self.m, self.n)));
        }
        if let Some(x) = lower.iter().chain(&upper).find(|x| !(**x >= 0.0 && **x <= 1.0)) {
            return Err(CoreError::OutOfRange(format!("drifts must lie in [0, 1], got {x}")));
        }
        let (m, n) = (self.m, self.n);
        let least = |rows: &[f64], own: &[usize], other: &[usize], k: usize| -> Vec<f64> {
            (0..own.len()).map(|x| {
                let v = (0..k).filter(|&j| own[x] % 2 == other[j] % 2).map(|j| rows[x * k + j]).fold(f64::INFINITY, f64::min);
                if v.is_finite() { v } else { 0.0 }
            }).collect()
        };
        self.drift_least = [least(&lower, &self.depth[0], &self.depth[1], n), least(&upper, &self.depth[1], &self.depth[0], m)];
        self.drift = [lower, upper];
        Ok(self)
    }

    fn len(&self, side: usize) -> usize {
        if side == 0 { self.m } else { self.n }
    }
    fn gap(&self, side: usize, a: usize, b: usize) -> f64 {
        self.gap[side][a * self.len(side) + b]
    }
}

/// How near its nearest contour on the slice beyond must be (in the contour's equivalent
/// radius) for a contour to be read as continuing from it ([`continuation_scores`]).
pub const CONTINUES_WITHIN: f64 = 2.0;
/// Beyond how many equivalent radii from the other side a landing point scores 0 (its score
/// `exp(-d / r)` is then below 3e-9).
pub const LANDING_REACH: f64 = 20.0;

/// The continuation score of each contour of `mid`, one slice of an interspace, toward
/// `toward`, the interspace's other slice, given `beyond`, the slice on `mid`'s other side
/// (the depths give each contour's parity: outer contours and holes are scored apart); see
/// [`continuation`], which also gives the drifts.
pub fn continuation_scores(beyond: &[Vec<Pt>], beyond_depth: &[usize], mid: &[Vec<Pt>], mid_depth: &[usize],
                           toward: &[Vec<Pt>], toward_depth: &[usize]) -> Result<Vec<f64>> {
    Ok(continuation(beyond, beyond_depth, mid, mid_depth, toward, toward_depth)?.scores)
}

/// What [`continuation`] gives for the contours of one slice of an interspace.
#[derive(Debug, Clone, PartialEq)]
pub struct Continuation {
    /// One score per contour of `mid`, in [0, 1] ([`Features::continuation`]).
    pub scores: Vec<f64>,
    /// `mid.len() × toward.len()`, row-major, in [0, 1] ([`Features::drift`]).
    pub drift: Vec<f64>,
}

/// How each contour of `mid`, one slice of an interspace, would go on into `toward`, the
/// interspace's other slice, given `beyond`, the slice on `mid`'s other side (the depths give
/// each contour's parity: outer contours and holes are scored apart).
///
/// A contour x (equivalent radius r, area centroid c) is read as continuing from the contour y
/// of `beyond` of its parity nearest to it (their regions overlap, the largest overlap first,
/// or their boundaries are within `CONTINUES_WITHIN` r). Carried on at the same step, it would
/// reach the point p = 2 c − c_y on the plane of `toward`. With d_j the distance from p to the
/// region of contour j of `toward` of x's parity (0 inside it):
/// - its *score* is exp(−d / r), d the least d_j (and 0 beyond `LANDING_REACH` r). A high score
///   says that x goes on into `toward`: a surface that ends it in the interspace instead is less
///   plausible;
/// - its *drift* toward j is 1 − exp(−d_j / r): a surface that joins x with a block of `toward`
///   far from where x was heading (a limb that ends matched with a branch beside it) is less
///   plausible.
///
/// With no such y (the end of a stack, or a contour that starts here) the score and the drifts
/// are 0: there is no motion to carry on.
pub fn continuation(beyond: &[Vec<Pt>], beyond_depth: &[usize], mid: &[Vec<Pt>], mid_depth: &[usize],
                    toward: &[Vec<Pt>], toward_depth: &[usize]) -> Result<Continuation> {
    if beyond.len() != beyond_depth.len() || mid.len() != mid_depth.len() || toward.len() != toward_depth.len() {
        return Err(CoreError::OutOfRange("contours and depths differ in length".into()));
    }
    use crate::geometry::{box_distance, locate, nearest_on_polygon, BBox, Location};
    let all: Vec<&[Pt]> = beyond.iter().chain(mid).chain(toward).map(|c| c.as_slice()).collect();
    let tol = Tolerance::for_contours(&all);
    let boxes = |cs: &[Vec<Pt>]| cs.iter().map(|c| BBox::of(c)).collect::<Vec<_>>();
    let (bb, tb) = (boxes(beyond), boxes(toward));
    let nt = toward.len();
    let mut scores = Vec::with_capacity(mid.len());
    let mut drift = vec![0.0; mid.len() * nt];
    for (ix, (x, &dx)) in mid.iter().zip(mid_depth).enumerate() {
        let r = (signed_area(x).abs() / std::f64::consts::PI).sqrt();
        if !(r > 0.0) {
            scores.push(0.0);
            continue;
        }
        let bx = BBox::of(x);
        // the contour it continues from: (gap, -overlap) least
        let mut from: Option<(f64, f64, usize)> = None;
        for (k, y) in beyond.iter().enumerate() {
            if beyond_depth[k] % 2 != dx % 2 || box_distance(&bx, &bb[k]) > CONTINUES_WITHIN * r {
                continue;
            }
            let o = intersection_area(x, y, tol);
            let gap = if o > 0.0 { 0.0 } else { boundary_distance(x, y) };
            if gap <= CONTINUES_WITHIN * r && from.is_none_or(|(g, oo, _)| (gap, -o) < (g, -oo)) {
                from = Some((gap, o, k));
            }
        }
        let Some((_, _, k)) = from else {
            scores.push(0.0);
            continue;
        };
        let (c, cy) = (centroid(x), centroid(&beyond[k]));
        let p = [2.0 * c[0] - cy[0], 2.0 * c[1] - cy[1]];
        let pb = BBox { min: p, max: p };
        let reach = LANDING_REACH * r;
        let mut d = f64::INFINITY;
        for (j, z) in toward.iter().enumerate() {
            if toward_depth[j] % 2 != dx % 2 {
                continue;
            }
            // (beyond the reach the drift is 1 to within 2e-9)
            let dj = if box_distance(&pb, &tb[j]) >= reach {
                f64::INFINITY
            } else if locate(p, z, tol) != Location::Outside {
                0.0
            } else {
                nearest_on_polygon(&[p], z)[0].1
            };
            d = d.min(dj);
            drift[ix * nt + j] = if dj < reach { 1.0 - (-dj / r).exp() } else { 1.0 };
        }
        scores.push(if d < reach { (-d / r).exp() } else { 0.0 });
    }
    Ok(Continuation { scores, drift })
}

/// Cost model: the objective evaluated on parts.
#[derive(Clone, Copy)]
pub struct Model<'a> {
    pub f: &'a Features,
    pub obj: Objective,
}

impl Model<'_> {
    fn join_weight(&self, g: f64) -> f64 {
        g / self.f.h
    }

    /// Weight of the minimum spanning tree of a block's contours (its joins' gaps).
    fn mst(&self, side: usize, members: &[usize]) -> f64 {
        let k = members.len();
        if k < 2 {
            return 0.0;
        }
        // (on the stack for the usual sizes: this runs at every step of a part's growth)
        const STACK: usize = 32;
        let (mut in_tree_s, mut best_s) = ([false; STACK], [f64::INFINITY; STACK]);
        let (mut in_tree_h, mut best_h) = (Vec::new(), Vec::new());
        let (in_tree, best): (&mut [bool], &mut [f64]) = if k <= STACK {
            (&mut in_tree_s[..k], &mut best_s[..k])
        } else {
            in_tree_h.resize(k, false);
            best_h.resize(k, f64::INFINITY);
            (&mut in_tree_h[..], &mut best_h[..])
        };
        best[0] = 0.0;
        let mut total = 0.0;
        for _ in 0..k {
            let mut u = usize::MAX;
            for v in 0..k {
                if !in_tree[v] && (u == usize::MAX || best[v] < best[u]) {
                    u = v;
                }
            }
            in_tree[u] = true;
            total += best[u];
            for v in 0..k {
                if !in_tree[v] {
                    let w = self.join_weight(self.f.gap(side, members[u], members[v]));
                    if w < best[v] {
                        best[v] = w;
                    }
                }
            }
        }
        total
    }

    /// The coverage within the objective's reach, where it has one; else the cover term is by
    /// area. (One set of features serves one reach: features whose coverage was made for
    /// another reach are a caller's error, and cost the cover by area.)
    fn reach(&self) -> Option<&crate::reach::ReachCover> {
        if self.obj.cover_reach > 0.0 {
            let r = self.f.reach_cover(self.obj.cover_reach);
            debug_assert!(r.reach == self.obj.cover_reach, "features made for cover_reach {}, used with {}", r.reach, self.obj.cover_reach);
            (r.reach == self.obj.cover_reach).then_some(r)
        } else {
            None
        }
    }

    /// The fraction of contour `x` of side `side` that the block `members` of the other side
    /// covers, `sign(y)` = ±1 the sign with which member y's region counts for x: by area
    /// (Σ sign · overlap / area), or within the objective's reach ([`crate::reach`]).
    fn covered(&self, side: usize, x: usize, members: &[usize], sign: impl Fn(usize) -> f64) -> f64 {
        if let Some(r) = self.reach() {
            return r.covered(side, x, members, sign);
        }
        let n = self.f.n;
        let at = |y: usize| if side == 0 { x * n + y } else { y * n + x };
        let c: f64 = members.iter().map(|&y| sign(y) * self.f.overlap[at(y)]).sum();
        (c / self.f.area[side][x].max(f64::MIN_POSITIVE)).clamp(0.0, 1.0)
    }

    /// The most any block of the other side can cover of contour `x` of side `side` (see
    /// [`Model::covered`]): by area, the overlap of the other side's contours of its depth
    /// parity (the other parity's only take coverage away); within a reach,
    /// [`crate::reach::ReachCover::possible`].
    fn most_covered(&self, side: usize, x: usize) -> f64 {
        if let Some(r) = self.reach() {
            return r.possible(side, x);
        }
        let (n, depth) = (self.f.n, &self.f.depth);
        let c: f64 = (0..self.f.len(1 - side))
            .filter(|&y| depth[side][x] % 2 == depth[1 - side][y] % 2)
            .map(|y| self.f.overlap[if side == 0 { x * n + y } else { y * n + x }])
            .sum();
        (c / self.f.area[side][x].max(f64::MIN_POSITIVE)).min(1.0)
    }

    /// Factor of a contour's uncovered fraction (see [`Objective::cover_radius`]).
    pub fn cover_scale(&self, side: usize, x: usize) -> f64 {
        self.scale_of_area(self.f.area[side][x])
    }

    /// min(1, r / (κ h)) of a region of area `a`, r = √(a / π) its equivalent radius (1 where
    /// κ = `cover_radius` ≤ 0): how much a region's cover and area change count.
    fn scale_of_area(&self, a: f64) -> f64 {
        if self.obj.cover_radius <= 0.0 {
            return 1.0;
        }
        ((a / std::f64::consts::PI).sqrt() / (self.obj.cover_radius * self.f.h)).min(1.0)
    }

    /// Nearest-neighbour join weight of a contour on its side (a lower bound of its MST edge).
    fn nn(&self, side: usize, x: usize) -> f64 {
        (0..self.f.len(side)).filter(|&y| y != x).map(|y| self.join_weight(self.f.gap(side, x, y))).fold(f64::INFINITY, f64::min)
    }

    /// The sign of each member's region in a block (+1 at the block's top depth parity, −1 at
    /// the other), as a function (this runs for every part the search tries).
    fn signs(&self, side: usize, members: &[usize]) -> impl Fn(usize) -> f64 + '_ {
        let depth = &self.f.depth[side];
        let d0 = members.iter().map(|&x| depth[x]).min().unwrap_or(0);
        move |x: usize| if (depth[x] - d0) % 2 == 0 { 1.0 } else { -1.0 }
    }

    /// Cost of a matched part (lower block `a`, upper block `b`), singular points included.
    pub fn part_cost(&self, a: &[usize], b: &[usize]) -> f64 {
        let sing = (a.len() + b.len() - 2) as f64 * self.obj.w_sing;
        let joins = self.obj.w_join * (self.mst(0, a) + self.mst(1, b));
        let (sa, sb) = (self.signs(0, a), self.signs(1, b));
        match self.obj.kind {
            ObjectiveKind::Overlap => {
                let n = self.f.n;
                let area_a: f64 = a.iter().map(|&i| sa(i) * self.f.area[0][i]).sum();
                let area_b: f64 = b.iter().map(|&j| sb(j) * self.f.area[1][j]).sum();
                let mut ov = 0.0;
                for &i in a {
                    let si = sa(i);
                    for &j in b {
                        ov += si * sb(j) * self.f.overlap[i * n + j];
                    }
                }
                let union = area_a + area_b - ov;
                let iou = if union > 0.0 { (ov / union).clamp(0.0, 1.0) } else { 0.0 };
                let mut gap = f64::INFINITY;
                for &i in a {
                    for &j in b {
                        gap = gap.min(self.f.cross[i * n + j]);
                    }
                }
                let mut cover = 0.0;
                if self.obj.w_cover > 0.0 {
                    for &i in a {
                        let si = sa(i);
                        cover += self.cover_scale(0, i) * (1.0 - self.covered(0, i, b, |j| si * sb(j)));
                    }
                    for &j in b {
                        let sj = sb(j);
                        cover += self.cover_scale(1, j) * (1.0 - self.covered(1, j, a, |i| sj * sa(i)));
                    }
                }
                let drift = if self.obj.w_drift != 0.0 { self.obj.w_drift * self.drift(a, b) } else { 0.0 };
                let area = if self.obj.w_area != 0.0 { self.obj.w_area * self.area_change(area_a, area_b) } else { 0.0 };
                self.obj.w_overlap * (1.0 - iou) + self.obj.w_cover * cover + self.obj.w_dist * gap / self.f.h + joins + sing + drift + area
            }
            ObjectiveKind::Paper => {
                let cen = |side: usize, v: &[usize], s: &dyn Fn(usize) -> f64| -> Pt {
                    let (mut w, mut x, mut y) = (0.0, 0.0, 0.0);
                    for &k in v {
                        let a = s(k) * self.f.area[side][k];
                        w += a;
                        x += a * self.f.centroid[side][k][0];
                        y += a * self.f.centroid[side][k][1];
                    }
                    if w.abs() > 0.0 { [x / w, y / w] } else { self.f.centroid[side][v[0]] }
                };
                let (ca, cb) = (cen(0, a, &sa), cen(1, b, &sb));
                let d = ((ca[0] - cb[0]).powi(2) + (ca[1] - cb[1]).powi(2)).sqrt() / self.f.h;
                self.obj.w_dist * d + joins + sing
            }
        }
    }

    /// The drift of a matched part (lower block `a`, upper block `b`): Σ over its members of
    /// the least drift ([`Features::drift`]) toward a member of the other block of its depth
    /// parity; a member with none there (a hole in a part whose other block has none) pays its
    /// least toward any contour of its parity on the other slice ([`Features::drift_least`]).
    /// Each times min(1, r / (κ h)) as the cover term ([`Self::cover_scale`]): a speck small
    /// against the spacing may shift sideways within the interspace whatever its neighbours
    /// did. So every member of every part pays at least its scaled `drift_least`, which the
    /// search's bound counts with the member's own coverage share.
    pub fn drift(&self, a: &[usize], b: &[usize]) -> f64 {
        // the members of `block` (side `s`) toward `other` (the other side, `len` contours)
        let side = |s: usize, block: &[usize], other: &[usize], len: usize| -> f64 {
            let (ds, dt) = (&self.f.depth[s], &self.f.depth[1 - s]);
            block.iter().map(|&x| {
                let least = other.iter().filter(|&&y| ds[x] % 2 == dt[y] % 2).map(|&y| self.f.drift[s][x * len + y])
                    .fold(f64::INFINITY, f64::min);
                self.cover_scale(s, x) * if least.is_finite() { least } else { self.f.drift_least[s][x] }
            }).sum()
        };
        side(0, a, b, self.f.n) + side(1, b, a, self.f.m)
    }

    /// The area change of a matched part whose blocks have areas `a` and `b` (each block's
    /// members' areas, signed by depth parity as the overlap's): |ln(a / b)| times
    /// min(1, r / (κ h)), r = √(min(a, b) / π), the cover term's scale of the smaller block. A
    /// cross-section large against the spacing keeps its area from slice to slice: the lower
    /// contours a part joins should add up to the upper ones. A small one may grow or shrink
    /// fast (a limb's tip, a branch that starts), and its ratio counts less. Never negative, 0
    /// where a block has no area (the scale's limit); so the search's bound, which counts no
    /// share of it, stays admissible.
    pub fn area_change(&self, a: f64, b: f64) -> f64 {
        let small = a.min(b);
        if !(small > 0.0) {
            return 0.0;
        }
        self.scale_of_area(small) * (a / b).ln().abs()
    }

    /// Fraction of contour `x`'s interior that the other slice covers with the same kind of
    /// region as `x` encloses (material for an odd depth, void for an even one). The other
    /// slice's material indicator is Σ_j (−1)^(depth_j − 1) [inside j] over its nested tree.
    pub fn buried(&self, side: usize, x: usize) -> f64 {
        let (m, n) = (self.f.m, self.f.n);
        let other = 1 - side;
        let len = if other == 0 { m } else { n };
        let mut mat = 0.0;
        for j in 0..len {
            let o = if side == 0 { self.f.overlap[x * n + j] } else { self.f.overlap[j * n + x] };
            mat += if self.f.depth[other][j] % 2 == 1 { o } else { -o };
        }
        let frac = (mat / self.f.area[side][x].max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
        if self.f.depth[side][x] % 2 == 1 { frac } else { 1.0 - frac }
    }

    /// Cost of a contour vanishing (one e0 singular point).
    pub fn e0_cost(&self, side: usize, x: usize) -> f64 {
        match self.obj.kind {
            ObjectiveKind::Overlap => {
                let r = (self.f.area[side][x] / std::f64::consts::PI).sqrt();
                // scaled as the cover term is: a speck small against the spacing may close under the
                // other slice's material within the interspace (it is below what the slices resolve)
                let buried = if self.obj.w_buried != 0.0 { self.obj.w_buried * self.cover_scale(side, x) * self.buried(side, x) } else { 0.0 };
                // scaled as the cover and buried terms are: a contour small against the spacing
                // may end within the interspace whatever its neighbours do (a speck)
                let cont = if self.obj.w_cont != 0.0 { self.obj.w_cont * self.cover_scale(side, x) * self.f.continuation[side][x] } else { 0.0 };
                self.obj.w_sing + self.obj.w_vanish * r / self.f.h + buried + cont
            }
            ObjectiveKind::Paper => self.obj.w_sing,
        }
    }
}

/// One ranked candidate: its parts and its cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Ranked {
    pub cost: f64,
    pub singularities: usize,
    /// Matched parts (lower block, upper block), each ascending, sorted by their least lower member.
    pub parts: Vec<(Vec<usize>, Vec<usize>)>,
    /// Vanishing contours (E0 sets) of each side, ascending.
    pub e0: [Vec<usize>; 2],
}

impl Ranked {
    fn key(&self) -> (&Vec<(Vec<usize>, Vec<usize>)>, &[Vec<usize>; 2]) {
        (&self.parts, &self.e0)
    }
    /// Total order: cost (to 1e-9), then the parts (a deterministic tie-break).
    pub fn cmp_rank(&self, o: &Ranked) -> Ordering {
        let q = |c: f64| (c * 1e9).round() as i64;
        q(self.cost).cmp(&q(o.cost)).then_with(|| self.key().cmp(&o.key()))
    }
}

/// Outcome of a search.
#[derive(Debug, Clone)]
pub struct RankOutcome {
    pub best: Vec<Ranked>,
    /// True when the search finished (the k best are exact); false when the node limit stopped it.
    pub exhaustive: bool,
    pub nodes: u64,
    /// Complete candidates the search evaluated.
    pub leaves: u64,
    /// Whether the candidates were listed (a nested interspace, see `stream_top_k`), not searched.
    pub listed: bool,
}

/// The cost of a complete candidate, summed in a fixed order (so equal candidates get equal bits).
pub fn canonical_cost(model: &Model, parts: &[(Vec<usize>, Vec<usize>)], e0: &[Vec<usize>; 2]) -> f64 {
    let mut cost = 0.0;
    for (a, b) in parts {
        cost += model.part_cost(a, b);
    }
    for (side, v) in e0.iter().enumerate() {
        for &x in v {
            cost += model.e0_cost(side, x);
        }
    }
    cost
}

/// The terms of the overlap objective that its weights multiply, in this order (the weight
/// `cover_radius` is not a multiplier: it shapes the `cover` term).
pub const TERMS: [&str; 10] = ["singular_point", "overlap", "cover", "buried", "join", "vanish", "distance", "continuation", "drift",
                               "area_change"];

/// The terms ([`TERMS`]) of a candidate under the overlap objective with `cover_radius` and
/// `cover_reach` (features not used with another reach, [`Features::reach_cover`]): its
/// cost under weights `w` is `Σ w[k] · terms[k]` (used to fit the weights).
pub fn cost_terms(f: &Features, cover_radius: f64, cover_reach: f64, parts: &[(Vec<usize>, Vec<usize>)], e0: &[Vec<usize>; 2]) -> [f64; TERMS.len()] {
    let mut out = [0.0; TERMS.len()];
    for (k, name) in TERMS.iter().enumerate() {
        let mut obj = Objective { kind: ObjectiveKind::Overlap, w_sing: 0.0, w_overlap: 0.0, w_join: 0.0, w_vanish: 0.0,
                                  w_dist: 0.0, w_cover: 0.0, cover_radius, cover_reach, w_buried: 0.0, w_cont: 0.0, w_drift: 0.0, w_area: 0.0 };
        match *name {
            "singular_point" => obj.w_sing = 1.0,
            "overlap" => obj.w_overlap = 1.0,
            "cover" => obj.w_cover = 1.0,
            "buried" => obj.w_buried = 1.0,
            "join" => obj.w_join = 1.0,
            "vanish" => obj.w_vanish = 1.0,
            "continuation" => obj.w_cont = 1.0,
            "drift" => obj.w_drift = 1.0,
            "area_change" => obj.w_area = 1.0,
            name => {
                debug_assert_eq!(name, "distance");
                obj.w_dist = 1.0
            }
        }
        out[k] = canonical_cost(&Model { f, obj }, parts, e0);
    }
    out
}

/// Checks the block partition of one side (as a fold, see [`crate::transform`]) and returns the
/// reduced tree as the parent block of each block, or None when the partition is invalid.
pub fn fold_check(tree: &ContourTree, block_of: &[Option<usize>], nblocks: usize) -> Option<Vec<Option<usize>>> {
    // node b+1 of Q is block b; node 0 is the root
    let mut qpar: Vec<Option<usize>> = vec![None; nblocks + 1];
    let mut made = vec![false; nblocks + 1];
    made[0] = true;
    let mut rmap = vec![0usize; tree.len()];
    for &j in tree.order() {
        let Some(b) = block_of[j] else { continue };
        let x = match tree.parent(j) {
            None => 0,
            Some(p) => {
                block_of[p]?; // a survivor's parent survives (E0 closed under descendants)
                rmap[p]
            }
        };
        let node = b + 1;
        if !made[node] {
            made[node] = true;
            qpar[node] = Some(x);
            rmap[j] = node;
        } else if qpar[node] == Some(x) {
            rmap[j] = node;
        } else if node == x {
            rmap[j] = qpar[x]?;
        } else {
            return None;
        }
    }
    if !made.iter().all(|&v| v) {
        return None;
    }
    Some((1..=nblocks).map(|k| qpar[k].and_then(|p| if p == 0 { None } else { Some(p - 1) })).collect())
}


/// Min-cost perfect matching of a square matrix (Hungarian algorithm, O(N³)), with feasible
/// dual potentials (rows, columns): `u[i] + v[j] <= c[i][j]` and `Σu + Σv` is the optimum.
/// Dropping rows and columns keeps them feasible, so the sum of the potentials left is a lower
/// bound of the smaller problem. Its buffers are kept between calls (the search solves one
/// assignment per node); after [`Hungarian::solve`], `u[1..=n]` and `v[1..=n]` hold the
/// potentials.
#[derive(Default, Clone)]
struct Hungarian {
    u: Vec<f64>,
    v: Vec<f64>,
    p: Vec<usize>,
    way: Vec<usize>,
    minv: Vec<f64>,
    used: Vec<bool>,
    /// the rows [`Hungarian::resume`] augments
    free: Vec<usize>,
}

impl Hungarian {
    fn solve(&mut self, n: usize, c: &[f64]) -> f64 {
        for buf in [&mut self.u, &mut self.v] {
            buf.clear();
            buf.resize(n + 1, 0.0);
        }
        if n == 0 {
            return 0.0;
        }
        self.p.clear();
        self.p.resize(n + 1, 0);
        self.buffers(n);
        for i in 1..=n {
            if !self.augment(n, c, i) {
                return self.infeasible();
            }
        }
        let mut total = 0.0;
        for j in 1..=n {
            total += c[(self.p[j] - 1) * n + (j - 1)];
        }
        total
    }

    /// [`Self::solve`] from potentials `u`, `v` and a partial matching `p` (column → row, 0 for
    /// none) already in place, as a parent node's solution restricted to a child's rows and
    /// columns: each row's potential is first lowered as far as its reduced costs need (a
    /// matrix entry may have grown), a matched pair no longer tight is unmatched, and only the
    /// unmatched rows are augmented. Returns the sum of the potentials (the optimum: they are
    /// feasible, and tight on the perfect matching found), and whether the matching is
    /// complete: the potentials stay feasible for every row from the first step on, and their
    /// sum only grows as rows are augmented, so once it is above `stop_above` it is returned
    /// at once (a lower bound of the optimum above it; the matching left partial).
    fn resume(&mut self, n: usize, c: &[f64], stop_above: f64) -> (f64, bool) {
        debug_assert!(self.u.len() == n + 1 && self.v.len() == n + 1 && self.p.len() == n + 1);
        if n == 0 {
            return (0.0, true);
        }
        self.buffers(n);
        let Hungarian { u, v, p, used, free, .. } = self;
        for i in 1..=n {
            let (row, ui) = (&c[(i - 1) * n..i * n], u[i]);
            let least = row.iter().zip(&v[1..n + 1]).map(|(&cij, &vj)| cij - ui - vj).fold(f64::INFINITY, f64::min);
            if least < 0.0 {
                u[i] += least;
            } else if least == f64::INFINITY {
                return (self.infeasible(), true); // a row with no pairing allowed
            }
        }
        // (`used` marks the matched rows)
        used.fill(false);
        for j in 1..=n {
            let i = p[j];
            if i != 0 {
                if c[(i - 1) * n + (j - 1)] - u[i] - v[j] > TIGHT {
                    p[j] = 0;
                } else {
                    used[i] = true;
                }
            }
        }
        free.clear();
        free.extend((1..=n).filter(|&i| !used[i]));
        let dual = |h: &Hungarian| h.u[1..].iter().sum::<f64>() + h.v[1..].iter().sum::<f64>();
        for k in 0..self.free.len() {
            if stop_above < f64::INFINITY {
                let d = dual(self);
                if d > stop_above {
                    return (d, false);
                }
            }
            if !self.augment(n, c, self.free[k]) {
                return (self.infeasible(), true);
            }
        }
        (dual(self), true)
    }

    fn buffers(&mut self, n: usize) {
        self.way.clear();
        self.way.resize(n + 1, 0);
        self.minv.resize(n + 1, f64::INFINITY);
        self.used.resize(n + 1, false);
    }

    /// Potentials zeroed, and an infinite optimum: no perfect matching of finite cost.
    fn infeasible(&mut self) -> f64 {
        self.u.iter_mut().for_each(|x| *x = 0.0);
        self.v.iter_mut().for_each(|x| *x = 0.0);
        f64::INFINITY
    }

    /// Adds row `i` to the matching by a shortest augmenting path (reduced costs), keeping
    /// the potentials feasible and tight on the matching; false if no path has a finite cost.
    fn augment(&mut self, n: usize, c: &[f64], i: usize) -> bool {
        let inf = f64::INFINITY;
        let Hungarian { u, v, p, way, minv, used, .. } = self;
        let (minv, used) = (&mut minv[..n + 1], &mut used[..n + 1]);
        p[0] = i;
        let mut j0 = 0;
        minv.fill(inf);
        used.fill(false);
        let (v, way) = (&mut v[..n + 1], &mut way[..n + 1]);
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = inf;
            let mut j1 = 0;
            let row = &c[(i0 - 1) * n..i0 * n];
            let ui = u[i0];
            // (columns 1..=n, zipped: no bounds checks in the hot loop)
            let cols = row.iter().zip(&v[1..]).zip(minv[1..].iter_mut()).zip(way[1..].iter_mut()).zip(&used[1..]);
            for (j, ((((&cij, &vj), mv), w), &done)) in cols.enumerate() {
                if !done {
                    let cur = cij - ui - vj;
                    if cur < *mv {
                        *mv = cur;
                        *w = j0;
                    }
                    if *mv < delta {
                        delta = *mv;
                        j1 = j + 1;
                    }
                }
            }
            if !delta.is_finite() {
                return false;
            }
            for j in 0..=n {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
        true
    }
}

/// The most a matched pair's reduced cost may be to stay matched when a solution is resumed
/// ([`Hungarian::resume`]): rounding of the parent's potentials, far below the search's
/// resolution (1e-9 on costs of order 1).
const TIGHT: f64 = 1e-9;

/// One assignment of a node's rest bound, kept for its children to resume
/// ([`Hungarian::resume`]): the layout of its rows (the unplaced lower contours `lo`, `fr` free
/// rows, `xu` upper-extra rows) and columns (`up`, `fr` free columns, `xl` lower-extra
/// columns), its potentials and its matching, 1-based.
#[derive(Default, Clone)]
struct Warm {
    valid: bool,
    lo: Vec<usize>,
    up: Vec<usize>,
    fr: usize,
    xl: usize,
    xu: usize,
    u: Vec<f64>,
    v: Vec<f64>,
    p: Vec<usize>,
}

impl Warm {
    fn save(&mut self, hung: &Hungarian, lo: &[usize], up: &[usize], fr: usize, xl: usize, xu: usize, ok: bool) {
        self.valid = ok;
        if !ok {
            return;
        }
        self.lo.clear();
        self.lo.extend_from_slice(lo);
        self.up.clear();
        self.up.extend_from_slice(up);
        (self.fr, self.xl, self.xu) = (fr, xl, xu);
        self.u.clear();
        self.u.extend_from_slice(&hung.u);
        self.v.clear();
        self.v.extend_from_slice(&hung.v);
        self.p.clear();
        self.p.extend_from_slice(&hung.p);
    }

    /// Puts this (a parent's) solution, restricted to a child's layout, into `hung`'s
    /// potentials and matching; false (and `hung` untouched) where the child's rows or columns
    /// are not among this solution's. The free and extra rows and columns are interchangeable:
    /// the child keeps the first ones.
    fn restrict_into(&self, hung: &mut Hungarian, lo: &[usize], up: &[usize], fr: usize, xl: usize, xu: usize, map: &mut Vec<usize>) -> bool {
        if !self.valid || fr > self.fr || xl > self.xl || xu > self.xu {
            return false;
        }
        const NONE: usize = usize::MAX;
        // the parent's index (0-based) of each of the child's rows, then columns
        let index = |child: &[usize], parent: &[usize], free: usize, extra: usize, map: &mut Vec<usize>| -> bool {
            let mut k = 0;
            for &x in child {
                while k < parent.len() && parent[k] < x {
                    k += 1;
                }
                if k == parent.len() || parent[k] != x {
                    return false;
                }
                map.push(k);
            }
            map.extend(parent.len()..parent.len() + free);
            map.extend(parent.len() + self.fr..parent.len() + self.fr + extra);
            true
        };
        map.clear();
        if !index(lo, &self.lo, fr, xu, map) {
            return false;
        }
        let rows = map.len();
        if !index(up, &self.up, fr, xl, map) {
            return false;
        }
        let n = rows;
        if map.len() != 2 * n {
            return false;
        }
        let pn = self.lo.len() + self.fr + self.xu;
        // the child's row (1-based) of each of the parent's rows, or NONE
        let child_row = &mut hung.way; // (free until the solve: a buffer)
        child_row.clear();
        child_row.resize(pn + 1, NONE);
        for (a, &pr) in map[..n].iter().enumerate() {
            child_row[1 + pr] = 1 + a;
        }
        hung.u.clear();
        hung.u.push(0.0);
        hung.u.extend(map[..n].iter().map(|&pr| self.u[1 + pr]));
        hung.v.clear();
        hung.v.push(0.0);
        hung.v.extend(map[n..].iter().map(|&pc| self.v[1 + pc]));
        hung.p.clear();
        hung.p.push(0);
        hung.p.extend(map[n..].iter().map(|&pc| {
            let r = child_row[self.p[1 + pc]];
            if r == NONE { 0 } else { r }
        }));
        true
    }
}

/// The cost of a pairing not allowed in an assignment: infinite, so that a row with no finite
/// augmenting path stops the assignment at once ([`Hungarian::augment`]) rather than after
/// it has carried huge potentials through.
const BIG: f64 = f64::INFINITY;

#[derive(Clone)]
struct Search<'a> {
    /// the objective the search minimises (without the constant singular-point costs when s is fixed)
    model: Model<'a>,
    /// the objective reported
    truth: Model<'a>,
    /// truth − model on every complete candidate (w_sing · s when s is fixed)
    offset: f64,
    trees: [&'a ContourTree; 2],
    k: usize,
    s: usize,
    node_limit: u64,
    /// wall-clock limit of the search (checked every 256 nodes)
    deadline: Option<std::time::Instant>,
    ticks: u64,
    nodes: u64,
    leaves: u64,
    stopped: bool,
    /// elements: (side, index); lower first, parents before children
    order: Vec<(usize, usize)>,
    /// state per side and contour: None = unassigned, Some(usize::MAX) = E0, Some(p) = part p
    state: [Vec<Option<usize>>; 2],
    parts: Vec<(Vec<usize>, Vec<usize>)>,
    cost: f64,
    s_used: usize,
    pair: Vec<f64>,
    /// the least a part of three or more members with this spine pays (see `top_k_fixed`); the
    /// bound without free rows charges a spine min(pair, fat3 + λ) (see `rest_bound_duals`)
    fat3: Vec<f64>,
    /// the Lagrange multiplier λ of that bound at the root (see `choose_lambda`)
    lam: f64,
    /// the multipliers (λ, μ) of each level's nodes, set by their parent's bound; μ is that of
    /// "no more parts of three or more than extras that join a part", 0 at the root (see
    /// `rest_bound_duals`)
    multipliers: std::cell::RefCell<Vec<(f64, f64)>>,
    /// what an extra contour pays as it vanishes (`e0c`) or joins a part (`joinc`, half its
    /// nearest join and its own share); `unpaired` is the least of the two
    e0c: [Vec<f64>; 2],
    joinc: [Vec<f64>; 2],
    unpaired: [Vec<f64>; 2],
    /// lower bound of each contour's own coverage term and drift in any part
    own: [Vec<f64>; 2],
    /// lower bound of a contour's share as the spine of a part of three or more members (its
    /// own coverage term and half the part's distance term, see `top_k_fixed`)
    spine: [Vec<f64>; 2],
    nn: [Vec<f64>; 2],
    best: Vec<Ranked>,
    descendants: [Vec<Vec<usize>>; 2],
    /// position of each contour in its side's tree order
    rank_pos: [Vec<usize>; 2],
    /// while a node's parts are enumerated: the reduced node of e's parent (e's block's reduced
    /// parent, see `folds_so_far`), where known
    block_ctx: Option<usize>,
    /// the reduced node of each contour at the current node, per side, where known (see
    /// `folds_so_far`; read while the node's parts are enumerated, before its children)
    rmap: [Vec<usize>; 2],
    /// `folds_so_far`'s and `restrict_pairs`' buffers
    qpar: [Vec<usize>; 2],
    parent_part: [Vec<Option<usize>>; 2],
    below_parts: [Vec<u64>; 2],
    /// the members a node's parts may take (see `dfs`), and members' lists no longer used
    pools: [Vec<usize>; 2],
    spare_members: Vec<Vec<usize>>,
    /// the node's possible spine partners (see `allowed_partners`)
    allow: [Vec<u64>; 2],
    critical: [Vec<usize>; 2],
    allow_ready: bool,
    /// pair_ok[i * n + j]: whether unplaced lower i and upper j may be a spine pair at this node
    /// (all true for flat slices; see `restrict_pairs`)
    pair_ok: Vec<bool>,
    /// the rest bound's buffers, and the nodes' bounds no longer used (kept for the next nodes:
    /// the search computes one bound per node)
    scratch: std::cell::RefCell<Scratch>,
    spare: std::cell::RefCell<Vec<Node>>,
    /// the node's [`Reach`] (a buffer)
    reach_buf: Reach,
    spare_options: std::cell::RefCell<Vec<Options>>,
    /// the number of placements above the current node (its depth in the search tree)
    level: usize,
    /// the rest bound's assignments at each level of the current path (with free rows, and
    /// without: see `rest_bound_duals`), for the children to resume
    warm: std::cell::RefCell<Vec<[Warm; 2]>>,
    /// part costs met so far, by (lower, upper) member bit sets (None past 64 contours a side)
    part_memo: Option<PartMemo>,
    /// the best list and the open nodes, shared by the workers of a search on several threads
    /// (see [`Shared`]); None: the search's own `best`
    shared: Option<std::sync::Arc<Shared>>,
    /// the nodes this worker has added to `Shared::nodes`
    nodes_told: u64,
    /// the nodes a worker takes before it may publish a node ([`PARALLEL_AFTER_NODES`]; fewer
    /// in tests)
    parallel_after: u64,
    /// the shared k-th best as this worker read it last (see `see_kth`)
    kth_seen: std::cell::Cell<f64>,
    /// (of the nodes since the last decision that computed both bounds of
    /// `rest_bound_duals`: how many, those where the one with free rows was the larger; the
    /// nodes left that leave it out)
    free_rows_bound: std::cell::Cell<(u32, u32, u32)>,
}

/// Nodes that compute both of `rest_bound_duals`' bounds between two decisions to leave out
/// the one with free rows (see there).
const FREE_ROWS_TRIES: u32 = 256;
/// The one with free rows is left out where it was the larger at fewer than one in this many.
const FREE_ROWS_WINS: u32 = 32;
/// The nodes that then leave it out, before both are computed again.
const FREE_ROWS_SKIP: u32 = 2048;

/// ([`FREE_ROWS_TRIES`], [`FREE_ROWS_WINS`], [`FREE_ROWS_SKIP`]; others in tests)
fn free_rows_rule() -> (u32, u32, u32) {
    #[cfg(test)]
    if let Some(r) = FREE_ROWS_TEST.with(|c| c.get()) {
        return r;
    }
    (FREE_ROWS_TRIES, FREE_ROWS_WINS, FREE_ROWS_SKIP)
}

/// What the workers of one search on several threads share (`search_fixed`).
///
/// The search starts on one thread; the other workers wait. Once a worker has taken
/// [`PARALLEL_AFTER_NODES`] nodes (none, but for tests), a node of the first [`PUBLISH_LEVELS`]
/// levels whose options it goes through while another worker waits is published (`open`),
/// the root first: its options not yet
/// taken, and what is placed above it. From then on every worker that works at that node
/// takes its options one at a time (`OpenNode::next`), each option once. A worker with
/// nothing to do takes an option of the shallowest open node left. Every worker prunes by the
/// k-th best any of them has found (`kth`, the bits of the f64 that [`Search::kth`] returns,
/// which only falls). A subtree is cut only where none of its candidates can enter the k best
/// of what has been found, and every option of a node is taken by one worker, so the top k of
/// all the workers' leaves are the top k of the search on one thread.
struct Shared {
    best: std::sync::Mutex<Vec<Ranked>>,
    /// (on a cache line of its own: every worker reads it, and only a new leaf writes it)
    kth: Padded<std::sync::atomic::AtomicU64>,
    /// set by a worker that stopped (node limit or deadline): the others stop too
    stop: std::sync::atomic::AtomicBool,
    /// the nodes of every worker, as each has reported them (every 256 ticks), against the
    /// search's node limit
    nodes: std::sync::atomic::AtomicU64,
    work: std::sync::Mutex<Work>,
    wake: std::sync::Condvar,
    /// workers waiting for an open node (read without the lock, to decide to publish one)
    idle: std::sync::atomic::AtomicUsize,
}

/// A value on a cache line of its own (no false sharing with the values beside it).
#[repr(align(128))]
struct Padded<T>(T);

/// The open nodes of a search on several threads, and who is busy (see [`Shared`]).
#[derive(Default)]
struct Work {
    open: Vec<std::sync::Arc<OpenNode>>,
    /// workers not waiting
    busy: usize,
    /// every worker has left, or one stopped
    finished: bool,
}

/// A node whose options any worker may take (see [`Shared`]): its options (as
/// [`Search::dfs`] lists them), the next one to take, and the search's state at the node.
struct OpenNode {
    options: Options,
    next: std::sync::atomic::AtomicUsize,
    pos: usize,
    level: usize,
    state: [Vec<Option<usize>>; 2],
    parts: Vec<(Vec<usize>, Vec<usize>)>,
    cost: f64,
    s_used: usize,
    /// the multipliers of the levels down to the node's children
    multipliers: Vec<(f64, f64)>,
}

impl OpenNode {
    fn left(&self) -> bool {
        self.next.load(std::sync::atomic::Ordering::Relaxed) < self.options.list.len()
    }

    /// No option is left to take (the next ones cannot fit).
    fn close(&self) {
        self.next.fetch_max(self.options.list.len(), std::sync::atomic::Ordering::Relaxed);
    }
}

/// The first levels of the search tree (the root is 0) whose nodes may be published to the
/// other workers of a search on several threads (see [`Shared`]): deeper ones have too little
/// below them.
const PUBLISH_LEVELS: usize = 3;

/// Ends a search on several threads for every worker if the worker that holds it unwinds (a
/// bug): the others would wait for it for ever.
struct Ending<'s>(&'s Shared);

impl Drop for Ending<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.finish();
        }
    }
}

impl Shared {
    fn new(best: Vec<Ranked>, kth: f64, workers: usize) -> Self {
        Shared {
            kth: Padded(std::sync::atomic::AtomicU64::new(kth.to_bits())),
            best: std::sync::Mutex::new(best),
            stop: std::sync::atomic::AtomicBool::new(false),
            nodes: std::sync::atomic::AtomicU64::new(0),
            work: std::sync::Mutex::new(Work { busy: workers, ..Default::default() }),
            wake: std::sync::Condvar::new(),
            idle: std::sync::atomic::AtomicUsize::new(0),
        }
    }

    fn work(&self) -> std::sync::MutexGuard<'_, Work> {
        self.work.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Opens a node to the other workers.
    fn publish(&self, node: std::sync::Arc<OpenNode>) {
        let mut w = self.work();
        w.open.retain(|o| o.left());
        w.open.push(node);
        self.wake.notify_all();
    }

    /// The shallowest open node with options left, once there is one; None once the search
    /// has ended (no worker busy and no option left, or a worker stopped).
    fn wait_for_work(&self) -> Option<std::sync::Arc<OpenNode>> {
        let mut w = self.work();
        w.busy -= 1;
        loop {
            w.open.retain(|o| o.left());
            if w.finished {
                return None;
            }
            if let Some(o) = w.open.iter().min_by_key(|o| o.level) {
                let o = o.clone();
                w.busy += 1;
                return Some(o);
            }
            if w.busy == 0 {
                w.finished = true;
                self.wake.notify_all();
                return None;
            }
            self.idle.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            w = self.wake.wait(w).unwrap_or_else(|e| e.into_inner());
            self.idle.fetch_sub(1, std::sync::atomic::Ordering::Relaxed);
        }
    }

    /// Ends the search for every worker (one stopped).
    fn finish(&self) {
        self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
        let mut w = self.work();
        w.finished = true;
        self.wake.notify_all();
    }
}

/// The most part costs a search remembers (16 or 32 bytes each, in a table at most half full).
const PART_MEMO_ENTRIES: usize = 1 << 20;

/// The search's part costs by member sets (`Search::memo_part_cost`), the key the two sets'
/// bits (`u64` each, up to 64 contours a side): an open-addressing table of (key, cost) slots,
/// linear probing, at most half full. With up to 32 contours a side the key is one word and a
/// slot 16 bytes, so that a lookup mostly reads one cache line; its probes were about a
/// quarter of the time of the mixed family's longest searches (millions of lookups in tables
/// of tens of thousands of parts, beyond the core's own cache).
#[derive(Clone)]
enum PartMemo {
    Narrow(Slots<u64>),
    Wide(Slots<u128>),
}

#[derive(Clone, Default)]
struct Slots<K> {
    /// (key, cost); the key 0 marks an empty slot (a part has a member on each side)
    slots: Vec<(K, f64)>,
    len: usize,
}

impl<K: Copy + Eq + Default + Into<u128>> Slots<K> {
    fn at(&self, key: K) -> usize {
        let k: u128 = key.into();
        let h = ((k as u64) ^ ((k >> 64) as u64).rotate_left(29)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        (h >> (64 - self.slots.len().trailing_zeros())) as usize
    }

    fn get(&self, key: K) -> Option<f64> {
        if self.slots.is_empty() {
            return None;
        }
        let mask = self.slots.len() - 1;
        let mut i = self.at(key);
        loop {
            let (k, c) = self.slots[i];
            if k == key {
                return Some(c);
            }
            if k == K::default() {
                return None;
            }
            i = (i + 1) & mask;
        }
    }

    /// The cost of `key`, from the table or else from `cost` (and then entered).
    fn get_or_insert_with(&mut self, key: K, cost: impl FnOnce() -> f64) -> f64 {
        self.get(key).unwrap_or_else(|| {
            let c = cost();
            self.insert(key, c);
            c
        })
    }

    /// Enters a key not in the table (up to [`PART_MEMO_ENTRIES`] keys).
    fn insert(&mut self, key: K, c: f64) {
        if self.len >= PART_MEMO_ENTRIES {
            return;
        }
        if 2 * (self.len + 1) > self.slots.len() {
            let size = (2 * self.slots.len()).max(1 << 12);
            let old = std::mem::replace(&mut self.slots, vec![(K::default(), 0.0); size]);
            self.len = 0;
            for (k, v) in old {
                if k != K::default() {
                    self.put(k, v);
                }
            }
        }
        self.put(key, c);
    }

    fn put(&mut self, key: K, c: f64) {
        let mask = self.slots.len() - 1;
        let mut i = self.at(key);
        while self.slots[i].0 != K::default() {
            i = (i + 1) & mask;
        }
        self.slots[i] = (key, c);
        self.len += 1;
    }
}

impl PartMemo {
    fn new(m: usize, n: usize) -> Option<Self> {
        if m <= 32 && n <= 32 {
            Some(PartMemo::Narrow(Slots::default()))
        } else if m <= 64 && n <= 64 {
            Some(PartMemo::Wide(Slots::default()))
        } else {
            None
        }
    }
}

/// The ways to place a node's contour (`Search::dfs`): (bound, the part's members as
/// (start, members of the contour's side, of the other side) in `arena`, or None for the
/// contour vanishing, cost, singular points).
#[derive(Default, Clone)]
struct Options {
    list: Vec<(f64, Option<(usize, usize, usize)>, f64, usize)>,
    arena: Vec<usize>,
}

/// Buffers of [`Search::rest_bound_duals`].
#[derive(Default, Clone)]
struct Scratch {
    hung: Hungarian,
    mat: Vec<f64>,
    lo: Vec<usize>,
    up: Vec<usize>,
    /// [`Warm::restrict_into`]'s buffer
    map: Vec<usize>,
    /// the spine costs of the node's bound without free rows (`rest_bound_duals`)
    fat: Vec<f64>,
    /// the extras' costs of that bound
    unp: [Vec<f64>; 2],
}

const E0: usize = usize::MAX;
/// A reduced node not known yet (see `Search::folds_so_far`).
const UNKNOWN: usize = usize::MAX - 1;

/// What the fold checks of a block's members need of its first member ([`Search::fold_of`]).
struct Fold {
    first: usize,
    known_parent: bool,
    /// the block's reduced parent, where known
    ctx: Option<usize>,
}

/// A running sum over a block's members: nearest-neighbour join weights, own coverage shares,
/// dual potentials (in the order the members were added).
#[derive(Clone, Copy, Default)]
struct Sums {
    len: usize,
    nn: f64,
    own: f64,
    duals: f64,
}

/// What the enumeration of a node's parts reads (see `Search::dfs`): the node's bound, the
/// members the parts may take, and for the bound over supersets, the cumulative sums of the
/// sorted negative gains (see `supersets_may_fit`) of each suffix of the other side's pool
/// (`other_cum`) and of each suffix of e's side's pool with all of the other's (`same_cum`),
/// flattened (`*_at[k]`: where suffix k starts, and its length).
#[derive(Default, Clone)]
struct Reach {
    other_cum: Vec<f64>,
    other_at: Vec<(usize, usize)>,
    same_cum: Vec<f64>,
    same_at: Vec<(usize, usize)>,
    /// the least (own share − dual) of the other side's pool: a spine partner's bound
    spine: f64,
    sorted: Vec<f64>,
}

/// Dual information of a node's rest bound (prefix sums of the smallest potentials of the
/// interchangeable rows and columns, so that dropping d of them costs `prefix[d]`).
#[derive(Clone)]
struct Node {
    duals: [Vec<f64>; 2],
    free: Vec<f64>,
    xl: Vec<f64>,
    xu: Vec<f64>,
    c_rem: usize,
    s_rem: usize,
}


impl<'a> Search<'a> {
    /// A worker of a search on several threads: a copy of this search before it runs (its data,
    /// the root's multiplier), with the shared best.
    fn worker(&self, node_limit: u64, shared: std::sync::Arc<Shared>) -> Search<'a> {
        // (made before the search runs: its state and buffers are still the initial ones)
        let w = Search { node_limit, best: Vec::new(), shared: Some(shared), ..self.clone() };
        w.see_kth();
        w
    }

    fn kth(&self) -> f64 {
        if self.shared.is_some() {
            return self.kth_seen.get();
        }
        Self::kth_of(&self.best, self.k, self.offset)
    }

    /// Reads the shared k-th best again (a search on several threads): a worker prunes by the
    /// value it read last (every 256 ticks and at its own leaves), which is never below the
    /// true one.
    fn see_kth(&self) {
        if let Some(sh) = &self.shared {
            self.kth_seen.set(f64::from_bits(sh.kth.0.load(std::sync::atomic::Ordering::Relaxed)));
        }
    }

    fn kth_of(best: &[Ranked], k: usize, offset: f64) -> f64 {
        if best.len() < k { f64::INFINITY } else { best[k - 1].cost - offset + 1e-9 }
    }

    /// Enters a complete candidate into the k best (once: a worker may find what the search
    /// before it had found).
    fn enter(best: &mut Vec<Ranked>, k: usize, r: Ranked) {
        let pos = best.partition_point(|x| x.cmp_rank(&r) == Ordering::Less);
        if pos < k && best.get(pos).is_none_or(|x| x.cmp_rank(&r) != Ordering::Equal) {
            best.insert(pos, r);
            best.truncate(k);
        }
    }

    fn parity_ok(&self, a: &[usize], b: &[usize]) -> bool {
        let da = a.iter().map(|&x| self.model.f.depth[0][x]).min().unwrap();
        let db = b.iter().map(|&x| self.model.f.depth[1][x]).min().unwrap();
        da % 2 == db % 2
    }

    /// The Lagrange multiplier of the bound without free rows (`rest_bound_duals`) at the root:
    /// of 0 and [`LAMBDAS`], the one whose bound there is the largest. Below the root each node
    /// takes its parent's, moved up where the parent's bound used more parts of three or more
    /// than there may be and down where it used fewer (every multiplier ≥ 0 gives a lower
    /// bound; a child's resumed solution adapts to its matrix, see [`Hungarian::resume`]).
    fn choose_lambda(&mut self) {
        let (m, n) = (self.model.f.m, self.model.f.n);
        let s = self.s;
        if s > m + n || (m + n - s) % 2 != 0 || s < m.abs_diff(n) {
            return;
        }
        let c = (m + n - s) / 2;
        let fr = s.min(c);
        if fr == 0 {
            return;
        }
        let (xl, xu) = (m - c, n - c);
        let (lo, up): (Vec<usize>, Vec<usize>) = ((0..m).collect(), (0..n).collect());
        let (mut mat, mut hung) = (Vec::new(), Hungarian::default());
        let mut fat = Vec::new();
        let mut best = (0.0, f64::NEG_INFINITY);
        for lam in std::iter::once(0.0).chain(LAMBDAS) {
            self.spine_costs(&mut fat, &lo, &up, lam, 0.0);
            self.rest_matrix(&mut mat, &lo, &up, 0, xl, xu, &fat, &self.unpaired);
            let a = hung.solve(m + xu, &mat);
            if !(a < BIG) {
                return;
            }
            let h = a - lam * fr as f64;
            #[cfg(test)]
            ROOT_BOUNDS.with(|r| r.borrow_mut().push((lam, h)));
            if h > best.1 + 1e-12 {
                best = (lam, h);
            }
        }
        self.lam = best.0;
    }

    /// The spine costs of the bound without free rows (see `rest_bound_duals`) of the pairs of
    /// `lo` × `up`: min(pair, fat3 + λ + μ), what the multipliers charge a part of three or
    /// more.
    fn spine_costs(&self, out: &mut Vec<f64>, lo: &[usize], up: &[usize], lam: f64, mu: f64) {
        let fnn = self.model.f.n;
        out.resize(self.model.f.m * fnn, BIG);
        for &i in lo {
            for &j in up {
                out[i * fnn + j] = self.pair[i * fnn + j].min(self.fat3[i * fnn + j] + lam + mu);
            }
        }
    }

    /// The bound on the rest, as a min-cost assignment: the `c_rem` matched parts still to come
    /// each have a "spine" pair (one lower and one upper member), at most `s_rem` of them free
    /// (parts of three or more, whose cost is not bounded by the pair's), and exactly
    /// `p − c_rem` lower and `q − c_rem` upper contours are extras (a join's other member, or a
    /// vanishing contour), each paying a lower bound of its share. With the dual potentials,
    /// dropping rows and columns gives a lower bound of any smaller problem (see `Node`).
    ///
    /// `slack`: the most the rest may cost for the node to be searched; a first bound above it
    /// is returned as it is (the node is cut whatever the second would add).
    fn rest_bound_duals(&self, slack: f64) -> (f64, Node) {
        let (fm, fnn) = (self.model.f.m, self.model.f.n);
        let mut node = self.spare.borrow_mut().pop().unwrap_or_else(|| Node {
            duals: [Vec::new(), Vec::new()], free: Vec::new(), xl: Vec::new(), xu: Vec::new(), c_rem: 0, s_rem: 0 });
        for (d, len) in node.duals.iter_mut().zip([fm, fnn]) {
            d.clear();
            d.resize(len, 0.0);
        }
        for x in [&mut node.free, &mut node.xl, &mut node.xu] {
            x.clear();
        }
        let mut guard = self.scratch.borrow_mut();
        let Scratch { hung, mat, lo, up, map, fat, unp } = &mut *guard;
        lo.clear();
        lo.extend((0..fm).filter(|&i| self.state[0][i].is_none()));
        up.clear();
        up.extend((0..fnn).filter(|&j| self.state[1][j].is_none()));
        let (p, q) = (lo.len(), up.len());
        let rem = self.s as i64 - self.s_used as i64;
        if rem < (p as i64 - q as i64).abs() || (rem - (p + q) as i64) % 2 != 0 || rem as usize > p + q {
            return (f64::INFINITY, node);
        }
        let s_rem = rem as usize;
        let c_rem = (p + q - s_rem) / 2;
        let (xl, xu) = (p - c_rem, q - c_rem);
        let fr = s_rem.min(c_rem);
        node.c_rem = c_rem;
        node.s_rem = s_rem;
        let n = p + fr + xu;
        debug_assert_eq!(n, q + fr + xl);
        // (each assignment resumed from the parent node's solution where there is one: the
        // child's problem is the parent's without the rows and columns of what was placed; a
        // resumed assignment stops once its bound is above `slack`: the node is cut)
        let level = self.level;
        let mut warm = self.warm.borrow_mut();
        if warm.len() <= level {
            warm.resize_with(level + 1, Default::default);
        }
        let (before, after) = warm.split_at_mut(level);
        let (parent, own) = (before.last(), &mut after[0]);
        // (the potentials of the rows and columns, 1-based, into the node's duals)
        let duals_of = |node: &mut Node, hung: &Hungarian| {
            for (a, &i) in lo.iter().enumerate() {
                node.duals[0][i] = hung.u[1 + a];
            }
            for (b, &j) in up.iter().enumerate() {
                node.duals[1][j] = hung.v[1 + b];
            }
        };
        // prefix sums of the values in ascending order, from 0
        let sorted = |out: &mut Vec<f64>, vals: &mut dyn Iterator<Item = f64>| {
            out.clear();
            out.push(0.0);
            out.extend(vals);
            out[1..].sort_by(|a, b| a.partial_cmp(b).unwrap_or(Ordering::Equal));
            for k in 1..out.len() {
                out[k] += out[k - 1];
            }
        };
        // With free rows (parts of three or more may come), two bounds; the larger is kept. The
        // one without free rows (below) comes first: it is the larger at almost every node (at
        // 108,757 of 109,687 of the holes seed 29's, 151,012 of 151,674 of the mixed family's)
        // and cuts most of them (67,284 and 83,620) alone, and where it cuts the other is not
        // needed (nor kept for children: a node cut has none). Where the other was the larger
        // at fewer than one in `FREE_ROWS_WINS` of the last `FREE_ROWS_TRIES` nodes that
        // computed both, it is left out at the next `FREE_ROWS_SKIP` nodes that would
        // (`free_rows_bound`).
        //
        // It is the same bound without free rows, every spine paying its pair's cost as a part
        // of its own, or at least `fat3` (its own coverage terms, its distance term and half a
        // join: the least a part of three or more members with that spine pays, see
        // `top_k_fixed`) plus two Lagrange multipliers, each for a count that a completion
        // cannot exceed:
        // - `lam`, of "at most `fr` parts of three or more" (each takes a singular point of the
        //   `s_rem` left);
        // - `mu`, of "no more parts of three or more than extras that join a part" (each has a
        //   member beside its spine pair): an extra pays the least of vanishing (`e0c`) and
        //   joining (`joinc`) less `mu`.
        // A completion's assignment then costs at most its cost + lam · (its parts of three or
        // more) + mu · (those parts − its joining extras) ≤ its cost + lam · fr, so the
        // assignment's optimum less lam · fr is a lower bound, for any lam, mu ≥ 0 (`lam` from
        // `choose_lambda` at the root, `mu` 0 there; each node's children move both toward
        // what its solution used). Either bound's duals are kept with it (dropping rows and
        // columns keeps a lower bound: a smaller problem has no more parts of three or more,
        // and the same inequalities).
        let mut without_free = f64::NEG_INFINITY;
        if fr > 0 {
            let n2 = p + xu;
            let mut multipliers = self.multipliers.borrow_mut();
            if multipliers.len() <= level + 1 {
                multipliers.resize(level + 2, (self.lam, 0.0));
            }
            let (lam, mu) = multipliers[level];
            #[cfg(test)]
            let (lam, mu) = FORCE_MULTIPLIERS.with(|f| f.get()).unwrap_or((lam, mu));
            self.spine_costs(fat, lo, up, lam, mu);
            for (sd, members) in [(0, &*lo), (1, &*up)] {
                unp[sd].resize(if sd == 0 { fm } else { fnn }, 0.0);
                for &x in members {
                    unp[sd][x] = self.e0c[sd][x].min(self.joinc[sd][x] - mu);
                }
            }
            self.rest_matrix(mat, lo, up, 0, xl, xu, fat, unp);
            let resumed = parent.is_some_and(|w| w[1].restrict_into(hung, lo, up, 0, xl, xu, map));
            let (a2, whole) = if resumed { hung.resume(n2, mat, slack + lam * fr as f64) } else { (hung.solve(n2, mat), true) };
            own[1].save(hung, lo, up, 0, xl, xu, a2 < BIG && whole);
            let h2 = a2 - lam * fr as f64;
            if a2 < BIG && whole {
                // the children's multiplier: up where this bound used more parts of three or more
                // than there may be, down where fewer
                let used = (1..=q).filter(|&col| {
                    let r = hung.p[col] - 1;
                    r < p && self.pair[lo[r] * fnn + up[col - 1]] > fat[lo[r] * fnn + up[col - 1]]
                }).count();
                // the extras that join a part: lower ones in the extra columns, upper ones in the
                // extra rows
                let joining = |sd: usize, x: usize| unp[sd][x] < self.e0c[sd][x];
                let joins = (1..=n2).filter(|&col| {
                    let r = hung.p[col] - 1;
                    (r < p && col > q && joining(0, lo[r])) || (r >= p && col <= q && joining(1, up[col - 1]))
                }).count();
                // toward the count each prices: `fr` for λ, the joining extras for μ (`used >
                // joins`: the solution broke the inequality μ prices)
                let toward = |x: f64, have: usize, may: usize| if have > may { x * 1.5 + 0.05 } else if have < may { x / 1.5 } else { x };
                multipliers[level + 1] = (toward(lam, used, fr), toward(mu, used, joins));
            }
            if a2 < BIG {
                duals_of(&mut node, hung);
                node.free.push(0.0);
                sorted(&mut node.xl, &mut (0..xl).map(|k| hung.v[1 + q + k]));
                sorted(&mut node.xu, &mut (0..xu).map(|k| hung.u[1 + p + k]));
            }
            if !whole || !(h2 <= slack) {
                own[0].valid = false;
                return (h2, node); // (above `slack`, or infinite: the node is cut)
            }
            without_free = h2;
            let (tries, wins, skip) = self.free_rows_bound.get();
            if skip > 0 {
                self.free_rows_bound.set((tries, wins, skip - 1));
                #[cfg(test)]
                FREE_ROWS_LEFT_OUT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                own[0].valid = false;
                return (h2, node); // (the other bound was seldom the larger of late)
            }
        } else {
            own[1].valid = false;
        }
        // the bound with `fr` free rows
        self.rest_matrix(mat, lo, up, fr, xl, xu, &self.pair, &self.unpaired);
        let resumed = parent.is_some_and(|w| w[0].restrict_into(hung, lo, up, fr, xl, xu, map));
        let (h, whole) = if resumed { hung.resume(n, mat, slack) } else { (hung.solve(n, mat), true) };
        own[0].save(hung, lo, up, fr, xl, xu, h < BIG && whole);
        if h >= BIG {
            return (f64::INFINITY, node);
        }
        if !whole {
            return (h, node); // (above `slack`: the node is cut)
        }
        if fr > 0 {
            let (tries, wins, _) = self.free_rows_bound.get();
            let (tries, wins) = (tries + 1, wins + (h > without_free) as u32);
            let (most, share, skip) = free_rows_rule();
            self.free_rows_bound.set(if tries < most { (tries, wins, 0) } else { (0, 0, if wins * share < tries { skip } else { 0 }) });
        }
        if without_free > h {
            return (without_free, node); // (with its duals, in the node)
        }
        duals_of(&mut node, hung);
        let (u, v) = (&hung.u, &hung.v);
        sorted(&mut node.free, &mut (0..fr).map(|k| u[1 + p + k] + v[1 + q + k]));
        sorted(&mut node.xl, &mut (0..xl).map(|k| v[1 + q + fr + k]));
        sorted(&mut node.xu, &mut (0..xu).map(|k| u[1 + p + fr + k]));
        (h, node)
    }

    /// Which unplaced pairs may be spines at this node (`pair_ok`). For an unplaced contour
    /// whose parent is placed and maps to a known part N (see [`Self::folds_so_far`]): in any
    /// valid completion it lies in a block whose reduced parent is N (it cannot be lifted: that
    /// would put it in its parent's block, which is complete), on both sides; so an outermost
    /// member y of the other side of its part maps its parent to N, and then descends from a
    /// member of N's block there (a contour that maps to a node has an ancestor or itself in
    /// that node's block, see `spine`). So it pairs as a spine only with the other side's strict
    /// descendants of N's members.
    fn restrict_pairs(&mut self) {
        let np = self.parts.len();
        for side in 0..2 {
            let tree = self.trees[side];
            let (state, rmap) = (&self.state[side], &self.rmap[side]);
            let pp = &mut self.parent_part[side];
            pp.clear();
            pp.extend((0..tree.len()).map(|x| {
                let p = tree.parent(x)?;
                let placed = matches!(state[p], Some(b) if b != E0);
                (state[x].is_none() && placed && rmap[p] != UNKNOWN && rmap[p] >= 1).then(|| rmap[p] - 1)
            }));
            // the parts each contour descends from (strictly), as bits (up to 64 parts)
            if np <= 64 {
                let below = &mut self.below_parts[side];
                below.clear();
                below.extend((0..tree.len()).map(|y| {
                    let mut bits = 0u64;
                    let mut a = tree.parent(y);
                    while let Some(p) = a {
                        if let Some(b) = state[p] {
                            if b != E0 {
                                bits |= 1 << b;
                            }
                        }
                        a = tree.parent(p);
                    }
                    bits
                }));
            }
        }
        let n = self.model.f.n;
        let [lower, upper] = &self.parent_part;
        for (i, li) in lower.iter().enumerate() {
            if self.state[0][i].is_some() {
                continue; // (only unplaced pairs are read)
            }
            for (j, uj) in upper.iter().enumerate() {
                if self.state[1][j].is_some() {
                    continue;
                }
                self.pair_ok[i * n + j] = if np <= 64 {
                    li.is_none_or(|p| self.below_parts[1][j] >> p & 1 == 1) && uj.is_none_or(|p| self.below_parts[0][i] >> p & 1 == 1)
                } else {
                    li.is_none_or(|p| self.descends_from_part(1, j, p)) && uj.is_none_or(|p| self.descends_from_part(0, i, p))
                };
            }
        }
    }

    /// Whether contour `y` of side `side` descends (strictly) from a member of part `part`.
    fn descends_from_part(&self, side: usize, y: usize, part: usize) -> bool {
        let tree = self.trees[side];
        let mut a = tree.parent(y);
        while let Some(p) = a {
            if self.state[side][p] == Some(part) {
                return true;
            }
            a = tree.parent(p);
        }
        false
    }

    /// The rest bound's cost matrix: rows the unplaced lower contours `lo`, `fr` free rows and
    /// `xu` upper-extra rows; columns the unplaced upper contours `up`, `fr` free columns and
    /// `xl` lower-extra columns. A lower and an upper contour pay `spine_pair` as a part's spine,
    /// a contour with a free row or column its `spine` share, an extra its `unpaired` cost.
    #[allow(clippy::too_many_arguments)]
    fn rest_matrix(&self, c: &mut Vec<f64>, lo: &[usize], up: &[usize], fr: usize, xl: usize, xu: usize, spine_pair: &[f64],
                   unpaired: &[Vec<f64>; 2]) {
        let (p, q, fnn) = (lo.len(), up.len(), self.model.f.n);
        let n = p + fr + xu;
        c.clear();
        c.resize(n * n, BIG);
        for (a, &i) in lo.iter().enumerate() {
            let r = a * n;
            for (b, &j) in up.iter().enumerate() {
                c[r + b] = if self.pair_ok[i * fnn + j] { spine_pair[i * fnn + j] } else { BIG };
            }
            for k in 0..fr {
                c[r + q + k] = self.spine[0][i];
            }
            for k in 0..xl {
                c[r + q + fr + k] = unpaired[0][i];
            }
        }
        for k in 0..fr {
            let r = (p + k) * n;
            for (b, &j) in up.iter().enumerate() {
                c[r + b] = self.spine[1][j];
            }
            c[r + q + k] = 0.0;
        }
        for k in 0..xu {
            let r = (p + fr + k) * n;
            for (b, &j) in up.iter().enumerate() {
                c[r + b] = unpaired[1][j];
            }
        }
    }

    /// Cheap lower bound of the rest after removing `lower`/`upper` members as a part (matched:
    /// one fewer part to come) or as vanishing contours, using `extra` singular points.
    fn cheap_rest(node: &Node, h0: f64, lower: &[usize], upper: &[usize], matched: bool, extra: usize) -> f64 {
        let duals: f64 = lower.iter().map(|&i| node.duals[0][i]).sum::<f64>() + upper.iter().map(|&j| node.duals[1][j]).sum::<f64>();
        Self::cheap_rest_counts(node, h0, lower.len(), upper.len(), matched, extra, duals)
    }

    /// [`Self::cheap_rest`] from the numbers of members and the sum of their duals.
    fn cheap_rest_counts(node: &Node, h0: f64, p_gone: usize, q_gone: usize, matched: bool, extra: usize, duals: f64) -> f64 {
        if extra > node.s_rem || (matched && node.c_rem == 0) || (matched && (p_gone == 0 || q_gone == 0)) {
            return f64::INFINITY;
        }
        let c2 = node.c_rem - matched as usize;
        let s2 = node.s_rem - extra;
        let xl_drop = p_gone - matched as usize;
        let xu_drop = q_gone - matched as usize;
        if xl_drop + 1 > node.xl.len() || xu_drop + 1 > node.xu.len() {
            return f64::INFINITY;
        }
        let fr_drop = (node.free.len() - 1).saturating_sub(s2.min(c2));
        h0 - node.free[fr_drop] - node.xl[xl_drop] - node.xu[xu_drop] - duals
    }

    fn leaf(&mut self) {
        // singular count
        let s = self.s_used;
        self.leaves += 1;
        if s != self.s {
            return;
        }
        // validity of nested trees: folds and isomorphism
        let mut reduced = [Vec::new(), Vec::new()];
        for side in 0..2 {
            let tree = self.trees[side];
            if tree.is_flat() {
                continue;
            }
            let block_of: Vec<Option<usize>> = self.state[side].iter().map(|s| match s {
                Some(p) if *p != E0 => Some(*p),
                _ => None,
            }).collect();
            match fold_check(tree, &block_of, self.parts.len()) {
                Some(r) => reduced[side] = r,
                None => return,
            }
        }
        if !self.trees[0].is_flat() || !self.trees[1].is_flat() {
            let np = self.parts.len();
            let lp = if reduced[0].is_empty() { vec![None; np] } else { reduced[0].clone() };
            let up = if reduced[1].is_empty() { vec![None; np] } else { reduced[1].clone() };
            // part p matches lower block p with upper block p: parents must correspond
            if (0..np).any(|p| lp[p] != up[p]) {
                return;
            }
        }
        let mut parts: Vec<(Vec<usize>, Vec<usize>)> = self.parts.iter().map(|(a, b)| {
            let (mut a, mut b) = (a.clone(), b.clone());
            a.sort_unstable();
            b.sort_unstable();
            (a, b)
        }).collect();
        parts.sort();
        let e0 = [
            (0..self.model.f.m).filter(|&i| self.state[0][i] == Some(E0)).collect(),
            (0..self.model.f.n).filter(|&j| self.state[1][j] == Some(E0)).collect(),
        ];
        let cost = canonical_cost(&self.truth, &parts, &e0);
        let r = Ranked { cost, singularities: s, parts, e0 };
        match &self.shared {
            None => Self::enter(&mut self.best, self.k, r),
            Some(sh) => {
                let mut best = sh.best.lock().unwrap_or_else(|e| e.into_inner());
                Self::enter(&mut best, self.k, r);
                let kth = Self::kth_of(&best, self.k, self.offset);
                sh.kth.0.store(kth.to_bits(), std::sync::atomic::Ordering::Relaxed);
                self.kth_seen.set(kth);
            }
        }
    }

    /// Whether the contours placed so far can still form valid folds; and (in `rmap`) the
    /// reduced node of each placed contour where it is known (else [`UNKNOWN`]), per side.
    ///
    /// [`fold_check`] is one scan in tree order (parents first), and a contour's step reads
    /// only its parent's reduced node and its block's reduced parent, set by the block's first
    /// member in tree order. Every part has all its members from the start, so the scan can run
    /// over the placed contours with what is not placed yet as unknown: a step whose outcome is
    /// known to fail refuses every completion. Where a step passes only if an unknown equals a
    /// known value, it is taken to (a completion where it does not fails at that step anyway).
    /// Then each part's lower and upper blocks must have corresponding parents, where known.
    fn folds_so_far(&mut self) -> bool {
        let np = self.parts.len();
        const UNSET: usize = usize::MAX;
        for side in 0..2 {
            let tree = self.trees[side];
            let (qpar, rmap) = (&mut self.qpar[side], &mut self.rmap[side]);
            qpar.clear();
            qpar.resize(np + 1, UNSET);
            rmap.clear();
            rmap.resize(tree.len(), UNKNOWN);
            for &c in tree.order() {
                let b = match self.state[side][c] {
                    Some(b) if b != E0 => b,
                    _ => continue,
                };
                let node = b + 1;
                let x = match tree.parent(c) {
                    None => 0,
                    Some(p) => match self.state[side][p] {
                        Some(E0) => return false, // a survivor's parent survives
                        None => UNKNOWN,
                        Some(_) => rmap[p],
                    },
                };
                if qpar[node] == UNSET {
                    qpar[node] = x; // the block's first member in tree order
                    rmap[c] = node;
                    continue;
                }
                let q = qpar[node];
                rmap[c] = match (x == UNKNOWN, q == UNKNOWN) {
                    (false, false) if x == q => node,
                    (false, false) if x == node => q,
                    (false, false) => return false,
                    (false, true) if x == node => UNKNOWN,
                    (false, true) => {
                        qpar[node] = x; // passes only if the block's parent is x
                        node
                    }
                    (true, _) => UNKNOWN,
                };
            }
        }
        // a part matches lower block p with upper block p: their parents must correspond
        for node in 1..=np {
            let (lq, uq) = (self.qpar[0][node], self.qpar[1][node]);
            if lq != UNSET && uq != UNSET && lq != UNKNOWN && uq != UNKNOWN && lq != uq {
                return false;
            }
        }
        true
    }

    /// Whether a block of side `side` (its members in tree order; the first either the node's
    /// contour, every contour before which is placed, so that its reduced parent is known, or
    /// not) can be part of a valid fold, whatever members later in tree order it takes
    /// besides. In the scan of [`fold_check`] a member's parent must map
    /// to the block's reduced parent or lie in the block itself. A parent outside the block
    /// that is not placed yet will lie in a block made later (it cannot vanish: a member
    /// descends from it), which maps to that new block unless the parent's own parent lies in
    /// it too: so with that grandparent placed (or in this block, or absent) the member is
    /// refused. When the first member is the node's contour (`Fold::ctx`), a parent placed
    /// before it has a known reduced node, which must be the block's reduced parent.
    ///
    /// A member's step reads only its parent and grandparent, which come before it in tree
    /// order: so the members are checked one at a time as the block grows (this checks `y`,
    /// the member just added, against `block`, which holds it and those before it), with
    /// [`Self::fold_of`] the block's first member.
    fn member_may_fold(&self, side: usize, fold: &Fold, block: &[usize], y: usize) -> bool {
        let tree = self.trees[side];
        if tree.is_flat() || y == fold.first {
            return true;
        }
        let Some(p) = tree.parent(y) else {
            return fold.ctx.is_none_or(|xe| xe == 0);
        };
        if block.contains(&p) {
            return true;
        }
        match self.state[side][p] {
            Some(E0) => false,
            Some(_) => {
                let rmap = &self.rmap[side];
                fold.ctx.is_none_or(|xe| !(self.rank_pos[side][p] < self.rank_pos[side][fold.first] && rmap[p] != UNKNOWN && rmap[p] != xe))
            }
            None => {
                let lifted = tree.parent(p).is_some_and(|q| self.state[side][q].is_none() && !block.contains(&q));
                !fold.known_parent || lifted
            }
        }
    }

    /// [`Fold`] of a block of side `side` whose first member in tree order is `first`; with
    /// `first_placed` (the node's contour, every contour before which is placed), its reduced
    /// parent is known where `block_ctx` is.
    fn fold_of(&self, side: usize, first: usize, first_placed: bool) -> Fold {
        let tree = self.trees[side];
        Fold {
            first,
            // the block's reduced parent is a node made already (or the root), never one made later
            known_parent: tree.parent(first).is_none_or(|q| self.state[side][q].is_some()),
            ctx: if first_placed { self.block_ctx } else { None },
        }
    }

    fn dfs(&mut self, mut pos: usize) {
        while pos < self.order.len() && self.state[self.order[pos].0][self.order[pos].1].is_some() {
            pos += 1;
        }
        if pos == self.order.len() {
            self.leaf();
            return;
        }
        self.nodes += 1;
        if self.nodes > self.node_limit || self.out_of_time() {
            self.stop();
            return;
        }
        let (side, e) = self.order[pos];
        let other = 1 - side;
        // nested slices: what is placed must still fold (`folds_so_far`), which also gives the
        // reduced nodes that restrict the bound's spine pairs and the parts grown below
        self.block_ctx = None;
        if !(self.trees[0].is_flat() && self.trees[1].is_flat()) {
            if !self.folds_so_far() {
                return;
            }
            self.restrict_pairs();
            if !self.trees[side].is_flat() {
                // (every contour before e in tree order is placed, so its reduced node is known)
                let xe = self.trees[side].parent(e).map_or(0, |p| self.rmap[side][p]);
                if xe != UNKNOWN {
                    self.block_ctx = Some(xe);
                }
            }
        }
        let kth = self.kth();
        let (h0, node) = self.rest_bound_duals(kth - self.cost);
        if !h0.is_finite() || !(self.cost + h0 <= kth) {
            self.spare.borrow_mut().push(node);
            return; // the rest cannot be completed (an infinite bound), or cannot fit
        }
        // (the node's own buffers: a child's are its own)
        let mut options = self.spare_options.borrow_mut().pop().unwrap_or_default();
        options.list.clear();
        options.arena.clear();
        // E0 of e and its unassigned descendants
        {
            let desc = &self.descendants[side][e];
            if desc.iter().all(|&d| self.state[side][d].is_none()) {
                let mut c = self.model.e0_cost(side, e);
                for &d in desc {
                    c += self.model.e0_cost(side, d);
                }
                let ds = 1 + desc.len();
                let duals = desc.iter().map(|&d| node.duals[side][d]).sum::<f64>() + node.duals[side][e];
                let (gl, gu) = if side == 0 { (ds, 0) } else { (0, ds) };
                // the cheap bound orders the options; the child node computes the full one
                // (its rest's assignment bound) before it branches, and prunes there
                let cheap = self.cost + c + Self::cheap_rest_counts(&node, h0, gl, gu, false, ds, duals);
                if cheap <= kth && cheap.is_finite() && self.s_used + ds <= self.s {
                    options.list.push((cheap, None, c, ds));
                }
            }
        }
        // matched parts containing e
        // the members a part may take, each side in its tree order (parents first: a member's
        // parent outside the part is never added later, see `member_may_fold`)
        let [mut pool_same, mut pool_other] = std::mem::take(&mut self.pools);
        let in_tree_order = |out: &mut Vec<usize>, sd: usize, skip: usize| {
            out.clear();
            out.extend(self.trees[sd].order().iter().copied().filter(|&x| x != skip && self.state[sd][x].is_none()));
        };
        in_tree_order(&mut pool_same, side, e);
        in_tree_order(&mut pool_other, other, usize::MAX);
        if !(self.trees[0].is_flat() && self.trees[1].is_flat()) {
            // A part's blocks have corresponding reduced parents: e's block has e's parent's
            // reduced node xe (e is its first member in tree order). A member y of the other
            // block whose parent is outside the block steps (in the scan of `fold_check`) to
            // its block's reduced parent only if its parent maps there: a root to 0, a placed
            // parent to its reduced node, which where known now is final (a completion either
            // keeps it or fails the scan). So, with xe known, the other members are those
            // whose parent is unplaced (it may join the part), or maps to xe or is not known.
            let xs = if self.trees[side].is_flat() { 0 } else { self.block_ctx.unwrap_or(UNKNOWN) };
            if xs != UNKNOWN {
                let (tree, state, rmap) = (self.trees[other], &self.state[other], &self.rmap[other]);
                pool_other.retain(|&y| match tree.parent(y) {
                    None => xs == 0,
                    Some(p) => match state[p] {
                        Some(b) if b != E0 => rmap[p] == UNKNOWN || rmap[p] == xs,
                        _ => true,
                    },
                });
            }
        }
        let max_extra = self.s - self.s_used; // members beyond the first pair
        // enumerate: same-side extra members S (subset of pool_same), other-side members B (nonempty)
        self.allow_ready = false;
        let mut same: Vec<usize> = vec![e];
        let mut reach = std::mem::take(&mut self.reach_buf);
        self.reach(&mut reach, side, &node, &pool_same, &pool_other);
        let ss = self.add(side, Sums::default(), e, &node);
        self.grow_same(&pool_same, 0, &mut same, ss, &pool_other, max_extra, kth, side, (h0, &node), &reach, &mut options);
        self.reach_buf = reach;
        self.pools = [pool_same, pool_other];
        self.spare.borrow_mut().push(node);
        options.list.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(Ordering::Equal));

        // (a search on several threads: once another worker waits, the options not taken yet
        // are published, and this worker takes them one at a time as the others do)
        let publish = self.shared.is_some() && self.level <= PUBLISH_LEVELS;
        for at in 0..options.list.len() {
            let (bound, part, c, ds) = options.list[at];
            if self.stopped || bound > self.kth() {
                break;
            }
            let opened = if publish && at + 1 < options.list.len() { self.open_node(pos, &options, at + 1) } else { None };
            self.branch(pos, side, e, Self::members(&options, part), c, ds);
            if let Some(o) = opened {
                self.take_open(&o);
                break;
            }
        }
        self.spare_options.borrow_mut().push(options);
    }

    /// An option's part members in `options`' arena (its side's, the other side's), or None
    /// for the contour vanishing.
    fn members(options: &Options, part: Option<(usize, usize, usize)>) -> Option<(&[usize], &[usize])> {
        part.map(|(start, na, nb)| (&options.arena[start..start + na], &options.arena[start + na..start + na + nb]))
    }

    /// Takes the options of open node `o` one at a time, as every worker at it does, till none
    /// is left or the next cannot fit (then none after it can: they are in order of their
    /// bounds). The search's state is the node's. Returns how many it took.
    fn take_open(&mut self, o: &OpenNode) -> usize {
        let (side, e) = self.order[o.pos];
        let mut taken = 0;
        loop {
            let at = o.next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            if at >= o.options.list.len() {
                break;
            }
            let (bound, part, c, ds) = o.options.list[at];
            if self.stopped || bound > self.kth() {
                o.close();
                break;
            }
            self.branch(o.pos, side, e, Self::members(&o.options, part), c, ds);
            taken += 1;
        }
        taken
    }

    /// Places the node's contour `e` (of `side`, at `pos` in the order) as one of its options:
    /// vanishing (`members` None: with its unplaced descendants) or in a part with `members`
    /// (its side's, the other side's); `c` its cost and `ds` its singular points. Then the
    /// search below, and the placement undone.
    fn branch(&mut self, pos: usize, side: usize, e: usize, members: Option<(&[usize], &[usize])>, c: f64, ds: usize) {
        match members {
            None => {
                self.state[side][e] = Some(E0);
                for &d in &self.descendants[side][e] {
                    self.state[side][d] = Some(E0);
                }
                self.cost += c;
                self.s_used += ds;
                self.level += 1;
                self.dfs(pos + 1);
                self.level -= 1;
                self.s_used -= ds;
                self.cost -= c;
                for &d in &self.descendants[side][e] {
                    self.state[side][d] = None;
                }
                self.state[side][e] = None;
            }
            Some((same, other)) => {
                let mut a = self.spare_members.pop().unwrap_or_default();
                let mut b = self.spare_members.pop().unwrap_or_default();
                a.clear();
                a.extend_from_slice(same);
                b.clear();
                b.extend_from_slice(other);
                let pid = self.parts.len();
                let (lo, up) = if side == 0 { (a, b) } else { (b, a) };
                for &x in &lo {
                    self.state[0][x] = Some(pid);
                }
                for &x in &up {
                    self.state[1][x] = Some(pid);
                }
                self.cost += c;
                self.s_used += ds;
                self.parts.push((lo, up));
                self.level += 1;
                self.dfs(pos + 1);
                self.level -= 1;
                let (lo, up) = self.parts.pop().unwrap();
                self.s_used -= ds;
                self.cost -= c;
                for &x in &lo {
                    self.state[0][x] = None;
                }
                for &x in &up {
                    self.state[1][x] = None;
                }
                self.spare_members.push(lo);
                self.spare_members.push(up);
            }
        }
    }

    /// Publishes the current node (at `pos`, its options `options` from `from` on) to the
    /// other workers of a search on several threads, where one waits and this worker has taken
    /// [`PARALLEL_AFTER_NODES`] nodes (see [`Shared`]); returns the open node.
    fn open_node(&self, pos: usize, options: &Options, from: usize) -> Option<std::sync::Arc<OpenNode>> {
        let sh = self.shared.as_ref()?;
        if self.nodes < self.parallel_after || sh.idle.load(std::sync::atomic::Ordering::Relaxed) == 0 {
            return None;
        }
        let multipliers = self.multipliers.borrow();
        let node = std::sync::Arc::new(OpenNode {
            options: Options { list: options.list.clone(), arena: options.arena.clone() },
            next: std::sync::atomic::AtomicUsize::new(from),
            pos,
            level: self.level,
            state: self.state.clone(),
            parts: self.parts.clone(),
            cost: self.cost,
            s_used: self.s_used,
            multipliers: multipliers[..multipliers.len().min(self.level + 2)].to_vec(),
        });
        sh.publish(node.clone());
        Some(node)
    }

    /// A worker of a search on several threads: takes the options of the open nodes (see
    /// [`Shared`]) till the search ends.
    fn help(&mut self) {
        let Some(sh) = self.shared.clone() else { return };
        let _ending = Ending(&sh);
        while let Some(o) = sh.wait_for_work() {
            // the node's state (a fresh start below it: no assignment to resume)
            self.state.clone_from(&o.state);
            self.parts.clone_from(&o.parts);
            self.cost = o.cost;
            self.s_used = o.s_used;
            self.level = o.level;
            self.multipliers.borrow_mut().clone_from(&o.multipliers);
            self.warm.borrow_mut().truncate(o.level);
            let _taken = self.take_open(&o);
            #[cfg(test)]
            OPEN_TAKEN.fetch_add(_taken as u64, std::sync::atomic::Ordering::Relaxed);
        }
    }

    /// [`Model::part_cost`] of the search's model, remembered by member sets: the search meets
    /// the same part at many nodes. (A part's cost does not depend on the node; the first
    /// evaluation's value is kept, whatever order its members come in.)
    fn memo_part_cost(&mut self, a: &[usize], b: &[usize]) -> f64 {
        let mask = |v: &[usize]| v.iter().fold(0u64, |m, &x| m | (1u64 << x));
        let (ka, kb) = (mask(a), mask(b));
        let cost = || self.model.part_cost(a, b);
        match self.part_memo.as_mut() {
            Some(PartMemo::Narrow(memo)) if ka != 0 => memo.get_or_insert_with(ka | kb << 32, cost),
            Some(PartMemo::Wide(memo)) if ka != 0 => memo.get_or_insert_with(ka as u128 | (kb as u128) << 64, cost),
            _ => cost(),
        }
    }

    /// True (and the search stopped) once the deadline has passed; the clock is read every
    /// 256 calls, from the nodes and from the enumeration of a node's parts.
    fn out_of_time(&mut self) -> bool {
        if self.stopped {
            return true;
        }
        self.ticks = self.ticks.wrapping_add(1);
        if self.ticks & 255 == 0 {
            if self.deadline.is_some_and(|d| std::time::Instant::now() >= d) {
                self.stop();
            } else if let Some(sh) = &self.shared {
                use std::sync::atomic::Ordering::Relaxed;
                self.see_kth();
                let total = sh.nodes.fetch_add(self.nodes - self.nodes_told, Relaxed) + (self.nodes - self.nodes_told);
                self.nodes_told = self.nodes;
                if sh.stop.load(Relaxed) {
                    self.stopped = true;
                } else if total > self.node_limit {
                    self.stop();
                }
            }
        }
        self.stopped
    }

    /// Stops the search (and the other workers of a search on several threads).
    fn stop(&mut self) {
        self.stopped = true;
        if let Some(sh) = &self.shared {
            sh.finish();
        }
    }

    /// Whether a part with members `same` (e's side) and `other`, plus up to `room` more
    /// members from `add_same` (e's side) and `add_other` (the other side), can still beat the
    /// k-th best: a lower bound over every such superset. Its part costs at least the monotone
    /// terms of its members (joins' nearest-neighbour halves, each member's least uncovered
    /// share); the rest's bound ([`Self::cheap_rest`]) loses at most, per member added, that
    /// member's dual potential, the largest potential of its side's extra columns and the
    /// largest positive one of the free pairs. Only members whose net change is negative are
    /// counted, the most negative `room` of them. With `other` empty, the part's first member
    /// of the other side (its spine's) is the cheapest of `add_other`.
    ///
    /// `gains`: the sum of the most negative `room` gains of the members that may be added
    /// (from [`Reach`]). Returns [whether the part itself may fit (with `other` empty: a part of
    /// `same` and one member of the other side's pool), whether it or a superset may].
    #[allow(clippy::too_many_arguments)]
    fn supersets_may_fit(&self, side: usize, same: Sums, other: Sums, gains: f64, kth: f64, node: (f64, &Node), reach: &Reach) -> [bool; 2] {
        let (h0, nd) = node;
        let w_join = self.model.obj.w_join;
        let join_lb = |v: &Sums| if v.len > 1 { 0.5 * v.nn } else { 0.0 };
        let part_lb = w_join * (join_lb(&same) + join_lb(&other)) + same.own + other.own;
        let duals = same.duals + other.duals;
        // (with `other` empty, the spine's partner: at least the least (own share − dual))
        let (n_side, n_osd, spine) = if other.len == 0 { (same.len, 1, reach.spine) } else { (same.len, other.len, 0.0) };
        let extra = n_side + n_osd - 2;
        let (np, nq) = if side == 0 { (n_side, n_osd) } else { (n_osd, n_side) };
        let base = self.cost + part_lb + spine + Self::cheap_rest_counts(nd, h0, np, nq, true, extra, duals);
        if !base.is_finite() || !(base - 1e-9 <= kth) {
            return [false, false]; // no superset is feasible (an infinite bound), or none can fit
        }
        [true, base + gains - 1e-9 <= kth]
    }

    /// The node's [`Reach`]: each member's gain is the most it can lower the bound of a part's
    /// superset (its part terms less what the rest's bound loses, see `supersets_may_fit`).
    fn reach(&self, reach: &mut Reach, side: usize, nd: &Node, pool_same: &[usize], pool_other: &[usize]) {
        let osd = 1 - side;
        let w_join = self.model.obj.w_join;
        let max_inc = |pre: &[f64]| if pre.len() >= 2 { pre[pre.len() - 1] - pre[pre.len() - 2] } else { 0.0 };
        let xmax = |sd: usize| if sd == 0 { max_inc(&nd.xl) } else { max_inc(&nd.xu) };
        let fmax = max_inc(&nd.free).max(0.0);
        let gain = |sd: usize, y: usize| self.own[sd][y] + 0.5 * w_join * self.nn[sd][y] - nd.duals[sd][y] - xmax(sd) - fmax;
        // the suffixes, from the last: each adds one gain (if negative) to the sorted list
        let suffixes = |pool: &[usize], sd: usize, sorted: &mut Vec<f64>, cum: &mut Vec<f64>, at: &mut Vec<(usize, usize)>| {
            cum.clear();
            at.clear();
            at.resize(pool.len() + 1, (0, 0));
            for k in (0..=pool.len()).rev() {
                if k < pool.len() {
                    let g = gain(sd, pool[k]);
                    if g < 0.0 {
                        let pos = sorted.partition_point(|&x| x <= g);
                        sorted.insert(pos, g);
                    }
                }
                at[k] = (cum.len(), sorted.len() + 1);
                cum.push(0.0);
                for &g in sorted.iter() {
                    let last = *cum.last().unwrap();
                    cum.push(last + g);
                }
            }
        };
        let Reach { other_cum, other_at, same_cum, same_at, spine, sorted } = reach;
        sorted.clear();
        suffixes(pool_other, osd, sorted, other_cum, other_at);
        // (`sorted` now holds every negative gain of the other side's pool)
        suffixes(pool_same, side, sorted, same_cum, same_at);
        *spine = pool_other.iter().map(|&y| self.own[osd][y] - nd.duals[osd][y]).fold(f64::INFINITY, f64::min);
    }

    /// The sum of the `room` most negative gains of a suffix (see [`Reach`]).
    fn most_negative(cum: &[f64], at: (usize, usize), room: usize) -> f64 {
        cum[at.0 + room.min(at.1 - 1)]
    }

    /// Each unplaced contour's possible spine partners at this node (`allow`, bits of the other
    /// side's contours; empty past 64 contours a side): unplaced, of its depth parity, and
    /// allowed by `restrict_pairs` (which only ever allows fewer as more is placed).
    fn allowed_partners(&mut self) {
        let (m, n) = (self.model.f.m, self.model.f.n);
        for sd in 0..2 {
            self.allow[sd].clear();
            self.critical[sd].clear();
        }
        if m > 64 || n > 64 {
            return;
        }
        self.allow[0].resize(m, 0);
        self.allow[1].resize(n, 0);
        for i in (0..m).filter(|&i| self.state[0][i].is_none()) {
            for j in (0..n).filter(|&j| self.state[1][j].is_none()) {
                if self.pair_ok[i * n + j] && self.pair[i * n + j] < BIG {
                    self.allow[0][i] |= 1 << j;
                    self.allow[1][j] |= 1 << i;
                }
            }
        }
        // (a part's block has at most 1 + s − s_used members: only a contour with no more
        // partners than that can lose them all to one part)
        let most = 1 + self.s - self.s_used;
        for sd in 0..2 {
            let (allow, state) = (&self.allow[sd], &self.state[sd]);
            self.critical[sd].extend((0..allow.len()).filter(|&x| state[x].is_none() && (allow[x].count_ones() as usize) <= most));
        }
    }

    /// Whether the rest has extras enough for the contours a part (lower `a`, upper `b`) leaves
    /// with no spine partner: the rest has `xl − (|a| − 1)` lower and `xu − (|b| − 1)` upper
    /// extras (a contour that vanishes, or joins a part below another member), and each of
    /// these needs one, on its side:
    /// - the children of a block's first member that stay out of the part, where the other
    ///   block has no unplaced descendant outside the part: such a child may be a spine (see
    ///   `restrict_pairs`) only with a strict descendant of the other block's members;
    /// - the contours with no possible partner outside the part (see `allowed_partners`): the
    ///   spine pairs of a valid part are its outermost members, which `restrict_pairs` allows.
    ///
    /// Each count alone must fit (the two may share contours).
    fn rest_has_extras(&mut self, a: &[usize], b: &[usize], nd: &Node) -> bool {
        if self.trees[0].is_flat() && self.trees[1].is_flat() {
            return true; // (flat slices: every pair of contours may be a spine)
        }
        if !self.allow_ready {
            self.allowed_partners(); // (once a node, where a part first gets this far)
            self.allow_ready = true;
        }
        let blocks = [a, b];
        let masks = (!self.allow[0].is_empty()).then(|| blocks.map(|v| v.iter().fold(0u64, |m, &x| m | (1u64 << x))));
        let room = [nd.xl.len() - 1, nd.xu.len() - 1];
        (0..2).all(|sd| {
            let left = (room[sd] + 1).saturating_sub(blocks[sd].len());
            let free_below = || blocks[1 - sd].iter().any(|&y| self.descendants[1 - sd][y].iter().any(|&d| self.state[1 - sd][d].is_none() && !blocks[1 - sd].contains(&d)));
            let children_left = || {
                let first = *blocks[sd].iter().min_by_key(|&&y| self.rank_pos[sd][y]).unwrap();
                self.trees[sd].children(first).iter().filter(|&&c| self.state[sd][c].is_none() && !blocks[sd].contains(&c)).count()
            };
            let partnerless = |masks: &[u64; 2]| {
                let critical = &self.critical[sd];
                critical.len() <= left
                    || critical.iter().filter(|&&x| masks[sd] >> x & 1 == 0 && self.allow[sd][x] & !masks[1 - sd] == 0).count() <= left
            };
            (free_below() || children_left() <= left) && masks.as_ref().is_none_or(partnerless)
        })
    }

    fn add(&self, sd: usize, sums: Sums, y: usize, nd: &Node) -> Sums {
        Sums { len: sums.len + 1, nn: sums.nn + self.nn[sd][y], own: sums.own + self.own[sd][y], duals: sums.duals + nd.duals[sd][y] }
    }

    /// Chooses extra members of e's side (ascending), then members of the other side.
    #[allow(clippy::too_many_arguments)]
    fn grow_same(&mut self, pool: &[usize], from: usize, same: &mut Vec<usize>, ss: Sums, pool_other: &[usize], max_extra: usize,
                 kth: f64, side: usize, node: (f64, &Node), reach: &Reach, out: &mut Options) {
        if self.out_of_time() {
            return;
        }
        let mut other = self.spare_members.pop().unwrap_or_default();
        other.clear();
        self.grow_other(pool_other, 0, same, ss, &mut other, Sums::default(), max_extra, kth, side, node, reach, out);
        self.spare_members.push(other);
        if same.len() - 1 >= max_extra || from >= pool.len() {
            return;
        }
        // a bound over every part that adds members of this side (and any of the other)
        let gains = Self::most_negative(&reach.same_cum, reach.same_at[from], max_extra - (same.len() - 1));
        if !self.supersets_may_fit(side, ss, Sums::default(), gains, kth, node, reach)[1] {
            return;
        }
        let fold = self.fold_of(side, same[0], true);
        for k in from..pool.len() {
            let x = pool[k];
            same.push(x);
            let ss2 = self.add(side, ss, x, node.1);
            // monotone bound for any part containing `same`: its joins and singular points
            let lb = self.cost + self.model.obj.w_sing * (same.len() - 1) as f64 + self.model.obj.w_join * 0.5 * ss2.nn;
            if lb <= kth && self.member_may_fold(side, &fold, same, x) {
                self.grow_same(pool, k + 1, same, ss2, pool_other, max_extra, kth, side, node, reach, out);
            }
            same.pop();
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn grow_other(&mut self, pool: &[usize], from: usize, same: &[usize], ss: Sums, other: &mut Vec<usize>, os: Sums, max_extra: usize,
                  kth: f64, side: usize, node: (f64, &Node), reach: &Reach, out: &mut Options) {
        let extra = same.len() + other.len();
        if extra > max_extra.saturating_add(2) || self.out_of_time() {
            return;
        }
        let osd = 1 - side;
        let fold = other.first().map(|&f| self.fold_of(osd, f, false));
        let join_lb = |v: &Sums| if v.len > 1 { 0.5 * v.nn } else { 0.0 };
        // (the pools are in breadth-first order, so a block's first member is one of its
        // shallowest: the part's depth parity, `parity_ok`, is that of e and of the other
        // block's first member, and a first member of the wrong parity rules out every part
        // grown from it)
        let first_parity = if other.is_empty() { Some(self.model.f.depth[side][same[0]] % 2) } else { None };
        for k in from..pool.len() {
            let x = pool[k];
            if first_parity.is_some_and(|d| self.model.f.depth[osd][x] % 2 != d) {
                continue;
            }
            other.push(x);
            let extra = same.len() + other.len() - 2;
            // (members come in tree order: a block refused here stays refused as it grows)
            if extra <= max_extra && fold.as_ref().is_none_or(|f| self.member_may_fold(osd, f, other, x)) {
                let os2 = self.add(osd, os, x, node.1);
                let lb = self.cost + self.model.obj.w_sing * extra as f64 + self.model.obj.w_join * (join_lb(&ss) + join_lb(&os2));
                if lb <= kth {
                    // (the bound over the part and its supersets first: a part it refuses would
                    // be refused below, at the price of its cost)
                    let more = k + 1 < pool.len();
                    let gains = Self::most_negative(&reach.other_cum, reach.other_at[k + 1], max_extra - extra);
                    let [fits, grows] = self.supersets_may_fit(side, ss, os2, gains, kth, node, reach);
                    let (a, b) = if side == 0 { (same, &other[..]) } else { (&other[..], same) };
                    debug_assert!(self.parity_ok(a, b)); // (see `first_parity`)
                    if fits && self.rest_has_extras(a, b, node.1) {
                        let c = self.memo_part_cost(a, b);
                        let cheap = self.cost + c + Self::cheap_rest(node.1, node.0, a, b, true, extra);
                        // (an impossible part has an infinite cost and is never applied)
                        if cheap <= kth && cheap.is_finite() {
                            let start = out.arena.len();
                            out.arena.extend_from_slice(same);
                            out.arena.extend_from_slice(other);
                            out.list.push((cheap, Some((start, same.len(), other.len())), c, extra));
                        }
                    }
                    if more && grows {
                        self.grow_other(pool, k + 1, same, ss, other, os2, max_extra, kth, side, node, reach, out);
                    }
                }
            }
            other.pop();
        }
    }
}

/// The `k` best candidates of an interspace under `obj`, exactly (unless `node_limit` stops the
/// search: then `exhaustive` is false). `s`: a fixed number of singular points, or None for
/// all feasible numbers.
pub fn top_k(lower: &ContourTree, upper: &ContourTree, f: &Features, obj: Objective, k: usize, s: Option<usize>, node_limit: u64) -> RankOutcome {
    top_k_until(lower, upper, f, obj, k, s, node_limit, None)
}

/// [`top_k`] that also stops (not exhaustive) at the wall-clock `deadline`.
#[allow(clippy::too_many_arguments)]
pub fn top_k_until(lower: &ContourTree, upper: &ContourTree, f: &Features, obj: Objective, k: usize, s: Option<usize>, node_limit: u64,
                   deadline: Option<std::time::Instant>) -> RankOutcome {
    top_k_with(lower, upper, f, obj, k, s, node_limit, deadline, true)
}

/// [`top_k_until`]; `stream`: whether a nested interspace may be ranked by listing its
/// candidates ([`stream_top_k`]) rather than searched (false: always the search, for tests).
#[allow(clippy::too_many_arguments)]
fn top_k_with(lower: &ContourTree, upper: &ContourTree, f: &Features, obj: Objective, k: usize, s: Option<usize>, node_limit: u64,
              deadline: Option<std::time::Instant>, mut stream: bool) -> RankOutcome {
    let (m, n) = (f.m, f.n);
    let values: Vec<usize> = match s {
        Some(s) => vec![s],
        None => (m.abs_diff(n)..=m + n).step_by(2).collect(),
    };
    let mut best: Vec<Ranked> = Vec::new();
    let mut nodes = 0u64;
    let mut leaves = 0u64;
    let mut exhaustive = true;
    for s in values {
        // every candidate at s costs at least w_sing * s: stop when that exceeds the k-th best
        if best.len() >= k.max(1) && obj.w_sing * s as f64 > best[k.max(1) - 1].cost + 1e-9 {
            break;
        }
        let out = top_k_fixed(lower, upper, f, obj, k, s, node_limit.saturating_sub(nodes), deadline, best, stream);
        // (candidates grow in number with s: a listing too long at one s is not tried at the next)
        stream &= out.listed;
        best = out.best;
        nodes += out.nodes;
        leaves += out.leaves;
        if !out.exhaustive {
            exhaustive = false;
            break;
        }
    }
    best.truncate(k);
    RankOutcome { best, exhaustive, nodes, leaves, listed: stream }
}

#[allow(clippy::too_many_arguments)]
fn top_k_fixed(lower: &ContourTree, upper: &ContourTree, f: &Features, obj: Objective, k: usize, s: usize, node_limit: u64,
               deadline: Option<std::time::Instant>, best: Vec<Ranked>, stream: bool) -> RankOutcome {
    // nested slices: their folds may admit few candidates, which the enumeration lists
    // directly, while the search would try many more partial ones that no fold completes; the
    // search has the first try (a slice with holes alone is searched quickly, and has many
    // candidates), then the listing, then the search without that limit
    if stream && k > 0 && (!lower.is_flat() || !upper.is_flat()) {
        if listing_too_long(lower, upper, s) {
            // (a listing sure to run past its steps is not tried, nor the first search that
            // would come before it)
            let out = search_fixed(lower, upper, f, obj, k, s, node_limit, deadline, best);
            return topped_up(lower, upper, f, obj, k, s, RankOutcome { listed: false, ..out });
        }
        let first = search_fixed(lower, upper, f, obj, k, s, node_limit.min(SEARCH_FIRST_NODES), deadline, best.clone());
        if first.exhaustive {
            return first;
        }
        match stream_top_k(lower, upper, f, obj, k, s, deadline, best) {
            Ok(out) => return out,
            Err(_) => {
                // (from what the first search found: its candidates are valid, and its k-th
                // best prunes from the start)
                let mut out = search_fixed(lower, upper, f, obj, k, s, node_limit, deadline, first.best);
                out.listed = false;
                out.nodes += first.nodes;
                return topped_up(lower, upper, f, obj, k, s, out);
            }
        }
    }
    let out = search_fixed(lower, upper, f, obj, k, s, node_limit, deadline, best);
    topped_up(lower, upper, f, obj, k, s, out)
}

/// Whether listing the candidates at `s` ([`stream_top_k`]) is sure to run past
/// [`STREAM_STEPS`]: a quick count ([`crate::count::QUICK_COUNT_SHAPES`], where the trees are
/// shallow) finds more candidates than that (the listing takes a step at least for each).
fn listing_too_long(lower: &ContourTree, upper: &ContourTree, s: usize) -> bool {
    let (m, n) = (lower.len(), upper.len());
    if s > m + n || (m + n - s) % 2 != 0 {
        return false;
    }
    matches!(crate::count::count_within(lower, upper, (m + n - s) / 2, crate::count::QUICK_COUNT_SHAPES),
             Ok(Some(k)) if k > num_bigint::BigUint::from(STREAM_STEPS))
}

/// A search stopped before it found `k` candidates gets the first ones the enumeration lists
/// (within [`STREAM_STEPS`]; not the best, and the outcome stays not exhaustive), so that a
/// caller always has a valid candidate at `s` where one exists.
fn topped_up(lower: &ContourTree, upper: &ContourTree, f: &Features, obj: Objective, k: usize, s: usize,
             mut out: RankOutcome) -> RankOutcome {
    use crate::enumerate::CandidateStream;
    use std::sync::Arc;
    let (m, n) = (lower.len(), upper.len());
    if out.exhaustive || out.best.iter().filter(|r| r.singularities == s).count() >= k || s > m + n || (m + n - s) % 2 != 0 {
        return out;
    }
    let model = Model { f, obj };
    let mut st = CandidateStream::with_blocks(Arc::new(lower.clone()), Arc::new(upper.clone()), (m + n - s) / 2);
    while out.best.len() < k && st.advance_within(STREAM_STEPS) == Some(true) {
        let r = listed(&model, &st, s);
        if out.best.iter().any(|x| x.parts == r.parts && x.e0 == r.e0) {
            continue;
        }
        let pos = out.best.partition_point(|x| x.cmp_rank(&r) == Ordering::Less);
        out.best.insert(pos, r);
    }
    out
}

/// Options of open nodes that workers with nothing else to do have taken (for the tests).
#[cfg(test)]
static OPEN_TAKEN: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Nodes that left out the rest bound with free rows (for the tests).
#[cfg(test)]
static FREE_ROWS_LEFT_OUT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

#[cfg(test)]
thread_local! {
    /// (multiplier, bound) of every root bound `choose_lambda` computes (for the tests)
    static ROOT_BOUNDS: std::cell::RefCell<Vec<(f64, f64)>> = const { std::cell::RefCell::new(Vec::new()) };
    /// (lam, mu) every node's bound without free rows uses, where set (for the tests)
    static FORCE_MULTIPLIERS: std::cell::Cell<Option<(f64, f64)>> = const { std::cell::Cell::new(None) };
    /// (threads, nodes before a node is published) of the searches on several threads, for
    /// any number of contours, where set (for the tests)
    static PARALLEL_TEST: std::cell::Cell<Option<(usize, u64)>> = const { std::cell::Cell::new(None) };
    /// the rule that leaves out the rest bound with free rows (`free_rows_rule`), where set
    static FREE_ROWS_TEST: std::cell::Cell<Option<(u32, u32, u32)>> = const { std::cell::Cell::new(None) };
}

/// The Lagrange multipliers the search tries at its root for the bound without free rows
/// (`Search::choose_lambda`), in the objective's units (a singular point costs 0.6 by default).
const LAMBDAS: [f64; 9] = [0.1, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0];

/// Nodes the search of a nested interspace may take before its candidates are listed instead
/// (see `top_k_fixed`).
pub const SEARCH_FIRST_NODES: u64 = 2_000;

/// The exact search (branch and bound) at `s` singular points.
#[allow(clippy::too_many_arguments)]
fn search_fixed(lower: &ContourTree, upper: &ContourTree, f: &Features, obj: Objective, k: usize, s: usize, node_limit: u64,
                deadline: Option<std::time::Instant>, best: Vec<Ranked>) -> RankOutcome {
    let truth = Model { f, obj };
    // every candidate at s pays w_sing * s: search without it
    let sobj = Objective { w_sing: 0.0, ..obj };
    let offset = obj.w_sing * s as f64;
    let model = Model { f, obj: sobj };
    let (m, n) = (f.m, f.n);
    let mut pair = vec![BIG; m * n];
    for i in 0..m {
        for j in 0..n {
            if f.depth[0][i] % 2 == f.depth[1][j] % 2 {
                pair[i * n + j] = model.part_cost(&[i], &[j]);
            }
        }
    }
    let nn = [(0..m).map(|i| model.nn(0, i)).collect::<Vec<_>>(), (0..n).map(|j| model.nn(1, j)).collect::<Vec<_>>()];
    // An extra contour vanishes (its e0 cost) or joins another of its side in a part, whose
    // joins cost at least half the nearest-neighbour gap of each member of that side.
    // every member of a part pays its own coverage term: at least 1 − (the most the other
    // slice could cover of it). Only contours of the same depth parity cover it: in a part the
    // overlap of two members counts with the sign (−1)^(depth_x + depth_y) (the part's top
    // members have one parity), so the other parity's overlaps only take coverage away.
    let same_parity = |i: usize, j: usize| f.depth[0][i] % 2 == f.depth[1][j] % 2;
    let mut own: [Vec<f64>; 2] = if sobj.kind == ObjectiveKind::Overlap && sobj.w_cover > 0.0 {
        let own = |side: usize, x: usize| sobj.w_cover * model.cover_scale(side, x) * (1.0 - model.most_covered(side, x)).max(0.0);
        [(0..m).map(|i| own(0, i)).collect(), (0..n).map(|j| own(1, j)).collect()]
    } else {
        [vec![0.0; m], vec![0.0; n]]
    };
    // and its drift: at least its least toward a contour of its parity ([`Model::drift`])
    if sobj.kind == ObjectiveKind::Overlap && sobj.w_drift > 0.0 {
        for (side, o) in own.iter_mut().enumerate() {
            for (x, v) in o.iter_mut().enumerate() {
                *v += sobj.w_drift * model.cover_scale(side, x) * f.drift_least[side][x];
            }
        }
    }
    // A part of three or more members pays its distance term w_dist · cross(i*, j*) / h at
    // the pair (i*, j*) of its members nearest each other across the interspace; with that pair
    // as the part's spine (the bound is free to choose the roles), each of the two pays half of
    // it, at least half of its own nearest distance to the other slice's contours of its depth
    // parity. That pair can be taken of one depth parity: a member inside another member of
    // its side (a descendant in the tree) is no nearer the other slice than that one, and the
    // outermost members of a valid part (none of whose ancestors is in the part) all have the
    // depth parity of the part's level in the reduced tree, on both sides. (In the scan of
    // `fold_check`, a contour that maps to reduced node N has an ancestor or itself in block N,
    // by induction on depth; so a member lifted to its block's parent has an ancestor in its
    // block, and an outermost member maps to its own block, whose level has its depth's parity.)
    let spine: [Vec<f64>; 2] = {
        let half = |x: f64| if sobj.kind == ObjectiveKind::Overlap && x.is_finite() { 0.5 * sobj.w_dist * x / f.h } else { 0.0 };
        [
            (0..m).map(|i| own[0][i] + half((0..n).filter(|&j| same_parity(i, j)).map(|j| f.cross[i * n + j]).fold(f64::INFINITY, f64::min))).collect(),
            (0..n).map(|j| own[1][j] + half((0..m).filter(|&i| same_parity(i, j)).map(|i| f.cross[i * n + j]).fold(f64::INFINITY, f64::min))).collect(),
        ]
    };
    // a part of three or more members with spine (i, j), the pair of its outermost members
    // nearest each other across the interspace (of one depth parity, see `spine`), pays at least
    // own(i) + own(j) + w_dist · cross(i, j) / h, and half a join: it has another member on one
    // side, where the minimum spanning tree of the block weighs at least half the sum of its
    // members' nearest-neighbour gaps (each member has a tree edge no shorter than its own;
    // each edge is counted at most twice), the spine's among them (its other members' halves
    // are what an extra pays, `unpaired`)
    let mut fat3 = pair.clone();
    if sobj.kind == ObjectiveKind::Overlap {
        for i in 0..m {
            for j in 0..n {
                if same_parity(i, j) {
                    fat3[i * n + j] = own[0][i] + own[1][j] + sobj.w_dist * f.cross[i * n + j] / f.h
                        + 0.5 * sobj.w_join * nn[0][i].min(nn[1][j]);
                }
            }
        }
    }
    let e0c: [Vec<f64>; 2] = [(0..m).map(|i| model.e0_cost(0, i)).collect(), (0..n).map(|j| model.e0_cost(1, j)).collect()];
    let joinc: [Vec<f64>; 2] = [(0..m).map(|i| 0.5 * sobj.w_join * nn[0][i] + own[0][i]).collect(),
                                (0..n).map(|j| 0.5 * sobj.w_join * nn[1][j] + own[1][j]).collect()];
    let unpaired: [Vec<f64>; 2] = [0, 1].map(|sd| e0c[sd].iter().zip(&joinc[sd]).map(|(a, b)| a.min(*b)).collect());
    let descendants = [lower, upper].map(|t| {
        (0..t.len()).map(|j| {
            let mut out = Vec::new();
            let mut stack: Vec<usize> = t.children(j).to_vec();
            while let Some(x) = stack.pop() {
                out.push(x);
                stack.extend_from_slice(t.children(x));
            }
            out
        }).collect::<Vec<_>>()
    });
    let rank_pos = [lower, upper].map(|t| {
        let mut at = vec![0; t.len()];
        for (k, &j) in t.order().iter().enumerate() {
            at[j] = k;
        }
        at
    });
    let mut order: Vec<(usize, usize)> = lower.order().iter().map(|&j| (0, j)).collect();
    order.extend(upper.order().iter().map(|&j| (1, j)));
    let mut search = Search {
        model,
        truth,
        offset,
        trees: [lower, upper],
        k: k.max(1),
        s,
        node_limit,
        deadline,
        ticks: 0,
        nodes: 0,
        leaves: 0,
        stopped: false,
        order,
        state: [vec![None; m], vec![None; n]],
        parts: Vec::new(),
        cost: 0.0,
        s_used: 0,
        pair,
        fat3,
        lam: 0.0,
        multipliers: Default::default(),
        e0c,
        joinc,
        unpaired,
        own,
        spine,
        nn,
        best,
        descendants,
        rank_pos,
        block_ctx: None,
        rmap: Default::default(),
        qpar: Default::default(),
        parent_part: Default::default(),
        below_parts: Default::default(),
        pools: Default::default(),
        spare_members: Vec::new(),
        allow: Default::default(),
        critical: Default::default(),
        allow_ready: false,
        pair_ok: vec![true; m * n],
        scratch: Default::default(),
        spare: Default::default(),
        reach_buf: Default::default(),
        spare_options: Default::default(),
        level: 0,
        warm: Default::default(),
        part_memo: PartMemo::new(m, n),
        shared: None,
        nodes_told: 0,
        parallel_after: parallel_after_nodes(),
        kth_seen: std::cell::Cell::new(f64::INFINITY),
        free_rows_bound: Default::default(),
    };
    if k == 0 {
        return RankOutcome { best: search.best, exhaustive: true, nodes: 0, leaves: 0, listed: false };
    }
    search.choose_lambda();
    let workers = search_threads();
    if workers < 2 || m + n < parallel_contours() || node_limit <= search.parallel_after {
        search.dfs(0);
        return RankOutcome { best: search.best, exhaustive: !search.stopped, nodes: search.nodes, leaves: search.leaves, listed: false };
    }
    let best = std::mem::take(&mut search.best);
    let kth = Search::kth_of(&best, search.k, search.offset);
    let shared = std::sync::Arc::new(Shared::new(best, kth, workers));
    let helpers: Vec<Search> = (1..workers).map(|_| search.worker(node_limit, shared.clone())).collect();
    search.shared = Some(shared.clone());
    search.see_kth();
    let outs: Vec<(u64, u64, bool)> = std::thread::scope(|scope| {
        let handles: Vec<_> = helpers.into_iter().map(|mut w| {
            scope.spawn(move || {
                w.help();
                (w.nodes, w.leaves, w.stopped)
            })
        }).collect();
        let ending = Ending(&shared);
        search.dfs(0);
        drop(ending);
        search.help(); // (then the options the others opened; the search ends when no worker is busy)
        // (a worker that panicked is a bug; its panic goes on to the caller, as on one thread)
        handles.into_iter().map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
    });
    let best = std::mem::take(&mut *shared.best.lock().unwrap_or_else(|e| e.into_inner()));
    RankOutcome {
        best,
        exhaustive: !search.stopped && outs.iter().all(|o| !o.2),
        nodes: search.nodes + outs.iter().map(|o| o.0).sum::<u64>(),
        leaves: search.leaves + outs.iter().map(|o| o.1).sum::<u64>(),
        listed: false,
    }
}

/// The fewest contours (both slices) of a search that may run on several threads.
pub const PARALLEL_CONTOURS: usize = 10;

/// Nodes a search takes on one thread before the other workers join it (see [`Shared`]): none.
/// Workers that join at once take the root's other options while the first one dives, and
/// the candidates they find there tighten the k-th best that all prune by: on the benchmark's
/// families (`ranking_families`, 12 against 12) the searches take more nodes in all than
/// where the others joined after 3,000 nodes (a worker then deep in the root's first option),
/// and less time (mixed: a 20% shorter total, the longest 180 against 200 ms).
pub const PARALLEL_AFTER_NODES: u64 = 0;

/// The threads a long search runs on: rayon's (`RAYON_NUM_THREADS`, else the machine's
/// cores), at most [`MAX_SEARCH_THREADS`].
fn search_threads() -> usize {
    #[cfg(test)]
    {
        if FORCE_MULTIPLIERS.with(|f| f.get()).is_some() {
            return 1; // (the multipliers forced are the calling thread's)
        }
        if let Some((t, _)) = PARALLEL_TEST.with(|c| c.get()) {
            return t;
        }
    }
    rayon::current_num_threads().clamp(1, MAX_SEARCH_THREADS)
}

/// [`PARALLEL_AFTER_NODES`] (fewer in tests).
fn parallel_after_nodes() -> u64 {
    #[cfg(test)]
    if let Some((_, a)) = PARALLEL_TEST.with(|c| c.get()) {
        return a;
    }
    PARALLEL_AFTER_NODES
}

/// [`PARALLEL_CONTOURS`] (none in tests).
fn parallel_contours() -> usize {
    #[cfg(test)]
    if PARALLEL_TEST.with(|c| c.get()).is_some() {
        return 0;
    }
    PARALLEL_CONTOURS
}

/// The most threads one search runs on.
pub const MAX_SEARCH_THREADS: usize = 8;

/// The enumeration's current candidate (at `s` singular points), scored.
fn listed(model: &Model, st: &crate::enumerate::CandidateStream, s: usize) -> Ranked {
    let c = st.current();
    let lb = c.lower.blocks();
    let ub = c.upper.blocks();
    let mut parts: Vec<(Vec<usize>, Vec<usize>)> =
        lb.iter().enumerate().map(|(b, a)| (a.clone(), ub[c.matching[b] as usize].clone())).collect();
    parts.sort();
    let e0 = [c.lower.e0(), c.upper.e0()];
    Ranked { cost: canonical_cost(model, &parts, &e0), singularities: s, parts, e0 }
}

/// How much work (see [`crate::enumerate::CandidateStream::steps`]) the listing of every
/// candidate of a nested interspace may take before the search takes over.
pub const STREAM_STEPS: u64 = 20_000;

/// The `k` best candidates at `s` by listing every candidate (with those of `best`, found at
/// other numbers of singular points), when that takes at most [`STREAM_STEPS`]; else
/// (or at the deadline) `best` back unchanged.
#[allow(clippy::too_many_arguments)]
fn stream_top_k(lower: &ContourTree, upper: &ContourTree, f: &Features, obj: Objective, k: usize, s: usize,
                deadline: Option<std::time::Instant>, best: Vec<Ranked>) -> std::result::Result<RankOutcome, Vec<Ranked>> {
    use crate::enumerate::CandidateStream;
    use std::sync::Arc;
    let (m, n) = (lower.len(), upper.len());
    if s > m + n || (m + n - s) % 2 != 0 {
        return Ok(RankOutcome { best, exhaustive: true, nodes: 0, leaves: 0, listed: true });
    }
    let model = Model { f, obj };
    let mut st = CandidateStream::with_blocks(Arc::new(lower.clone()), Arc::new(upper.clone()), (m + n - s) / 2);
    let mut out = best.clone();
    let mut leaves = 0u64;
    loop {
        match st.advance_within(STREAM_STEPS) {
            None => return Err(best),
            Some(false) => break,
            Some(true) => {}
        }
        leaves += 1;
        if leaves & 255 == 0 && deadline.is_some_and(|d| std::time::Instant::now() >= d) {
            return Err(best);
        }
        let r = listed(&model, &st, s);
        let pos = out.partition_point(|x| x.cmp_rank(&r) == Ordering::Less);
        if pos < k {
            out.insert(pos, r);
            out.truncate(k);
        }
    }
    Ok(RankOutcome { best: out, exhaustive: true, nodes: st.steps(), leaves, listed: true })
}

/// Every candidate ranked by brute force (for tests): enumerates all candidates at `s` (or at
/// every feasible number) and sorts them.
pub fn brute_force(lower: &ContourTree, upper: &ContourTree, f: &Features, obj: Objective, s: Option<usize>) -> Result<Vec<Ranked>> {
    use crate::enumerate::CandidateStream;
    use std::sync::Arc;
    let model = Model { f, obj };
    let (lt, ut) = (Arc::new(lower.clone()), Arc::new(upper.clone()));
    let values: Vec<usize> = match s {
        Some(s) => vec![s],
        None => crate::count::census(lower, upper)?.keys().copied().collect(),
    };
    let mut out = Vec::new();
    for s in values {
        let mut st = CandidateStream::new(lt.clone(), ut.clone(), Some(s))?;
        while st.advance() {
            out.push(listed(&model, &st, s));
        }
    }
    out.sort_by(|a, b| a.cmp_rank(b));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(cx: f64, cy: f64, r: f64) -> Vec<Pt> {
        (0..24).map(|k| {
            let t = k as f64 / 24.0 * std::f64::consts::TAU;
            [cx + r * t.cos(), cy + r * t.sin()]
        }).collect()
    }

    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A random slice on a grid of cells: outer circles, some with a hole, some holes with an island.
    fn slice(rng: &mut Rng, cells: usize, jitter: f64) -> (Vec<Vec<Pt>>, Vec<i64>) {
        let mut cs = Vec::new();
        let mut parents = Vec::new();
        for c in 0..cells {
            if rng.next() < 0.2 {
                continue;
            }
            let (cx, cy) = ((c % 3) as f64 * 10.0 + jitter * (rng.next() - 0.5), (c / 3) as f64 * 10.0 + jitter * (rng.next() - 0.5));
            let r = 3.0 + rng.next();
            cs.push(circle(cx, cy, r));
            parents.push(-1);
            let outer = cs.len() as i64 - 1;
            if rng.next() < 0.3 {
                cs.push(circle(cx, cy, r * 0.5));
                parents.push(outer);
                if rng.next() < 0.3 {
                    cs.push(circle(cx, cy, r * 0.2));
                    parents.push(cs.len() as i64 - 2);
                }
            }
        }
        (cs, parents)
    }

    /// As [`slice`], with radii from 0.5 to 4.5 (mostly small) and larger offsets: areas that
    /// differ, pairs that do not overlap (the pair costs dear, parts of three or more cheap).
    fn slice_mixed(rng: &mut Rng, cells: usize) -> (Vec<Vec<Pt>>, Vec<i64>) {
        let mut cs = Vec::new();
        let mut parents = Vec::new();
        for c in 0..cells {
            if rng.next() < 0.2 {
                continue;
            }
            let r = 0.5 + 4.0 * rng.next().powi(2);
            let room = 2.0 * (5.0 - r - 0.25);
            let (cx, cy) = ((c % 3) as f64 * 10.0 + room * (rng.next() - 0.5), (c / 3) as f64 * 10.0 + room * (rng.next() - 0.5));
            cs.push(circle(cx, cy, r));
            parents.push(-1);
            if rng.next() < 0.15 {
                cs.push(circle(cx, cy, r * 0.5));
                parents.push(cs.len() as i64 - 2);
            }
        }
        (cs, parents)
    }

    #[test]
    fn the_part_memo_gives_back_what_it_was_given() {
        let mut rng = Rng(99);
        let keys: Vec<u64> = (0..5000).map(|_| 1 + (rng.next() * 1e15) as u64).collect();
        let (mut narrow, mut wide) = (Slots::<u64>::default(), Slots::<u128>::default());
        for (k, &key) in keys.iter().enumerate() {
            if narrow.get(key).is_none() {
                narrow.insert(key, k as f64);
                wide.insert(key as u128 | (key as u128) << 64, k as f64);
            }
        }
        assert!(narrow.slots.len() >= 2 * narrow.len && narrow.len >= 4990);
        for (k, &key) in keys.iter().enumerate() {
            let first = keys.iter().position(|&x| x == key).unwrap() as f64;
            assert_eq!(narrow.get(key), Some(first), "key {k}");
            assert_eq!(wide.get(key as u128 | (key as u128) << 64), Some(first), "key {k}");
        }
        assert_eq!(narrow.get(3), None);
        assert_eq!(wide.get(3), None);
        assert!(matches!(PartMemo::new(32, 32), Some(PartMemo::Narrow(_))));
        assert!(matches!(PartMemo::new(33, 2), Some(PartMemo::Wide(_))));
        assert!(PartMemo::new(65, 2).is_none());
    }

    #[test]
    fn a_listing_is_skipped_only_where_it_would_run_past_its_steps() {
        // 12 contours with holes a side: 186,278,400 candidates at s = 6, counted quickly (the
        // listing would stop at its steps); one or two contours with a hole: few candidates
        let holes = ContourTree::from_parents(&[-1, 0, -1, 2, -1, 4, -1, -1, 7, -1, -1, 10]).unwrap();
        let cs: Vec<Vec<Pt>> = (0..12).map(|k| circle(10.0 * (k / 2) as f64, 0.0, if k % 2 == 0 { 4.0 } else { 2.0 })).collect();
        let parents: Vec<i64> = (0..12).map(|k| holes.parent(k).map_or(-1, |p| p as i64)).collect();
        assert_eq!(parents, [-1, 0, -1, 2, -1, 4, -1, -1, 7, -1, -1, 10]);
        let f = Features::new(&cs, &holes, &cs, &holes, 2.0).unwrap();
        assert!(listing_too_long(&holes, &holes, 6));
        assert!(stream_top_k(&holes, &holes, &f, Objective::overlap(), 20, 6, None, Vec::new()).is_err());
        let small = ContourTree::from_parents(&[-1, 0, -1]).unwrap();
        let sc = vec![circle(0.0, 0.0, 4.0), circle(0.0, 0.0, 2.0), circle(10.0, 0.0, 3.0)];
        let fs = Features::new(&sc, &small, &sc, &small, 2.0).unwrap();
        for s in [0, 2, 4, 6] {
            assert!(!listing_too_long(&small, &small, s));
            assert!(stream_top_k(&small, &small, &fs, Objective::overlap(), 20, s, None, Vec::new()).is_ok());
        }
        // (infeasible numbers: never skipped)
        assert!(!listing_too_long(&small, &small, 1) && !listing_too_long(&small, &small, 7));
    }

    fn check(seed: u64, cells: usize, obj: Objective, s_fixed: bool) {
        check_at(seed, cells, obj, s_fixed.then_some(0));
    }

    /// [`check`] at `s_more` singular points above the minimum (None: every feasible number);
    /// false where the case was left out (no candidate at that number, or too many to list).
    fn check_at(seed: u64, cells: usize, obj: Objective, s_more: Option<usize>) -> bool {
        check_on(seed, cells, obj, s_more, false)
    }

    /// [`check_at`] on [`slice_mixed`]'s slices where `mixed`.
    fn check_on(seed: u64, cells: usize, obj: Objective, s_more: Option<usize>, mixed: bool) -> bool {
        let mut rng = Rng(seed | 1);
        let draw = |rng: &mut Rng| if mixed { slice_mixed(rng, cells) } else { slice(rng, cells, 2.0) };
        let (lc, lp) = draw(&mut rng);
        let (uc, up) = draw(&mut rng);
        let (lt, ut) = (ContourTree::from_parents(&lp).unwrap(), ContourTree::from_parents(&up).unwrap());
        let mut f = Features::new(&lc, &lt, &uc, &ut, 2.0).unwrap();
        if seed % 2 == 1 {
            // continuation scores (the default objective charges them to vanishing contours)
            let (cl, cu) = ((0..lc.len()).map(|_| rng.next()).collect(), (0..uc.len()).map(|_| rng.next()).collect());
            f = f.with_continuation(cl, cu).unwrap();
        }
        if seed % 3 != 0 {
            // drifts (the default objective charges them to matched parts), some exactly 0 or 1
            let mut draw = |k: usize| (0..k).map(|_| { let x = rng.next(); if x < 0.2 { 0.0 } else if x > 0.9 { 1.0 } else { x } }).collect::<Vec<_>>();
            let (dl, du) = (draw(lc.len() * uc.len()), draw(uc.len() * lc.len()));
            f = f.with_drift(dl, du).unwrap();
        }
        let s = s_more.map(|d| crate::count::min_singularities(&lt, &ut).unwrap() + d);
        if s.is_some_and(|s| s > lc.len() + uc.len()) {
            return false;
        }
        let total: u64 = match s {
            Some(s) => match crate::count::count(&lt, &ut, Some(s)) {
                Ok(c) => c.try_into().unwrap_or(u64::MAX),
                Err(_) => return false, // (no candidate at s)
            },
            None => crate::count::census(&lt, &ut).unwrap().values().map(|v| u64::try_from(v.clone()).unwrap()).sum(),
        };
        if total > 300_000 || total == 0 {
            return false;
        }
        let brute = brute_force(&lt, &ut, &f, obj, s).unwrap();
        let k = 10.min(brute.len());
        // the search alone (its fold checks on nested slices), and as shipped (which lists the
        // candidates of nested slices instead)
        let searched = top_k_with(&lt, &ut, &f, obj, k, s, u64::MAX, None, false);
        let got = top_k(&lt, &ut, &f, obj, k, s, u64::MAX);
        assert!(got.exhaustive && searched.exhaustive);
        assert_eq!(searched.best, got.best, "seed {seed}");
        if got.best.len() != k {
            eprintln!("obj {:?} s {:?} lp {:?} up {:?}", obj.kind, s, lp, up);
            for b in brute.iter().take(k) { eprintln!("brute {:.4} {:?} {:?}", b.cost, b.parts, b.e0); }
            for b in got.best.iter() { eprintln!("got   {:.4} {:?} {:?}", b.cost, b.parts, b.e0); }
        }
        assert_eq!(got.best.len(), k, "seed {seed}");
        for (a, b) in got.best.iter().zip(&brute) {
            assert!((a.cost - b.cost).abs() < 1e-9, "seed {seed}: {} vs {}", a.cost, b.cost);
            assert_eq!(a.parts, b.parts, "seed {seed} (cost {})", a.cost);
            assert_eq!(a.e0, b.e0, "seed {seed}");
        }
        true
    }

    #[test]
    fn continuation_scores_follow_the_motion() {
        let sq = |x: f64, y: f64, a: f64| vec![[x, y], [x + a, y], [x + a, y + a], [x, y + a]];
        // a square moving 2 a slice lands inside the next slice's square
        let s = continuation_scores(&[sq(0.0, 0.0, 4.0)], &[1], &[sq(2.0, 0.0, 4.0)], &[1], &[sq(4.0, 0.0, 4.0)], &[1]).unwrap();
        assert_eq!(s, vec![1.0]);
        // the next slice's square lies off the path: exp(-d / r) with d the gap to it
        let s = continuation_scores(&[sq(0.0, 0.0, 4.0)], &[1], &[sq(2.0, 0.0, 4.0)], &[1], &[sq(4.0, 10.0, 4.0)], &[1]).unwrap();
        let (d, r) = (10.0 - 2.0, (16.0 / std::f64::consts::PI).sqrt()); // from (6, 2) up to y = 10
        assert!((s[0] - (-d / r).exp()).abs() < 1e-12, "{s:?}");
        // nothing beyond within two radii: no continuation; a hole does not continue an outer
        // contour, nor land on one
        let far = continuation_scores(&[sq(40.0, 0.0, 4.0)], &[1], &[sq(2.0, 0.0, 4.0)], &[1], &[sq(4.0, 0.0, 4.0)], &[1]).unwrap();
        assert_eq!(far, vec![0.0]);
        let hole = continuation_scores(&[sq(0.0, 0.0, 4.0)], &[2], &[sq(2.0, 0.0, 4.0)], &[1], &[sq(4.0, 0.0, 4.0)], &[1]).unwrap();
        assert_eq!(hole, vec![0.0]);
        let lands_on_hole = continuation_scores(&[sq(0.0, 0.0, 4.0)], &[1], &[sq(2.0, 0.0, 4.0)], &[1], &[sq(4.0, 0.0, 4.0)], &[2]).unwrap();
        assert_eq!(lands_on_hole, vec![0.0]);
        // of two contours beyond that overlap it, the larger overlap is the one it continues
        let two = continuation_scores(&[sq(-1.0, 0.0, 4.0), sq(3.5, 0.0, 1.0)], &[1, 1], &[sq(2.0, 0.0, 4.0)], &[1],
                                      &[sq(5.0, 0.0, 4.0)], &[1]).unwrap();
        assert_eq!(two, vec![1.0]);
        assert!(continuation_scores(&[], &[1], &[], &[], &[], &[]).is_err());
    }

    #[test]
    fn a_vanishing_contour_pays_its_continuation() {
        let (lc, uc) = (vec![circle(0.0, 0.0, 3.0), circle(20.0, 0.0, 3.0)], vec![circle(0.0, 0.0, 3.0)]);
        let (lt, ut) = (ContourTree::from_parents(&[-1, -1]).unwrap(), ContourTree::from_parents(&[-1]).unwrap());
        let base = Features::new(&lc, &lt, &uc, &ut, 2.0).unwrap();
        let with = base.clone().with_continuation(vec![0.0, 0.75], vec![0.0]).unwrap();
        let obj = Objective { w_cont: 1.0, ..Objective::overlap() };
        let (a, b) = (top_k(&lt, &ut, &base, obj, 1, None, u64::MAX), top_k(&lt, &ut, &with, obj, 1, None, u64::MAX));
        assert_eq!(a.best[0].e0, [vec![1], vec![]]);
        assert_eq!(b.best[0].e0, a.best[0].e0);
        // (radius 3 against the spacing 2: its full weight, cover_radius 1)
        assert!((b.best[0].cost - a.best[0].cost - obj.w_cont * 0.75).abs() < 1e-12);
        // a speck small against the spacing pays in proportion to its radius (r / (κ h))
        let specks = (vec![circle(0.0, 0.0, 3.0), circle(20.0, 0.0, 0.5)], vec![circle(0.0, 0.0, 3.0)]);
        let f0 = Features::new(&specks.0, &lt, &specks.1, &ut, 2.0).unwrap();
        let f1 = f0.clone().with_continuation(vec![0.0, 0.75], vec![0.0]).unwrap();
        let m0 = Model { f: &f0, obj };
        let m1 = Model { f: &f1, obj };
        let scale = m0.cover_scale(0, 1);
        assert!(scale < 0.3);
        assert!((m1.e0_cost(0, 1) - m0.e0_cost(0, 1) - 0.75 * scale).abs() < 1e-12);
        assert!(base.clone().with_continuation(vec![0.0], vec![0.0]).is_err());
        assert!(base.with_continuation(vec![0.0, 1.5], vec![0.0]).is_err());
    }

    #[test]
    fn a_matched_part_pays_its_area_change() {
        // lower: two circles of radius 3 side by side; upper: one circle of radius 3√2 over
        // them (the two areas' sum) and one of radius 1 far off
        let r2 = 3.0 * std::f64::consts::SQRT_2;
        let lc = vec![circle(-4.0, 0.0, 3.0), circle(4.0, 0.0, 3.0)];
        let uc = vec![circle(0.0, 0.0, r2), circle(40.0, 0.0, 1.0)];
        let (lt, ut) = (ContourTree::from_parents(&[-1, -1]).unwrap(), ContourTree::from_parents(&[-1, -1]).unwrap());
        let f = Features::new(&lc, &lt, &uc, &ut, 2.0).unwrap();
        let on = Objective { w_area: 1.0, ..Objective::overlap() };
        let (m0, m1) = (Model { f: &f, obj: Objective { w_area: 0.0, ..on } }, Model { f: &f, obj: on });
        let d = |a: &[usize], b: &[usize]| m1.part_cost(a, b) - m0.part_cost(a, b);
        // the merge keeps the area (the polygons' areas, within their discretisation)
        assert!(d(&[0, 1], &[0]).abs() < 1e-2);
        // one circle alone under the large one: |ln(a / b)| = ln 2, at full scale (radius 3 > h)
        assert!((d(&[0], &[0]) - (f.area[1][0] / f.area[0][0]).ln()).abs() < 1e-12);
        assert!((d(&[0], &[0]) - std::f64::consts::LN_2).abs() < 1e-2);
        // the small circle (radius 1 against the spacing 2): its ratio counts half
        let want = 0.5 * (f.area[0][0] / f.area[1][1]).ln();
        assert!((d(&[0], &[1]) - want).abs() < 1e-2 * want);
        // never negative, 0 where a block has no area
        assert_eq!(m1.area_change(0.0, 3.0), 0.0);
        assert!(m1.area_change(5.0, 3.0) > 0.0 && (m1.area_change(5.0, 3.0) - m1.area_change(3.0, 5.0)).abs() < 1e-15);
        // the exact search agrees with brute force with the term on
        let brute = brute_force(&lt, &ut, &f, on, None).unwrap();
        let got = top_k(&lt, &ut, &f, on, brute.len(), None, u64::MAX);
        assert_eq!(got.best.len(), brute.len());
        for (a, b) in got.best.iter().zip(&brute) {
            assert!((a.cost - b.cost).abs() < 1e-9);
        }
    }

    #[test]
    fn a_matched_part_pays_its_members_least_drifts() {
        // lower: an outer circle (0) with a hole (1); upper: an outer circle (0) with a hole (1),
        // and another outer circle (2) beside them
        let lc = vec![circle(0.0, 0.0, 4.0), circle(0.0, 0.0, 2.0)];
        let uc = vec![circle(0.0, 0.0, 4.0), circle(0.0, 0.0, 2.0), circle(20.0, 0.0, 4.0)];
        let (lt, ut) = (ContourTree::from_parents(&[-1, 0]).unwrap(), ContourTree::from_parents(&[-1, 0, -1]).unwrap());
        let base = Features::new(&lc, &lt, &uc, &ut, 2.0).unwrap();
        // drift[0][i * 3 + j] (lower i toward upper j), drift[1][j * 2 + i]
        let dl = vec![0.1, 0.0, 0.7, 0.0, 0.3, 0.0];
        let du = vec![0.2, 0.0, 0.0, 0.4, 0.9, 0.0];
        let f = base.clone().with_drift(dl, du).unwrap();
        // least toward the other slice's contours of one's parity (0 without one)
        assert_eq!(f.drift_least, [vec![0.1, 0.3], vec![0.2, 0.4, 0.9]]);
        let obj = Objective { w_drift: 1.0, ..Objective::overlap() };
        let (m0, m1) = (Model { f: &base, obj }, Model { f: &f, obj });
        let s = |side: usize, x: usize| m0.cover_scale(side, x);
        // both blocks whole: each member its least toward the other block's members of its parity
        let d = m1.part_cost(&[0, 1], &[0, 1]) - m0.part_cost(&[0, 1], &[0, 1]);
        assert!((d - (0.1 * s(0, 0) + 0.3 * s(0, 1) + 0.2 * s(1, 0) + 0.4 * s(1, 1))).abs() < 1e-12);
        assert!((m1.drift(&[0, 1], &[0, 1]) - d).abs() < 1e-12);
        // the hole matched into a part whose upper block has no hole pays its least (0.3)
        let d = m1.drift(&[0, 1], &[2]);
        assert!((d - (0.7 * s(0, 0) + 0.3 * s(0, 1) + 0.9 * s(1, 2))).abs() < 1e-12);
        // the exact search agrees with brute force with the drift on
        let brute = brute_force(&lt, &ut, &f, obj, None).unwrap();
        let got = top_k(&lt, &ut, &f, obj, 10.min(brute.len()), None, u64::MAX);
        for (a, b) in got.best.iter().zip(&brute) {
            assert!((a.cost - b.cost).abs() < 1e-9);
        }
        assert!(base.clone().with_drift(vec![0.0; 5], vec![0.0; 6]).is_err());
        assert!(base.with_drift(vec![0.0, 0.0, 0.0, 0.0, 0.0, 1.5], vec![0.0; 6]).is_err());
    }

    /// Brute-force optimum of a small assignment.
    fn assignment_by_permutations(n: usize, c: &[f64]) -> f64 {
        fn go(row: usize, n: usize, c: &[f64], used: &mut Vec<bool>) -> f64 {
            if row == n {
                return 0.0;
            }
            let mut best = f64::INFINITY;
            for j in 0..n {
                if !used[j] {
                    used[j] = true;
                    best = best.min(c[row * n + j] + go(row + 1, n, c, used));
                    used[j] = false;
                }
            }
            best
        }
        go(0, n, c, &mut vec![false; n])
    }

    #[test]
    fn a_resumed_assignment_is_optimal_with_feasible_potentials() {
        // a child's problem: the parent's without some rows and columns, some entries raised
        // (a pair no longer allowed); resumed from the parent's solution, it must find the
        // optimum, with potentials feasible and summing to it
        let mut rng = Rng(0x5eed_1234_9876_abcd);
        let mut stopped = 0;
        for case in 0..300 {
            let n = 2 + case % 6;
            let c: Vec<f64> = (0..n * n).map(|_| (10.0 * rng.next()).floor() + if rng.next() < 0.1 { BIG } else { 0.0 }).collect();
            let mut parent = Hungarian::default();
            let h = parent.solve(n, &c);
            if h >= BIG {
                continue;
            }
            let rows: Vec<usize> = (0..n).filter(|_| rng.next() < 0.7).collect();
            let cols: Vec<usize> = (0..n).filter(|_| rng.next() < 0.7).take(rows.len()).collect();
            let rows = &rows[..cols.len()];
            let k = rows.len();
            let mut sub: Vec<f64> = rows.iter().flat_map(|&i| cols.iter().map(move |&j| (i, j))).map(|(i, j)| c[i * n + j]).collect();
            for x in sub.iter_mut() {
                if rng.next() < 0.1 {
                    *x += 5.0;
                }
            }
            let mut child = Hungarian { u: vec![0.0], v: vec![0.0], p: vec![0], ..Default::default() };
            child.u.extend(rows.iter().map(|&i| parent.u[1 + i]));
            child.v.extend(cols.iter().map(|&j| parent.v[1 + j]));
            child.p.extend(cols.iter().map(|&j| rows.iter().position(|&i| i + 1 == parent.p[1 + j]).map_or(0, |a| a + 1)));
            // (stopped above a threshold: a lower bound of the optimum above the threshold, or
            // the optimum)
            let mut early = Hungarian { u: child.u.clone(), v: child.v.clone(), p: child.p.clone(), ..Default::default() };
            let (got, whole) = child.resume(k, &sub, f64::INFINITY);
            assert!(whole);
            let want = assignment_by_permutations(k, &sub);
            let stop = want - 1.0 - 3.0 * rng.next();
            let (part, done) = early.resume(k, &sub, stop);
            if want >= BIG {
                assert!(got >= BIG, "case {case}: {got} for an infeasible child");
                continue;
            }
            assert!(part <= want + 1e-9 && (done || part > stop), "case {case}: stopped at {part}, optimum {want}, stop {stop}");
            if done {
                assert!((part - want).abs() < 1e-9);
            } else {
                stopped += 1;
            }
            assert!((got - want).abs() < 1e-9, "case {case}: resumed {got}, optimum {want}");
            for a in 0..k {
                for b in 0..k {
                    assert!(child.u[1 + a] + child.v[1 + b] <= sub[a * k + b] + 1e-9, "case {case}: infeasible potentials");
                }
            }
            let mut cold = Hungarian::default();
            assert!((cold.solve(k, &sub) - want).abs() < 1e-9);
        }
        assert!(stopped >= 20, "only {stopped} resumed assignments stopped early");
    }

    #[test]
    fn top_k_equals_brute_force() {
        for seed in 1..40u64 {
            for obj in [Objective::overlap(), Objective::paper()] {
                check(seed * 7919, 4, obj, true);
                check(seed * 7919, 4, obj, false);
            }
        }
        for seed in 1..10u64 {
            check(seed * 104729, 6, Objective::overlap(), true);
        }
    }

    #[test]
    fn top_k_equals_brute_force_with_parts_of_three_or_more() {
        // above the least number of singular points the bound without free rows counts parts of
        // three or more (its Lagrange multiplier, `choose_lambda`); a heavy area change makes
        // the pairs dear and such parts the best
        let heavy = Objective { w_area: 3.0, ..Objective::overlap() };
        let mut ran = 0;
        // every root bound of every multiplier is at most the best candidate's cost (without
        // the singular points' constant cost, as the search counts it), and some multipliers
        // other than 0 do raise it
        let mut raised = 0;
        for seed in 1..40u64 {
            let mut rng = Rng(seed * 977 | 1);
            let (lc, lp) = slice_mixed(&mut rng, 6);
            let (uc, up) = slice_mixed(&mut rng, 6);
            let (lt, ut) = (ContourTree::from_parents(&lp).unwrap(), ContourTree::from_parents(&up).unwrap());
            let f = Features::new(&lc, &lt, &uc, &ut, 2.0).unwrap();
            let s = crate::count::min_singularities(&lt, &ut).unwrap() + 2;
            if !matches!(crate::count::count(&lt, &ut, Some(s)), Ok(c) if c > 0u32.into() && c < 300_000u32.into()) {
                continue;
            }
            for obj in [Objective::overlap(), heavy] {
                ROOT_BOUNDS.with(|r| r.borrow_mut().clear());
                let got = top_k(&lt, &ut, &f, obj, 1, Some(s), u64::MAX);
                let best = brute_force(&lt, &ut, &f, obj, Some(s)).unwrap()[0].cost - obj.w_sing * s as f64;
                assert!((got.best[0].cost - obj.w_sing * s as f64 - best).abs() < 1e-9);
                let bounds = ROOT_BOUNDS.with(|r| r.borrow().clone());
                for &(lam, h) in &bounds {
                    assert!(h <= best + 1e-9, "seed {seed}: the root bound at multiplier {lam} is {h}, above the best {best}");
                }
                let at0 = bounds.iter().find(|b| b.0 == 0.0).map_or(f64::INFINITY, |b| b.1);
                raised += bounds.iter().any(|b| b.1 > at0 + 1e-6) as usize;
            }
        }
        assert!(raised >= 5, "a multiplier raised the root bound in only {raised} cases");
        // any multipliers ≥ 0 at every node keep the search exact
        for (lam, mu) in [(0.0, 1.0), (2.0, 0.5), (0.5, 3.0)] {
            FORCE_MULTIPLIERS.with(|f| f.set(Some((lam, mu))));
            for seed in 1..12u64 {
                for more in [1, 2] {
                    ran += check_on(seed * 7253, 5, heavy, Some(more), true) as usize;
                }
            }
            FORCE_MULTIPLIERS.with(|f| f.set(None));
        }
        for seed in 1..30u64 {
            for obj in [Objective::overlap(), heavy] {
                for more in [1, 2, 3] {
                    ran += check_at(seed * 6151, 4, obj, Some(more)) as usize;
                    ran += check_on(seed * 7253, 5, obj, Some(more), true) as usize;
                }
            }
        }
        assert!(ran >= 100, "only {ran} cases had candidates to compare");
    }

    #[test]
    fn top_k_equals_brute_force_on_nested_slices() {
        let checked = check_nested(1..150, Objective::overlap());
        assert!(checked >= 60, "only {checked} interspaces checked");
    }

    /// Compares the search with brute force on nested slices of `seeds` of at most 12 contours
    /// in all; returns how many were compared.
    fn check_nested(seeds: std::ops::Range<u64>, obj: Objective) -> usize {
        // more holes and islands than `slice` makes: most cuts of the search are its fold checks
        let mut checked = 0;
        for seed in seeds {
            let mut rng = Rng(seed * 6151 | 1);
            let tree = |rng: &mut Rng| {
                let mut cs = Vec::new();
                let mut parents: Vec<i64> = Vec::new();
                let groups = 1 + (rng.next() * 3.0) as usize;
                for c in 0..groups {
                    let rings = 1 + (rng.next() * 4.0) as usize;
                    let (cx, cy) = (c as f64 * 30.0 + 8.0 * rng.next(), 8.0 * rng.next());
                    for r in 0..rings {
                        cs.push(circle(cx, cy, 12.0 - 2.5 * r as f64 + rng.next()));
                        parents.push(if r == 0 { -1 } else { cs.len() as i64 - 2 });
                    }
                    if rings >= 2 && rng.next() < 0.4 {
                        // a second hole (or island) beside the innermost ring, inside the one before
                        let r = 12.0 - 2.5 * (rings - 1) as f64;
                        cs.push(circle(cx + r + 0.5 * 2.5, cy, 0.4));
                        parents.push(parents[cs.len() - 2]);
                    }
                }
                (cs, parents)
            };
            let (lc, lp) = tree(&mut rng);
            let (uc, up) = tree(&mut rng);
            if lc.len() + uc.len() > 12 {
                continue; // (brute force takes too long)
            }
            checked += 1;
            let (lt, ut) = (ContourTree::from_parents(&lp).unwrap(), ContourTree::from_parents(&up).unwrap());
            let f = Features::new(&lc, &lt, &uc, &ut, 3.0).unwrap();
            let smin = crate::count::min_singularities(&lt, &ut).unwrap();
            for s in [smin, smin + 2, smin + 4] {
                if s > lc.len() + uc.len() {
                    continue;
                }
                let brute = brute_force(&lt, &ut, &f, obj, Some(s)).unwrap();
                let k = 20.min(brute.len());
                for stream in [false, true] {
                    let got = top_k_with(&lt, &ut, &f, obj, k, Some(s), u64::MAX, None, stream);
                    assert!(got.exhaustive);
                    assert_eq!(got.best.len(), k, "seed {seed} s {s} stream {stream}");
                    for (a, b) in got.best.iter().zip(&brute) {
                        assert!((a.cost - b.cost).abs() < 1e-9 && a.parts == b.parts && a.e0 == b.e0,
                                "seed {seed} s {s} stream {stream}: {:?} vs {:?}", a, b);
                    }
                }
            }
        }
        checked
    }

    #[test]
    fn a_search_on_several_threads_equals_brute_force() {
        // every node published as soon as a worker waits (after 1 or 5 nodes), on 2 to 4 threads:
        // the workers' top k is exactly the brute force's
        let heavy = Objective { w_area: 3.0, ..Objective::overlap() };
        let mut ran = 0;
        let taken = OPEN_TAKEN.load(std::sync::atomic::Ordering::Relaxed);
        for (threads, after) in [(2, 1), (3, 5), (4, 1)] {
            PARALLEL_TEST.with(|c| c.set(Some((threads, after))));
            for seed in 1..12u64 {
                for obj in [Objective::overlap(), heavy] {
                    for more in [1, 2] {
                        ran += check_on(seed * 7253, 5, obj, Some(more), true) as usize;
                        ran += check_on(seed * 6151, 5, obj, Some(more), false) as usize;
                    }
                }
                ran += check_at(seed * 104729, 6, Objective::overlap(), None) as usize;
            }
            ran += check_nested(1..40, Objective::overlap());
            PARALLEL_TEST.with(|c| c.set(None));
        }
        assert!(ran >= 150, "only {ran} cases compared");
        let taken = OPEN_TAKEN.load(std::sync::atomic::Ordering::Relaxed) - taken;
        assert!(taken >= 1000, "the waiting workers took only {taken} options of open nodes");
    }

    #[test]
    fn a_search_that_leaves_out_the_bound_with_free_rows_equals_brute_force() {
        // decided after every 2 nodes that compute both bounds, and left out at the next 8
        // nodes wherever it was not the larger at both (on one thread: the rule is the
        // calling thread's)
        let before = FREE_ROWS_LEFT_OUT.load(std::sync::atomic::Ordering::Relaxed);
        PARALLEL_TEST.with(|c| c.set(Some((1, 0))));
        FREE_ROWS_TEST.with(|c| c.set(Some((2, 1, 8))));
        let heavy = Objective { w_area: 3.0, ..Objective::overlap() };
        let mut ran = 0;
        for seed in 1..16u64 {
            for obj in [Objective::overlap(), heavy, Objective::paper()] {
                for more in [1, 2, 3] {
                    ran += check_on(seed * 7253, 5, obj, Some(more), true) as usize;
                    ran += check_on(seed * 6151, 5, obj, Some(more), false) as usize;
                }
            }
        }
        ran += check_nested(1..40, Objective::overlap());
        FREE_ROWS_TEST.with(|c| c.set(None));
        PARALLEL_TEST.with(|c| c.set(None));
        let left_out = FREE_ROWS_LEFT_OUT.load(std::sync::atomic::Ordering::Relaxed) - before;
        assert!(ran >= 100, "only {ran} cases compared");
        assert!(left_out >= 1000, "only {left_out} nodes left the bound out");
    }

    #[test]
    fn a_search_with_a_cover_reach_equals_brute_force() {
        // the cover within a reach (its bound: the most any block could cover), on one thread
        // and on several, flat, mixed and nested slices
        let mut ran = 0;
        for reach in [0.5, 1.5, 4.0] {
            let obj = Objective { cover_reach: reach, w_cover: 2.0, ..Objective::overlap() };
            for threads in [None, Some((3, 1))] {
                PARALLEL_TEST.with(|c| c.set(threads));
                for seed in 1..10u64 {
                    for more in [0, 1, 2] {
                        ran += check_on(seed * 7253, 5, obj, Some(more), true) as usize;
                        ran += check_on(seed * 6151, 5, obj, Some(more), false) as usize;
                    }
                    ran += check_on(seed * 104729, 5, obj, None, true) as usize;
                }
                ran += check_nested(1..30, obj);
                PARALLEL_TEST.with(|c| c.set(None));
            }
        }
        assert!(ran >= 150, "only {ran} cases compared");
    }

    #[test]
    fn the_cover_within_a_reach_is_the_cover_by_area_at_a_small_reach_and_grows_with_it() {
        // a small reach: the sampled fraction is the area's to within the samples' resolution;
        // a larger one covers at least as much, and a reach past every gap covers everything
        let mut rng = Rng(991);
        for _ in 0..20 {
            let (lc, lp) = slice(&mut rng, 5, 2.0);
            let (uc, up) = slice(&mut rng, 5, 2.0);
            let (lt, ut) = (ContourTree::from_parents(&lp).unwrap(), ContourTree::from_parents(&up).unwrap());
            let base = Features::new(&lc, &lt, &uc, &ut, 2.0).unwrap();
            let by_area = Model { f: &base, obj: Objective { cover_reach: 0.0, ..Objective::overlap() } };
            let mut last: Option<Vec<f64>> = None;
            for reach in [1e-9, 0.5, 2.0, 1e3] {
                let f = Features::new(&lc, &lt, &uc, &ut, 2.0).unwrap().with_cover_reach(reach).unwrap();
                let m = Model { f: &f, obj: Objective { cover_reach: reach, ..Objective::overlap() } };
                let costs: Vec<f64> = (0..lc.len()).flat_map(|i| (0..uc.len()).map(move |j| (i, j)))
                    .map(|(i, j)| m.part_cost(&[i], &[j])).collect();
                if reach < 1e-6 {
                    let exact: Vec<f64> = (0..lc.len()).flat_map(|i| (0..uc.len()).map(move |j| (i, j)))
                        .map(|(i, j)| by_area.part_cost(&[i], &[j])).collect();
                    for (a, b) in costs.iter().zip(&exact) {
                        assert!((a - b).abs() < 0.35, "{a} vs {b}");
                    }
                }
                if let Some(prev) = &last {
                    for (a, b) in costs.iter().zip(prev) {
                        assert!(*a <= b + 1e-12, "a larger reach costs more: {a} > {b}");
                    }
                }
                last = Some(costs);
            }
            // past every gap: no part pays for cover (its members all within the reach)
            let f = Features::new(&lc, &lt, &uc, &ut, 2.0).unwrap().with_cover_reach(1e3).unwrap();
            let r = f.reach_cover(1e3);
            for i in 0..lc.len() {
                assert_eq!(r.possible(0, i), 1.0);
            }
        }
    }

    #[test]
    fn a_cover_reach_must_be_a_finite_number_of_spacings() {
        let c = vec![circle(0.0, 0.0, 3.0)];
        let t = ContourTree::from_parents(&[-1]).unwrap();
        let f = Features::new(&c, &t, &c, &t, 2.0).unwrap();
        for bad in [f64::NAN, -1.0, f64::INFINITY] {
            let e = f.clone().with_cover_reach(bad).unwrap_err().to_string();
            assert!(e.contains("cover_reach"), "{e}");
        }
        assert!(f.clone().with_cover_reach(0.0).unwrap().reach.get().is_none());
        assert_eq!(f.with_cover_reach(2.0).unwrap().reach.get().unwrap().reach, 2.0);
        assert!(Objective::by_name("overlap", &[("cover_reach".into(), -0.5)]).is_err());
        assert_eq!(Objective::by_name("overlap", &[("cover_reach".into(), 1.5)]).unwrap().cover_reach, 1.5);
    }

    #[test]
    fn a_search_on_several_threads_stops_at_its_node_limit() {
        let mut rng = Rng(4242);
        let (lc, lp) = slice_mixed(&mut rng, 8);
        let (uc, up) = slice_mixed(&mut rng, 8);
        let (lt, ut) = (ContourTree::from_parents(&lp).unwrap(), ContourTree::from_parents(&up).unwrap());
        let f = Features::new(&lc, &lt, &uc, &ut, 2.0).unwrap();
        let s = crate::count::min_singularities(&lt, &ut).unwrap() + 4;
        // (an objective of its own, so that the search stays large enough to cut whatever the
        // defaults become: the cover by area)
        let obj = Objective::by_name("overlap", &[("cover_reach".into(), 0.0), ("cover".into(), 1.0)]).unwrap();
        PARALLEL_TEST.with(|c| c.set(Some((3, 1))));
        let full = top_k(&lt, &ut, &f, obj, 10, Some(s), u64::MAX);
        let cut = top_k(&lt, &ut, &f, obj, 10, Some(s), 40);
        PARALLEL_TEST.with(|c| c.set(None));
        let alone = top_k(&lt, &ut, &f, obj, 10, Some(s), u64::MAX);
        assert!(full.exhaustive && alone.exhaustive);
        assert_eq!(full.best, alone.best);
        assert!(full.nodes > 200, "too small a search to cut: {} nodes", full.nodes);
        // the workers stop (all of them: the call returns) soon after the limit, with valid
        // candidates
        assert!(!cut.exhaustive);
        assert!(cut.nodes < 40 + 3 * 300, "{} nodes", cut.nodes);
        assert_eq!(cut.best.len(), 10);
        let model = Model { f: &f, obj };
        for r in &cut.best {
            assert_eq!(r.singularities, s);
            assert!((r.cost - canonical_cost(&model, &r.parts, &r.e0)).abs() < 1e-12);
        }
    }

    #[test]
    fn a_search_cut_short_is_topped_up_with_valid_candidates() {
        let mut rng = Rng(12345);
        let (lc, lp) = slice(&mut rng, 9, 2.0);
        let (uc, up) = slice(&mut rng, 9, 2.0);
        let (lt, ut) = (ContourTree::from_parents(&lp).unwrap(), ContourTree::from_parents(&up).unwrap());
        let f = Features::new(&lc, &lt, &uc, &ut, 2.0).unwrap();
        let s = crate::count::min_singularities(&lt, &ut).unwrap() + 2;
        let got = top_k(&lt, &ut, &f, Objective::overlap(), 10, Some(s), 1);
        assert!(!got.exhaustive);
        assert_eq!(got.best.len(), 10);
        let model = Model { f: &f, obj: Objective::overlap() };
        for (a, b) in got.best.iter().zip(got.best.iter().skip(1)) {
            assert!(a.cmp_rank(b) == Ordering::Less);
        }
        for r in &got.best {
            assert_eq!(r.singularities, s);
            let lower: usize = r.parts.iter().map(|p| p.0.len()).sum::<usize>() + r.e0[0].len();
            let upper: usize = r.parts.iter().map(|p| p.1.len()).sum::<usize>() + r.e0[1].len();
            assert_eq!((lower, upper), (lc.len(), uc.len()));
            assert!((r.cost - canonical_cost(&model, &r.parts, &r.e0)).abs() < 1e-12);
        }
    }

    #[test]
    fn fold_check_matches_generator() {
        let t = ContourTree::from_parents(&[-1, 0, 1]).unwrap();
        assert_eq!(fold_check(&t, &[Some(0), Some(0), Some(1)], 2), Some(vec![None, None]));
        assert_eq!(fold_check(&t, &[Some(0), Some(1), Some(0)], 2), None);
        assert_eq!(fold_check(&t, &[Some(0), Some(1), None], 2), Some(vec![None, Some(0)]));
    }
}
