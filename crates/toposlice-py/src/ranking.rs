//! Ranking the candidates of an interspace, and candidates named by their components.

use pyo3::prelude::*;
use toposlice_core::components;
use toposlice_core::geometry::Pt;
use toposlice_core::rank as ranking;
use toposlice_core::{ContourTree, CoreError, Side};

use crate::convert::{check_offsets, contour_slices, points_of, singularities, tree};
use crate::errors::out_of_range;
use crate::guarded;
use crate::trees::{raw_candidate, RawPoint};

pub type RawRanked = (f64, usize, Vec<i64>, Vec<i64>, Vec<i64>, Vec<i64>, Vec<u32>, Vec<RawPoint>);

fn ranked_to_raw(lt: &ContourTree, ut: &ContourTree, r: &ranking::Ranked) -> Result<RawRanked, CoreError> {
    let (lf, lp, uf, up, matching, pts) = raw_candidate(components::ranked_candidate(lt, ut, r)?, lt, ut);
    Ok((r.cost, r.singularities, lf, lp, uf, up, matching, pts))
}

/// The features with the contours' continuation scores and drifts, where given.
fn with_context(f: ranking::Features, c: Option<(Vec<f64>, Vec<f64>)>, d: Option<(Vec<f64>, Vec<f64>)>) -> Result<ranking::Features, CoreError> {
    let f = match c {
        Some((lower, upper)) => f.with_continuation(lower, upper)?,
        None => f,
    };
    match d {
        Some((lower, upper)) => f.with_drift(lower, upper),
        None => Ok(f),
    }
}

fn contours(points: &numpy::PyReadonlyArray2<'_, f64>, offsets: &[usize]) -> PyResult<Vec<Vec<Pt>>> {
    let p = points_of(points)?;
    check_offsets(p.len(), offsets)?;
    Ok(contour_slices(&p, offsets).into_iter().map(|c| c.to_vec()).collect())
}

/// rank(lower_points, lower_offsets, lower_parents, upper_points, upper_offsets, upper_parents,
///      spacing, objective, weights, k, singularities, node_limit, brute=False, time_limit=None,
///      continuation=None, drift=None) -> (list of raw ranked candidates, exhaustive, nodes)
///
/// The k best candidates of an interspace under an objective (exact unless `exhaustive` is
/// False). Each item is (cost, singularities, lower_fate, lower_block_parents, upper_fate,
/// upper_block_parents, matching, singular_points). `brute=True` scores every candidate
/// instead (for tests).
#[pyfunction]
#[pyo3(signature = (lower_points, lower_offsets, lower_parents, upper_points, upper_offsets, upper_parents, spacing, objective_name, weights, k, singularities=None, node_limit=200_000_000, brute=false, time_limit=None, continuation=None, drift=None))]
#[allow(clippy::too_many_arguments)]
pub fn rank(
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
    continuation: Option<(Vec<f64>, Vec<f64>)>,
    drift: Option<(Vec<f64>, Vec<f64>)>,
) -> PyResult<(Vec<RawRanked>, bool, u64)> {
    let deadline = match time_limit {
        Some(t) if t.is_finite() && t >= 0.0 => Some(std::time::Instant::now() + std::time::Duration::from_secs_f64(t.min(1e9))),
        Some(t) if t == f64::INFINITY => None,
        Some(t) => return Err(out_of_range(format!("time_limit must be a non-negative number of seconds, got {t}"))),
        None => None,
    };
    let s = self::singularities(singularities)?;
    let lc = contours(&lower_points, &lower_offsets)?;
    let uc = contours(&upper_points, &upper_offsets)?;
    let weights = weights.unwrap_or_default();
    let objective_name = objective_name.to_owned();
    guarded(py, move || {
        let obj = ranking::Objective::by_name(&objective_name, &weights)?;
        let (lt, ut) = (tree(&lower_parents, Some(Side::Lower))?, tree(&upper_parents, Some(Side::Upper))?);
        if let Some(s) = s {
            toposlice_core::count::blocks_for(&lt, &ut, Some(s))?;
        }
        let f = with_context(ranking::Features::new(&lc, &lt, &uc, &ut, spacing)?.with_cover_reach(obj.cover_reach)?,
                             continuation, drift)?;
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

/// candidate_from_components(lower_parents, upper_parents, components) -> raw candidate
///
/// The candidate whose components are `components` (a list of (lower contours, upper
/// contours)), validated by the core (`toposlice_core::components`).
#[pyfunction]
pub fn candidate_from_components(py: Python<'_>, lower_parents: Vec<i64>, upper_parents: Vec<i64>, components: Vec<(Vec<usize>, Vec<usize>)>) -> PyResult<RawRanked> {
    guarded(py, move || {
        let (lt, ut) = (tree(&lower_parents, Some(Side::Lower))?, tree(&upper_parents, Some(Side::Upper))?);
        let (r, cand) = components::candidate_from_components(&lt, &ut, &components)?;
        let (lf, lp, uf, up, matching, pts) = raw_candidate(cand, &lt, &ut);
        Ok((r.cost, r.singularities, lf, lp, uf, up, matching, pts))
    })
}

/// candidate_terms(lower_points, lower_offsets, lower_parents, upper_points, upper_offsets,
///                 upper_parents, spacing, cover_radius, candidates, continuation=None, drift=None,
///                 cover_reach=0.0) -> list of tuples (one value per term)
///
/// The overlap objective's terms (`toposlice_core::rank::TERMS`) of each candidate, given by
/// its components (lower contours, upper contours), with `cover_radius` and `cover_reach`
/// shaping the cover term; a candidate's cost under weights `w` is the dot product (for
/// fitting the weights).
#[pyfunction]
#[pyo3(signature = (lower_points, lower_offsets, lower_parents, upper_points, upper_offsets, upper_parents, spacing, cover_radius, candidates, continuation=None, drift=None, cover_reach=0.0))]
#[allow(clippy::too_many_arguments)]
pub fn candidate_terms(
    py: Python<'_>,
    lower_points: numpy::PyReadonlyArray2<'_, f64>,
    lower_offsets: Vec<usize>,
    lower_parents: Vec<i64>,
    upper_points: numpy::PyReadonlyArray2<'_, f64>,
    upper_offsets: Vec<usize>,
    upper_parents: Vec<i64>,
    spacing: f64,
    cover_radius: f64,
    candidates: Vec<Vec<(Vec<usize>, Vec<usize>)>>,
    continuation: Option<(Vec<f64>, Vec<f64>)>,
    drift: Option<(Vec<f64>, Vec<f64>)>,
    cover_reach: f64,
) -> PyResult<Vec<[f64; ranking::TERMS.len()]>> {
    if !(cover_radius.is_finite() && cover_radius >= 0.0) {
        return Err(out_of_range(format!("cover_radius must be a finite number >= 0, got {cover_radius}")));
    }
    let lc = contours(&lower_points, &lower_offsets)?;
    let uc = contours(&upper_points, &upper_offsets)?;
    guarded(py, move || {
        let (lt, ut) = (tree(&lower_parents, Some(Side::Lower))?, tree(&upper_parents, Some(Side::Upper))?);
        let f = with_context(ranking::Features::new(&lc, &lt, &uc, &ut, spacing)?.with_cover_reach(cover_reach)?,
                             continuation, drift)?;
        let mut out = Vec::with_capacity(candidates.len());
        for comps in &candidates {
            // validated as a candidate of these trees, then split into parts and vanishing contours
            components::candidate_from_components(&lt, &ut, comps)?;
            let mut parts = Vec::new();
            let mut e0: [Vec<usize>; 2] = [Vec::new(), Vec::new()];
            for (a, b) in comps {
                match (a.is_empty(), b.is_empty()) {
                    (false, false) => {
                        let (mut a, mut b) = (a.clone(), b.clone());
                        a.sort_unstable();
                        b.sort_unstable();
                        parts.push((a, b));
                    }
                    (false, true) => e0[0].extend(a),
                    (true, false) => e0[1].extend(b),
                    (true, true) => {}
                }
            }
            parts.sort();
            e0[0].sort_unstable();
            e0[1].sort_unstable();
            out.push(ranking::cost_terms(&f, cover_radius, cover_reach, &parts, &e0));
        }
        Ok(out)
    })
}

/// continuation(beyond_points, beyond_offsets, beyond_depths, points, offsets, depths,
///              toward_points, toward_offsets, toward_depths) -> (scores, drift)
///
/// How each contour of a slice goes on toward the other slice of an interspace, given the
/// slice beyond it (`toposlice_core::rank::continuation`): its continuation score (one per
/// contour) and its drift toward each contour of the other slice (row-major, contours × the
/// other slice's contours).
#[pyfunction]
#[allow(clippy::too_many_arguments)]
pub fn continuation(
    py: Python<'_>,
    beyond_points: numpy::PyReadonlyArray2<'_, f64>,
    beyond_offsets: Vec<usize>,
    beyond_depths: Vec<usize>,
    points: numpy::PyReadonlyArray2<'_, f64>,
    offsets: Vec<usize>,
    depths: Vec<usize>,
    toward_points: numpy::PyReadonlyArray2<'_, f64>,
    toward_offsets: Vec<usize>,
    toward_depths: Vec<usize>,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let b = contours(&beyond_points, &beyond_offsets)?;
    let x = contours(&points, &offsets)?;
    let t = contours(&toward_points, &toward_offsets)?;
    guarded(py, move || {
        let c = ranking::continuation(&b, &beyond_depths, &x, &depths, &t, &toward_depths)?;
        Ok((c.scores, c.drift))
    })
}

/// priced_programme(sizes, lists, handle, short_handle, component, speck, start, last_group,
///                  levels) -> (cost, path, prefix)
///
/// The priced whole-stack programme (`toposlice_core::priced`): `lists[i]` the (cost,
/// components) of interspace `i`'s listed candidates, `start` the first slice's contour
/// labels, `last_group` the last slice's end regions (None: each contour capped alone),
/// `levels[k]` what each contour of slice `k` makes of its piece: 2 significant, 1 speck,
/// 0 cavity (None: all significant). `seconds`: a time limit, past which a TooLargeError.
#[pyfunction]
#[pyo3(signature = (sizes, lists, handle, short_handle, component, speck, start, last_group, levels, seconds=None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn priced_programme(
    py: Python<'_>,
    sizes: Vec<usize>,
    lists: Vec<Vec<(f64, Vec<(Vec<usize>, Vec<usize>)>)>>,
    handle: f64,
    short_handle: f64,
    component: f64,
    speck: f64,
    start: Vec<usize>,
    last_group: Option<Vec<usize>>,
    levels: Vec<Option<Vec<u8>>>,
    seconds: Option<f64>,
) -> PyResult<(f64, Vec<usize>, Vec<f64>)> {
    let (shape, prices, deadline) = programme_inputs(sizes, start, last_group, levels, [handle, short_handle, component, speck], seconds)?;
    let out = guarded(py, move || toposlice_core::priced::priced_programme_until(&shape, &lists, prices, deadline))?;
    Ok((out.cost, out.path, out.prefix))
}

/// priced_marginals(sizes, lists, handle, short_handle, component, speck, start, last_group,
///                  levels, seconds=None) -> marginals
///
/// The programme's max-marginals (`toposlice_core::priced::priced_marginals`):
/// `marginals[i][j]`, the least priced cost of a whole-stack path whose candidate at
/// interspace `i` is `lists[i][j]`. The arguments are [`priced_programme`]'s.
#[pyfunction]
#[pyo3(signature = (sizes, lists, handle, short_handle, component, speck, start, last_group, levels, seconds=None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn priced_marginals(
    py: Python<'_>,
    sizes: Vec<usize>,
    lists: Vec<Vec<(f64, Vec<(Vec<usize>, Vec<usize>)>)>>,
    handle: f64,
    short_handle: f64,
    component: f64,
    speck: f64,
    start: Vec<usize>,
    last_group: Option<Vec<usize>>,
    levels: Vec<Option<Vec<u8>>>,
    seconds: Option<f64>,
) -> PyResult<Vec<Vec<f64>>> {
    let (shape, prices, deadline) = programme_inputs(sizes, start, last_group, levels, [handle, short_handle, component, speck], seconds)?;
    guarded(py, move || toposlice_core::priced::priced_marginals(&shape, &lists, prices, deadline))
}

/// The programmes' inputs, checked: the stack's shape, the prices (handle, short handle,
/// component, speck; each finite and >= 0) and the deadline `seconds` from now.
#[allow(clippy::type_complexity)]
fn programme_inputs(sizes: Vec<usize>, start: Vec<usize>, last_group: Option<Vec<usize>>, levels: Vec<Option<Vec<u8>>>,
                    prices: [f64; 4], seconds: Option<f64>)
                    -> PyResult<(toposlice_core::priced::StackShape, toposlice_core::priced::Prices, Option<std::time::Instant>)> {
    let deadline = match seconds {
        None => None,
        Some(t) if t.is_finite() && t >= 0.0 => Some(std::time::Instant::now() + std::time::Duration::from_secs_f64(t.min(1e9))),
        Some(t) => return Err(out_of_range(format!("seconds must be a finite number >= 0, got {t}"))),
    };
    for (name, v) in ["handle", "short_handle", "component", "speck"].into_iter().zip(prices) {
        if !v.is_finite() || v < 0.0 {
            return Err(out_of_range(format!("price {name:?} must be a finite number >= 0, got {v}")));
        }
    }
    let [handle, short_handle, component, speck] = prices;
    Ok((toposlice_core::priced::StackShape { sizes, start, last_group, levels },
        toposlice_core::priced::Prices { handle, short_handle, component, speck }, deadline))
}
