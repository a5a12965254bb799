//! PyO3 bindings of toposlice-core: type conversion and error mapping only.
//!
//! Every entry point runs the core under `catch_unwind`, so that a bug can never surface in
//! Python as a `PanicException`: it becomes `toposlice.errors.InternalError`. Core errors are
//! raised as the `toposlice.errors` class named by `CoreError::kind()`.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

use num_bigint::BigUint;
use pyo3::prelude::*;
use numpy::PyArrayMethods;
use toposlice_core::geometry;
use toposlice_core::rank as ranking;
use toposlice_core::{
    count as core_count, CandidateStream, ContourTree, CoreError, Fate, Side, SingularPoint,
};

/// Raises the `toposlice.errors` exception class `name` with `message`.
fn raise(py: Python<'_>, name: &str, message: String) -> PyErr {
    match py.import("toposlice.errors").and_then(|m| m.getattr(name)).and_then(|cls| cls.call1((message.clone(),))) {
        Ok(exc) => PyErr::from_value(exc),
        Err(e) => e,
    }
}

fn core_err(py: Python<'_>, e: CoreError) -> PyErr {
    raise(py, e.kind(), e.to_string())
}

/// Runs `f` without the GIL, mapping core errors and panics to Python exceptions.
fn guarded<T: Send>(py: Python<'_>, f: impl FnOnce() -> Result<T, CoreError> + Send) -> PyResult<T> {
    let r = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    match r {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(core_err(py, e)),
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(raise(py, "InternalError", format!("internal error in toposlice core (please report): {what}")))
        }
    }
}

fn side_of(name: &str) -> Option<Side> {
    match name {
        "lower" => Some(Side::Lower),
        "upper" => Some(Side::Upper),
        _ => None,
    }
}

fn tree(parents: &[i64], side: Option<Side>) -> Result<ContourTree, CoreError> {
    ContourTree::from_parents_on(parents, side)
}

fn singularities(py: Python<'_>, s: Option<i64>) -> PyResult<Option<usize>> {
    match s {
        None => Ok(None),
        Some(v) if v >= 0 => Ok(Some(v as usize)),
        Some(v) => Err(raise(py, "InfeasibleSingularitiesError", format!("the number of singular points cannot be negative (got {v})"))),
    }
}

/// validate_tree(parents, side=None) -> None
///
/// Raises InvalidTreeError when `parents` is not a forest under the VHC.
#[pyfunction]
#[pyo3(signature = (parents, side=None))]
fn validate_tree(py: Python<'_>, parents: Vec<i64>, side: Option<String>) -> PyResult<()> {
    let side = side.as_deref().and_then(side_of);
    guarded(py, move || tree(&parents, side).map(|_| ()))
}

/// count(lower, upper, singularities=None) -> int
#[pyfunction]
#[pyo3(signature = (lower, upper, singularities=None))]
fn count(py: Python<'_>, lower: Vec<i64>, upper: Vec<i64>, singularities: Option<i64>) -> PyResult<BigUint> {
    let s = self::singularities(py, singularities)?;
    guarded(py, move || {
        let (l, u) = (tree(&lower, Some(Side::Lower))?, tree(&upper, Some(Side::Upper))?);
        core_count(&l, &u, s)
    })
}

/// census(lower, upper) -> list[tuple[int, int]]: (singular points, candidates), ascending.
#[pyfunction]
fn census(py: Python<'_>, lower: Vec<i64>, upper: Vec<i64>) -> PyResult<Vec<(usize, BigUint)>> {
    guarded(py, move || {
        let (l, u) = (tree(&lower, Some(Side::Lower))?, tree(&upper, Some(Side::Upper))?);
        Ok(toposlice_core::census(&l, &u)?.into_iter().collect())
    })
}

/// min_singularities(lower, upper) -> int
#[pyfunction]
fn min_singularities(py: Python<'_>, lower: Vec<i64>, upper: Vec<i64>) -> PyResult<usize> {
    guarded(py, move || {
        let (l, u) = (tree(&lower, Some(Side::Lower))?, tree(&upper, Some(Side::Upper))?);
        toposlice_core::min_singularities(&l, &u)
    })
}

/// stream_count(lower, upper, singularities=None) -> tuple[int, int]
///
/// Streams every candidate through the Rust iterator without building Python objects and
/// returns (number of candidates, a checksum over their matchings). For benchmarks and tests.
#[pyfunction]
#[pyo3(signature = (lower, upper, singularities=None))]
fn stream_count(py: Python<'_>, lower: Vec<i64>, upper: Vec<i64>, singularities: Option<i64>) -> PyResult<(u64, u64)> {
    let s = self::singularities(py, singularities)?;
    guarded(py, move || {
        let (l, u) = (tree(&lower, Some(Side::Lower))?, tree(&upper, Some(Side::Upper))?);
        let mut st = CandidateStream::new(Arc::new(l), Arc::new(u), s)?;
        let mut sum: u64 = 0;
        while st.advance() {
            let m = st.matching();
            let mut h: u64 = 0;
            for &x in m {
                h = h.wrapping_mul(31).wrapping_add(x as u64 + 1);
            }
            sum = sum.wrapping_add(h);
        }
        Ok((st.produced(), sum))
    })
}

fn fate_list(f: &[Fate]) -> Vec<i64> {
    f.iter().map(|x| match x { Fate::Vanish => -1, Fate::Block(b) => *b as i64 }).collect()
}

fn parents_list(p: &[Option<u32>]) -> Vec<i64> {
    p.iter().map(|x| x.map_or(-1, |v| v as i64)).collect()
}

type RawPoint = (&'static str, &'static str, Vec<usize>, Vec<usize>);
type RawCandidate = (Vec<i64>, Vec<i64>, Vec<i64>, Vec<i64>, Vec<u32>, Vec<RawPoint>);

/// A candidate as the raw tuple the Python side wraps.
fn raw_candidate(cand: toposlice_core::Candidate, lt: &ContourTree, ut: &ContourTree) -> RawCandidate {
    let pts = cand.singular_points(lt, ut);
    (
        fate_list(&cand.lower.fate),
        parents_list(&cand.lower.block_parent),
        fate_list(&cand.upper.fate),
        parents_list(&cand.upper.block_parent),
        cand.matching,
        raw_points(pts),
    )
}

fn raw_points(points: Vec<SingularPoint>) -> Vec<RawPoint> {
    points.into_iter().map(|p| (p.kind.name(), p.side.name(), p.joined.0, p.joined.1)).collect()
}

/// CandidateIterator(lower, upper, singularities=None)
///
/// Lazy iterator over the candidates of an interspace in the deterministic order of the core.
/// Each item is a raw tuple (lower_fate, lower_block_parents, upper_fate, upper_block_parents,
/// matching, singular_points); `toposlice.enumerate_candidates` wraps them in `Candidate`s.
#[pyclass(module = "toposlice._core")]
struct CandidateIterator {
    stream: CandidateStream,
}

#[pymethods]
impl CandidateIterator {
    #[new]
    #[pyo3(signature = (lower, upper, singularities=None))]
    fn new(py: Python<'_>, lower: Vec<i64>, upper: Vec<i64>, singularities: Option<i64>) -> PyResult<Self> {
        let s = self::singularities(py, singularities)?;
        let stream = guarded(py, move || {
            let (l, u) = (tree(&lower, Some(Side::Lower))?, tree(&upper, Some(Side::Upper))?);
            CandidateStream::new(Arc::new(l), Arc::new(u), s)
        })?;
        Ok(CandidateIterator { stream })
    }

    /// Number of blocks of every candidate of this iterator.
    #[getter]
    fn num_blocks(&self) -> usize {
        self.stream.num_blocks()
    }

    /// Number of candidates produced so far.
    #[getter]
    fn produced(&self) -> u64 {
        self.stream.produced()
    }

    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__(&mut self, py: Python<'_>) -> PyResult<Option<RawCandidate>> {
        let mut v = self.next_batch(py, 1)?;
        Ok(v.pop())
    }

    /// next_batch(n) -> list of up to n raw candidates (empty at the end).
    fn next_batch(&mut self, py: Python<'_>, n: usize) -> PyResult<Vec<RawCandidate>> {
        let stream = &mut self.stream;
        guarded(py, move || {
            let mut out = Vec::with_capacity(n.min(4096));
            while out.len() < n && stream.advance() {
                out.push(raw_candidate(stream.current(), stream.lower_tree(), stream.upper_tree()));
            }
            Ok(out)
        })
    }
}

// ------------------------------------------------------------------------------------------
// Geometry of one slice

fn points_of(arr: &numpy::PyReadonlyArray2<'_, f64>) -> PyResult<Vec<geometry::Pt>> {
    let a = arr.as_array();
    if a.ncols() != 2 {
        return Err(pyo3::exceptions::PyValueError::new_err("points must have shape (n, 2)"));
    }
    Ok(a.rows().into_iter().map(|r| [r[0], r[1]]).collect())
}

/// Checks that `offsets` cut `npts` points into contours (ascending, within the points).
fn check_offsets(npts: usize, offsets: &[usize]) -> PyResult<()> {
    if offsets.windows(2).any(|w| w[0] > w[1]) || offsets.last().is_some_and(|&e| e > npts) {
        return Err(pyo3::exceptions::PyValueError::new_err("offsets must be ascending and within the points"));
    }
    Ok(())
}

/// Contour k is `pts[offsets[k]..offsets[k + 1]]` (offsets already checked).
fn contour_slices<'a>(pts: &'a [geometry::Pt], offsets: &[usize]) -> Vec<&'a [geometry::Pt]> {
    offsets.windows(2).map(|w| &pts[w[0]..w[1]]).collect()
}

type RawDefect = (&'static str, &'static str, usize, usize, usize, usize, f64, f64);

fn raw_defect(d: &geometry::Defect) -> RawDefect {
    use geometry::Defect::*;
    match *d {
        SelfIntersection { contour, edge_a, edge_b, at, kind } => ("self", kind, contour, edge_a, contour, edge_b, at[0], at[1]),
        Crossing { contour_a, edge_a, contour_b, edge_b, at, kind } => ("crossing", kind, contour_a, edge_a, contour_b, edge_b, at[0], at[1]),
        Coincide { contour_a, contour_b } => ("coincide", "coincide", contour_a, 0, contour_b, 0, f64::NAN, f64::NAN),
    }
}

/// slice_defects(points, offsets, tol) -> list of defects
///
/// `points` (N, 2) float64 holds the contours one after another; contour k is
/// points[offsets[k]:offsets[k+1]]. Each defect is (what, kind, contour_a, edge_a, contour_b,
/// edge_b, x, y), sorted by the contours and edges involved.
#[pyfunction]
fn slice_defects(py: Python<'_>, points: numpy::PyReadonlyArray2<'_, f64>, offsets: Vec<usize>, tol: f64) -> PyResult<Vec<RawDefect>> {
    let pts = points_of(&points)?;
    check_offsets(pts.len(), &offsets)?;
    guarded(py, move || {
        let refs = contour_slices(&pts, &offsets);
        Ok(geometry::find_defects(&refs, geometry::Tolerance { dist: tol }).iter().map(raw_defect).collect())
    })
}

/// containment_parents(points, offsets, tol) -> list[int] | defect
///
/// The contour tree of a slice by containment (SPEC §2). Returns (parents, None), or
/// ([], defect) when two contours coincide.
#[pyfunction]
fn containment_parents(py: Python<'_>, points: numpy::PyReadonlyArray2<'_, f64>, offsets: Vec<usize>, tol: f64) -> PyResult<(Vec<i64>, Option<RawDefect>)> {
    let pts = points_of(&points)?;
    check_offsets(pts.len(), &offsets)?;
    guarded(py, move || {
        let refs = contour_slices(&pts, &offsets);
        Ok(match geometry::containment_parents(&refs, geometry::Tolerance { dist: tol }) {
            Ok(p) => (p, None),
            Err(d) => (Vec::new(), Some(raw_defect(&d))),
        })
    })
}

/// split_self_touching(points, tol) -> list of (n, 2) float64 arrays
///
/// Splits a contour that touches itself (keyhole, pinch) into simple rings; see the core.
#[pyfunction]
fn split_self_touching<'py>(py: Python<'py>, points: numpy::PyReadonlyArray2<'_, f64>, tol: f64) -> PyResult<Vec<Bound<'py, numpy::PyArray2<f64>>>> {
    let pts = points_of(&points)?;
    let rings = guarded(py, move || Ok(geometry::split_self_touching(&pts, geometry::Tolerance { dist: tol })))?;
    rings
        .into_iter()
        .map(|r| {
            let flat: Vec<f64> = r.iter().flat_map(|p| [p[0], p[1]]).collect();
            numpy::PyArray1::from_vec(py, flat).reshape([r.len(), 2])
        })
        .collect()
}

// ------------------------------------------------------------------------------------------
// Ranking

fn objective(py: Python<'_>, name: &str, weights: Option<Vec<(String, f64)>>) -> PyResult<ranking::Objective> {
    let mut o = match name {
        "overlap" => ranking::Objective::overlap(),
        "paper" => ranking::Objective::paper(),
        other => return Err(raise(py, "OutOfRangeError", format!("unknown objective {other:?}; allowed: 'overlap', 'paper'"))),
    };
    for (k, v) in weights.unwrap_or_default() {
        if !(v.is_finite() && v >= 0.0) {
            return Err(raise(py, "OutOfRangeError", format!("weight {k} must be a finite number >= 0, got {v}")));
        }
        match k.as_str() {
            "singular_point" => o.w_sing = v,
            "overlap" => o.w_overlap = v,
            "join" => o.w_join = v,
            "vanish" => o.w_vanish = v,
            "distance" => o.w_dist = v,
            "cover" => o.w_cover = v,
            "cover_radius" => o.cover_radius = v,
            "buried" => o.w_buried = v,
            other => return Err(raise(py, "OutOfRangeError", format!(
                "unknown weight {other:?}; allowed: 'singular_point', 'overlap', 'cover', 'cover_radius', 'buried', 'join', 'vanish', 'distance'"))),
        }
    }
    Ok(o)
}

type RawRanked = (f64, usize, Vec<i64>, Vec<i64>, Vec<i64>, Vec<i64>, Vec<u32>, Vec<RawPoint>);

fn ranked_to_raw(lt: &ContourTree, ut: &ContourTree, r: &ranking::Ranked) -> Result<RawRanked, CoreError> {
    let c = r.parts.len();
    let mut lb = vec![None; lt.len()];
    let mut ub = vec![None; ut.len()];
    for (p, (a, b)) in r.parts.iter().enumerate() {
        for &i in a {
            lb[i] = Some(p);
        }
        for &j in b {
            ub[j] = Some(p);
        }
    }
    let lpar = ranking::fold_check(lt, &lb, c).ok_or_else(|| CoreError::OutOfRange("internal: invalid lower partition".into()))?;
    let upar = ranking::fold_check(ut, &ub, c).ok_or_else(|| CoreError::OutOfRange("internal: invalid upper partition".into()))?;
    let to_fate = |v: &[Option<usize>]| -> Vec<Fate> { v.iter().map(|x| x.map_or(Fate::Vanish, |b| Fate::Block(b as u32))).collect() };
    let to_bp = |v: &[Option<usize>]| -> Vec<Option<u32>> { v.iter().map(|x| x.map(|b| b as u32)).collect() };
    let cand = toposlice_core::Candidate {
        lower: toposlice_core::Transform { fate: to_fate(&lb), block_parent: to_bp(&lpar) },
        upper: toposlice_core::Transform { fate: to_fate(&ub), block_parent: to_bp(&upar) },
        matching: (0..c as u32).collect(),
    };
    let (lf, lp, uf, up, matching, pts) = raw_candidate(cand, lt, ut);
    Ok((r.cost, r.singularities, lf, lp, uf, up, matching, pts))
}

/// rank(lower_points, lower_offsets, lower_parents, upper_points, upper_offsets, upper_parents,
///      spacing, objective, weights, k, singularities, node_limit, brute=False)
///      -> (list of raw ranked candidates, exhaustive, nodes)
///
/// The k best candidates of an interspace under an objective (exact unless `exhaustive` is
/// False). Each item is (cost, singularities, lower_fate, lower_block_parents, upper_fate,
/// upper_block_parents, matching, singular_points). `brute=True` scores every candidate
/// instead (for tests).
#[pyfunction]
#[pyo3(signature = (lower_points, lower_offsets, lower_parents, upper_points, upper_offsets, upper_parents, spacing, objective_name, weights, k, singularities=None, node_limit=200_000_000, brute=false, time_limit=None))]
#[allow(clippy::too_many_arguments)]
fn rank(
    py: Python<'_>,
    lower_points: numpy::PyReadonlyArray2<'_, f64>,
    lower_offsets: Vec<usize>,
    lower_parents: Vec<i64>,
    upper_points: numpy::PyReadonlyArray2<'_, f64>,
    upper_offsets: Vec<usize>,
    upper_parents: Vec<i64>,
    spacing: f64,
    objective_name: &str,
    weights: Option<Vec<(String, f64)>>,
    k: usize,
    singularities: Option<i64>,
    node_limit: u64,
    brute: bool,
    time_limit: Option<f64>,
) -> PyResult<(Vec<RawRanked>, bool, u64)> {
    let deadline = match time_limit {
        Some(t) if t.is_finite() && t >= 0.0 => Some(std::time::Instant::now() + std::time::Duration::from_secs_f64(t.min(1e9))),
        Some(t) if t == f64::INFINITY => None,
        Some(t) => return Err(raise(py, "OutOfRangeError", format!("time_limit must be a non-negative number of seconds, got {t}"))),
        None => None,
    };
    let s = self::singularities(py, singularities)?;
    let obj = objective(py, objective_name, weights)?;
    let lp = points_of(&lower_points)?;
    let up = points_of(&upper_points)?;
    check_offsets(lp.len(), &lower_offsets)?;
    check_offsets(up.len(), &upper_offsets)?;
    let lc: Vec<Vec<geometry::Pt>> = contour_slices(&lp, &lower_offsets).into_iter().map(|c| c.to_vec()).collect();
    let uc: Vec<Vec<geometry::Pt>> = contour_slices(&up, &upper_offsets).into_iter().map(|c| c.to_vec()).collect();
    guarded(py, move || {
        let (lt, ut) = (tree(&lower_parents, Some(Side::Lower))?, tree(&upper_parents, Some(Side::Upper))?);
        if let Some(s) = s {
            toposlice_core::count::blocks_for(&lt, &ut, Some(s))?;
        }
        let f = ranking::Features::new(&lc, &lt, &uc, &ut, spacing)?;
        let (best, exhaustive, nodes) = if brute {
            let mut all = ranking::brute_force(&lt, &ut, &f, obj, s)?;
            all.truncate(k);
            (all, true, 0)
        } else {
            let out = ranking::top_k_until(&lt, &ut, &f, obj, k, s, node_limit, deadline);
            (out.best, out.exhaustive, if out.exhaustive { out.nodes } else { out.leaves })
        };
        let raw = best.iter().map(|r| ranked_to_raw(&lt, &ut, r)).collect::<Result<Vec<_>, _>>()?;
        Ok((raw, exhaustive, nodes))
    })
}

/// tile(lower, z_lower, upper, z_upper) -> (area, faces as list of [a, b, c])
///
/// The minimal-area band of triangles between two contours (Fuchs, Kedem, Uselton), with
/// vertex indices into [lower..., upper...].
#[pyfunction]
fn tile(py: Python<'_>, lower: numpy::PyReadonlyArray2<'_, f64>, z_lower: f64, upper: numpy::PyReadonlyArray2<'_, f64>, z_upper: f64) -> PyResult<(f64, Vec<[usize; 3]>)> {
    let (p, q) = (points_of(&lower)?, points_of(&upper)?);
    if p.len() < 3 || q.len() < 3 {
        return Err(raise(py, "OutOfRangeError", "a contour to tile needs at least 3 points".into()));
    }
    guarded(py, move || {
        let (cost, j, moves) = toposlice_core::tiling::optimal_tiling(&p, z_lower, &q, z_upper);
        Ok((cost, toposlice_core::tiling::tiling_faces(p.len(), q.len(), j, &moves)))
    })
}

fn points3_of(a: &numpy::PyReadonlyArray2<'_, f64>) -> PyResult<Vec<[f64; 3]>> {
    let v = a.as_array();
    if v.ncols() != 3 {
        return Err(pyo3::exceptions::PyValueError::new_err("points must have shape (n, 3)"));
    }
    Ok(v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

/// tile3(lower, upper) -> (area, faces): as `tile` for closed 3D polylines ((m, 3), (n, 3)).
#[pyfunction]
fn tile3(py: Python<'_>, lower: numpy::PyReadonlyArray2<'_, f64>, upper: numpy::PyReadonlyArray2<'_, f64>) -> PyResult<(f64, Vec<[usize; 3]>)> {
    let (p, q) = (points3_of(&lower)?, points3_of(&upper)?);
    if p.len() < 3 || q.len() < 3 {
        return Err(raise(py, "OutOfRangeError", "a contour to tile needs at least 3 points".into()));
    }
    guarded(py, move || {
        let (cost, j, moves) = toposlice_core::tiling::optimal_tiling_3d(&p, &q);
        Ok((cost, toposlice_core::tiling::tiling_faces(p.len(), q.len(), j, &moves)))
    })
}

/// stitch3(lower, upper) -> faces: a fast band between two loops that run close to each other
/// (arc-length parametric tiling), faces as `tile3` gives them.
#[pyfunction]
fn stitch3(py: Python<'_>, lower: numpy::PyReadonlyArray2<'_, f64>, upper: numpy::PyReadonlyArray2<'_, f64>) -> PyResult<Vec<[usize; 3]>> {
    let (p, q) = (points3_of(&lower)?, points3_of(&upper)?);
    if p.len() < 3 || q.len() < 3 {
        return Err(raise(py, "OutOfRangeError", "a contour to tile needs at least 3 points".into()));
    }
    guarded(py, move || {
        let (j, moves) = toposlice_core::tiling::parametric_tiling_3d(&p, &q);
        Ok(toposlice_core::tiling::tiling_faces(p.len(), q.len(), j, &moves))
    })
}

/// candidate_from_components(lower_parents, upper_parents, components) -> raw candidate
///
/// The candidate whose components are `components` (a list of (lower contours, upper
/// contours)), validated: every contour once, vanishing sets closed under descendants, valid
/// joins on both sides and matched blocks whose reduced trees correspond.
#[pyfunction]
fn candidate_from_components(py: Python<'_>, lower_parents: Vec<i64>, upper_parents: Vec<i64>, components: Vec<(Vec<usize>, Vec<usize>)>) -> PyResult<RawRanked> {
    guarded(py, move || {
        let (lt, ut) = (tree(&lower_parents, Some(Side::Lower))?, tree(&upper_parents, Some(Side::Upper))?);
        let bad = |m: String| CoreError::OutOfRange(m);
        let mut seen = [vec![false; lt.len()], vec![false; ut.len()]];
        let mut parts = Vec::new();
        let mut e0 = [Vec::new(), Vec::new()];
        for (a, b) in &components {
            for (side, v) in [(0, a), (1, b)] {
                for &x in v {
                    let n = seen[side].len();
                    if x >= n {
                        return Err(bad(format!("contour {x} does not exist on the {} slice ({n} contours)", if side == 0 { "lower" } else { "upper" })));
                    }
                    if seen[side][x] {
                        return Err(bad(format!("contour {x} of the {} slice is in two components", if side == 0 { "lower" } else { "upper" })));
                    }
                    seen[side][x] = true;
                }
            }
            match (a.len(), b.len()) {
                (0, 0) => return Err(bad("an empty component".into())),
                (1, 0) => e0[0].push(a[0]),
                (0, 1) => e0[1].push(b[0]),
                (_, 0) | (0, _) => return Err(bad("a component with several contours on one side only is outside the model".into())),
                _ => {
                    let (mut a, mut b) = (a.clone(), b.clone());
                    a.sort_unstable();
                    b.sort_unstable();
                    parts.push((a, b));
                }
            }
        }
        for side in 0..2 {
            if let Some(x) = seen[side].iter().position(|v| !v) {
                return Err(bad(format!("contour {x} of the {} slice is in no component", if side == 0 { "lower" } else { "upper" })));
            }
        }
        parts.sort();
        let s = lt.len() + ut.len() - 2 * parts.len();
        let r = ranking::Ranked { cost: 0.0, singularities: s, parts, e0 };
        // validity: folds on both sides, then corresponding parents
        let c = r.parts.len();
        let mut lb = vec![None; lt.len()];
        let mut ub = vec![None; ut.len()];
        for (p, (a, b)) in r.parts.iter().enumerate() {
            for &i in a { lb[i] = Some(p); }
            for &j in b { ub[j] = Some(p); }
        }
        let lp = ranking::fold_check(&lt, &lb, c).ok_or_else(|| bad("the lower blocks cannot be joined (or a vanishing contour's descendant survives)".into()))?;
        let up = ranking::fold_check(&ut, &ub, c).ok_or_else(|| bad("the upper blocks cannot be joined (or a vanishing contour's descendant survives)".into()))?;
        if lp != up {
            return Err(bad("the matched blocks' reduced trees do not correspond (not an isomorphism)".into()));
        }
        ranked_to_raw(&lt, &ut, &r)
    })
}

/// self_intersections(vertices (V, 3), faces (F, 3), limit, active=None) -> list of (i, j)
/// face pairs that share no edge and intersect (only pairs with an `active` face, if given).
#[pyfunction]
#[pyo3(signature = (vertices, faces, limit, active=None))]
fn self_intersections(py: Python<'_>, vertices: numpy::PyReadonlyArray2<'_, f64>, faces: numpy::PyReadonlyArray2<'_, i64>, limit: usize,
                      active: Option<numpy::PyReadonlyArray1<'_, bool>>) -> PyResult<Vec<(usize, usize)>> {
    let active: Option<Vec<bool>> = active.map(|a| a.as_array().to_vec());
    let v = vertices.as_array();
    let f = faces.as_array();
    if v.ncols() != 3 || f.ncols() != 3 {
        return Err(pyo3::exceptions::PyValueError::new_err("vertices and faces must have 3 columns"));
    }
    let nv = v.nrows();
    let verts: Vec<[f64; 3]> = v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    let mut fs = Vec::with_capacity(f.nrows());
    for r in f.rows() {
        if r.iter().any(|&x| x < 0 || x as usize >= nv) {
            return Err(pyo3::exceptions::PyValueError::new_err("a face refers to a vertex that does not exist"));
        }
        fs.push([r[0] as usize, r[1] as usize, r[2] as usize]);
    }
    if let Some(a) = &active {
        if a.len() != fs.len() {
            return Err(pyo3::exceptions::PyValueError::new_err("active must have one flag per face"));
        }
    }
    guarded(py, move || Ok(toposlice_core::meshcheck::self_intersections_among(&verts, &fs, active.as_deref(), limit)))
}

/// untangle_by_flips(vertices (V, 3), faces (F, 3), protected (E, 2), movable (V,), rounds,
///     known=None) -> (vertices, faces, crossings left); `known`: the crossing pairs, if found
#[pyfunction]
#[pyo3(signature = (vertices, faces, protected, movable, rounds, known=None))]
fn untangle_by_flips<'py>(py: Python<'py>, vertices: numpy::PyReadonlyArray2<'_, f64>, faces: numpy::PyReadonlyArray2<'_, i64>,
                          protected: numpy::PyReadonlyArray2<'_, i64>, movable: numpy::PyReadonlyArray1<'_, bool>, rounds: usize,
                          known: Option<Vec<(usize, usize)>>)
                          -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray2<i64>>, usize)> {
    let verts = points3_of(&vertices)?;
    let movable: Vec<bool> = movable.as_array().to_vec();
    if movable.len() != verts.len() {
        return Err(pyo3::exceptions::PyValueError::new_err("movable must have one flag per vertex"));
    }
    let nv = verts.len();
    let f = faces.as_array();
    let pr = protected.as_array();
    if f.ncols() != 3 || pr.ncols() != 2 {
        return Err(pyo3::exceptions::PyValueError::new_err("faces must be (F, 3) and protected (E, 2)"));
    }
    let idx = |x: i64| -> PyResult<usize> {
        if x >= 0 && (x as usize) < nv { Ok(x as usize) } else {
            Err(pyo3::exceptions::PyValueError::new_err("an index refers to a vertex that does not exist"))
        }
    };
    let mut fs = Vec::with_capacity(f.nrows());
    for r in f.rows() {
        fs.push([idx(r[0])?, idx(r[1])?, idx(r[2])?]);
    }
    let mut prot = Vec::with_capacity(pr.nrows());
    for r in pr.rows() {
        prot.push((idx(r[0])?, idx(r[1])?));
    }
    let (verts, fs, left) = guarded(py, move || {
        let (mut verts, mut fs) = (verts, fs);
        if let Some(k) = &known {
            if k.iter().any(|&(a, b)| a >= fs.len() || b >= fs.len()) {
                return Err(CoreError::OutOfRange("a known crossing pair refers to a face that does not exist".into()));
            }
        }
        let left = toposlice_core::meshcheck::untangle_by_flips(&mut verts, &mut fs, &prot, &movable, rounds, known.as_deref());
        Ok((verts, fs, left))
    })?;
    let (n, nv) = (fs.len(), verts.len());
    let flat: Vec<i64> = fs.into_iter().flat_map(|t| t.map(|x| x as i64)).collect();
    let vflat: Vec<f64> = verts.into_iter().flatten().collect();
    Ok((numpy::PyArray1::from_vec(py, vflat).reshape([nv, 3])?, numpy::PyArray1::from_vec(py, flat).reshape([n, 3])?, left))
}

/// nearest_on_polygon(points (m, 2), polygon (n, 2)) -> (nearest (m, 2), distance (m,))
#[pyfunction]
fn nearest_on_polygon<'py>(py: Python<'py>, points: numpy::PyReadonlyArray2<'_, f64>, polygon: numpy::PyReadonlyArray2<'_, f64>)
                           -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray1<f64>>)> {
    let (pts, poly) = (points_of(&points)?, points_of(&polygon)?);
    if poly.is_empty() {
        return Err(raise(py, "OutOfRangeError", "the polygon has no points".into()));
    }
    let r = guarded(py, move || Ok(geometry::nearest_on_polygon(&pts, &poly)))?;
    let m = r.len();
    let near: Vec<f64> = r.iter().flat_map(|(q, _)| [q[0], q[1]]).collect();
    let dist: Vec<f64> = r.iter().map(|(_, d)| *d).collect();
    Ok((numpy::PyArray1::from_vec(py, near).reshape([m, 2])?, numpy::PyArray1::from_vec(py, dist)))
}

/// graph_components(n, a (E,), b (E,)) -> labels (n,): the smallest node of each node's
/// component in the graph with edges (a[k], b[k]).
#[pyfunction]
fn graph_components<'py>(py: Python<'py>, n: usize, a: numpy::PyReadonlyArray1<'_, i64>, b: numpy::PyReadonlyArray1<'_, i64>)
                         -> PyResult<Bound<'py, numpy::PyArray1<i64>>> {
    let conv = |x: &numpy::PyReadonlyArray1<'_, i64>| -> PyResult<Vec<usize>> {
        x.as_array().iter().map(|&v| if v >= 0 && (v as usize) < n { Ok(v as usize) } else {
            Err(raise(py, "OutOfRangeError", format!("node {v} out of range 0..{n}")))
        }).collect()
    };
    let (a, b) = (conv(&a)?, conv(&b)?);
    if a.len() != b.len() {
        return Err(raise(py, "OutOfRangeError", "edge lists of different lengths".into()));
    }
    let lab = guarded(py, move || Ok(toposlice_core::meshcheck::graph_components(n, &a, &b)))?;
    Ok(numpy::PyArray1::from_vec(py, lab.into_iter().map(|x| x as i64).collect()))
}

/// signed_distance_grid(points (N, 2), offsets, xs (nx,), ys (ny,)) -> (nx, ny) float64
///
/// Signed distance (positive inside, even-odd) to the region bounded by the contours, at
/// grid points (xs[i], ys[j]); xs and ys increasing.
#[pyfunction]
fn signed_distance_grid<'py>(py: Python<'py>, points: numpy::PyReadonlyArray2<'_, f64>, offsets: Vec<usize>, xs: Vec<f64>,
                             ys: Vec<f64>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let pts = points_of(&points)?;
    check_offsets(pts.len(), &offsets)?;
    let increasing = |v: &[f64]| v.iter().all(|x| x.is_finite()) && v.windows(2).all(|w| w[0] < w[1]);
    if !increasing(&xs) || !increasing(&ys) || xs.len().saturating_mul(ys.len()) > 100_000_000 {
        return Err(raise(py, "OutOfRangeError", format!("grid axes must be finite and increasing, at most 1e8 points ({} x {})", xs.len(), ys.len())));
    }
    let (nx, ny) = (xs.len(), ys.len());
    let g = guarded(py, move || {
        let refs = contour_slices(&pts, &offsets);
        Ok(geometry::signed_distance_grid(&refs, &xs, &ys))
    })?;
    let arr = numpy::PyArray1::from_vec(py, g);
    Ok(arr.reshape([nx, ny])?)
}

/// _panic_for_test() -> None: panics inside the core guard (tests that no panic escapes).
#[pyfunction]
fn _panic_for_test(py: Python<'_>) -> PyResult<()> {
    guarded(py, || -> Result<(), CoreError> { panic!("deliberate panic for the test suite") })
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(validate_tree, m)?)?;
    m.add_function(wrap_pyfunction!(count, m)?)?;
    m.add_function(wrap_pyfunction!(census, m)?)?;
    m.add_function(wrap_pyfunction!(min_singularities, m)?)?;
    m.add_function(wrap_pyfunction!(stream_count, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add_function(wrap_pyfunction!(slice_defects, m)?)?;
    m.add_function(wrap_pyfunction!(containment_parents, m)?)?;
    m.add_function(wrap_pyfunction!(split_self_touching, m)?)?;
    m.add_function(wrap_pyfunction!(rank, m)?)?;
    m.add_function(wrap_pyfunction!(tile, m)?)?;
    m.add_function(wrap_pyfunction!(tile3, m)?)?;
    m.add_function(wrap_pyfunction!(stitch3, m)?)?;
    m.add_function(wrap_pyfunction!(candidate_from_components, m)?)?;
    m.add_function(wrap_pyfunction!(self_intersections, m)?)?;
    m.add_function(wrap_pyfunction!(signed_distance_grid, m)?)?;
    m.add_function(wrap_pyfunction!(nearest_on_polygon, m)?)?;
    m.add_function(wrap_pyfunction!(graph_components, m)?)?;
    m.add_function(wrap_pyfunction!(untangle_by_flips, m)?)?;
    m.add_class::<CandidateIterator>()?;
    Ok(())
}
