//! The morph of one component (the core's `morph`): contours in, the checked part out.

use pyo3::prelude::*;
use toposlice_core::geometry::Pt;
use toposlice_core::morph::{self, Blend, Contour, Extractor, Grid};

use crate::convert::{array2, check_offsets, contour_slices, faces_of, points3_of, points_of};
use crate::errors::{argument, out_of_range};
use crate::guarded;

/// The blends by name, as `toposlice.mesh.morph` names them.
pub const BLENDS: [&str; 3] = ["dome", "linear", "hermite"];
/// The extractions by name.
pub const EXTRACTORS: [&str; 3] = ["auto", "cubes", "tetrahedra"];

fn allowed(what: &str, got: &str, names: &[&str]) -> PyErr {
    out_of_range(format!("unknown {what} {got:?}; allowed: {}", names.iter().map(|n| format!("'{n}'")).collect::<Vec<_>>().join(", ")))
}

/// An extraction by name.
fn extractor_of(name: &str) -> PyResult<Extractor> {
    match name {
        "auto" => Ok(Extractor::Auto),
        "cubes" => Ok(Extractor::Cubes),
        "tetrahedra" => Ok(Extractor::Tetrahedra),
        other => Err(allowed("extractor", other, &EXTRACTORS)),
    }
}

/// Points and offsets → contours (offsets checked, at least one point each).
fn contours_of(points: &numpy::PyReadonlyArray2<'_, f64>, offsets: &[usize]) -> PyResult<Vec<Pt>> {
    let pts = points_of(points)?;
    check_offsets(pts.len(), offsets)?;
    if offsets.first().is_some_and(|&o| o != 0) || offsets.last().is_some_and(|&e| e != pts.len()) {
        return Err(out_of_range("offsets must start at 0 and end at the number of points"));
    }
    Ok(pts)
}

/// The contours `pts[offsets[k]..offsets[k + 1]]` with their signed areas.
fn with_areas<'a>(pts: &'a [Pt], offsets: &[usize], areas: &[f64]) -> Vec<Contour<'a>> {
    offsets.windows(2).zip(areas).map(|(w, &a)| Contour { points: &pts[w[0]..w[1]], signed_area: a }).collect()
}

/// The two sides' contours, checked: offsets that cut the points, one signed area a contour.
fn sides(lower: &numpy::PyReadonlyArray2<'_, f64>, lower_offsets: &[usize], lower_areas: &[f64], upper: &numpy::PyReadonlyArray2<'_, f64>,
         upper_offsets: &[usize], upper_areas: &[f64]) -> PyResult<(Vec<Pt>, Vec<Pt>)> {
    let lo = contours_of(lower, lower_offsets)?;
    let up = contours_of(upper, upper_offsets)?;
    if lower_areas.len() + 1 != lower_offsets.len().max(1) || upper_areas.len() + 1 != upper_offsets.len().max(1) {
        return Err(out_of_range("one signed area per contour"));
    }
    Ok((lo, up))
}

/// What a part call returns to Python: None, or (vertices (V, 3), faces (F, 3), lower loops,
/// upper loops).
type PartOut<'py> = Option<(Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray2<i64>>, Vec<Vec<usize>>, Vec<Vec<usize>>)>;

fn part_out<'py>(py: Python<'py>, got: Option<morph::Morphed>) -> PyResult<PartOut<'py>> {
    let Some(m) = got else { return Ok(None) };
    let (nv, nf) = (m.vertices.len(), m.faces.len());
    Ok(Some((array2(py, m.vertices.into_iter().flatten().collect(), nv, 3)?,
             array2(py, m.faces.into_iter().flat_map(|t| t.map(|x| x as i64)).collect(), nf, 3)?,
             m.lower_loops, m.upper_loops)))
}

type Neighbours<'py> = (numpy::PyReadonlyArray2<'py, f64>, Vec<usize>, f64, numpy::PyReadonlyArray2<'py, f64>, Vec<usize>, f64);

/// morph_part(lower (N, 2), lower_offsets, lower_areas, upper (M, 2), upper_offsets,
///     upper_areas, z0, z1, *, blend, neighbours=None, extractor="auto", resolution=64,
///     max_levels=10, max_nodes=2000000, void=False, onto=False)
///     -> None | (vertices (V, 3), faces (F, 3), lower_loops, upper_loops)
///
/// The morph part of one component (`toposlice.mesh.morph.morph_part`): `blend` one of
/// "dome", "linear", "hermite"; `neighbours` (before points, offsets, h_before, after points,
/// offsets, h_after) for the Hermite blend; the areas are the contours' signed areas. None
/// when the part has not the asked topology (or the heights are equal).
#[pyfunction]
#[pyo3(signature = (lower, lower_offsets, lower_areas, upper, upper_offsets, upper_areas, z0, z1, *, blend, neighbours=None,
                    extractor="auto", resolution=64, max_levels=10, max_nodes=2_000_000, void=false, onto=false))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn morph_part<'py>(py: Python<'py>, lower: numpy::PyReadonlyArray2<'_, f64>, lower_offsets: Vec<usize>, lower_areas: Vec<f64>,
                       upper: numpy::PyReadonlyArray2<'_, f64>, upper_offsets: Vec<usize>, upper_areas: Vec<f64>, z0: f64, z1: f64,
                       blend: &str, neighbours: Option<Neighbours<'_>>, extractor: &str, resolution: usize, max_levels: usize,
                       max_nodes: usize, void: bool, onto: bool)
                       -> PyResult<PartOut<'py>> {
    if !BLENDS.contains(&blend) {
        return Err(allowed("blend", blend, &BLENDS));
    }
    let extractor = extractor_of(extractor)?;
    if !(z0.is_finite() && z1.is_finite()) {
        return Err(out_of_range(format!("the morph's heights must be finite (got {z0} and {z1})")));
    }
    if z0 == z1 {
        return Ok(None); // no height to build in
    }
    if resolution == 0 || max_levels < 3 {
        return Err(out_of_range(format!("resolution must be at least 1 and max_levels at least 3 (got {resolution}, {max_levels})")));
    }
    let (lo, up) = sides(&lower, &lower_offsets, &lower_areas, &upper, &upper_offsets, &upper_areas)?;
    let nb = match neighbours {
        None => None,
        Some((b, bo, hb, a, ao, ha)) => {
            if !(hb.is_finite() && hb > 0.0 && ha.is_finite() && ha > 0.0) {
                return Err(out_of_range(format!("the neighbouring spacings must be positive (got {hb}, {ha})")));
            }
            Some((contours_of(&b, &bo)?, bo, hb, contours_of(&a, &ao)?, ao, ha))
        }
    };
    if blend == "hermite" && nb.is_none() {
        return Err(out_of_range("the hermite blend needs neighbours"));
    }
    let grid = Grid { resolution, max_levels, max_nodes };
    let got = guarded(py, move || {
        let lo_c = with_areas(&lo, &lower_offsets, &lower_areas);
        let up_c = with_areas(&up, &upper_offsets, &upper_areas);
        let nb_refs = nb.as_ref().map(|(b, bo, hb, a, ao, ha)| (contour_slices(b, bo), *hb, contour_slices(a, ao), *ha));
        let blend = match (blend, nb_refs.as_ref()) {
            ("dome", _) => Blend::Dome,
            ("hermite", Some((b, hb, a, ha))) => Blend::Hermite { before: b, h_before: *hb, after: a, h_after: *ha },
            _ => Blend::Linear,
        };
        Ok(morph::morph_part(&lo_c, &up_c, z0, z1, blend, extractor, &grid, void, onto))
    })?;
    part_out(py, got)
}

/// extract_part(phi (nx, ny, nl), xs, ys, ts, delta, lower (N, 2), lower_offsets, lower_areas,
///     upper (M, 2), upper_offsets, upper_areas, z0, z1, *, extractor="auto", void=False,
///     onto=False) -> None | (vertices (V, 3), faces (F, 3), lower_loops, upper_loops)
///
/// The part from levels made by the caller (`toposlice.mesh.morph`'s aligned and corridor
/// variants): the nodes within `delta` of the zero set moved outside, the zero set extracted,
/// checked and placed as `morph_part` does.
#[pyfunction]
#[pyo3(signature = (phi, xs, ys, ts, delta, lower, lower_offsets, lower_areas, upper, upper_offsets, upper_areas, z0, z1, *,
                    extractor="auto", void=false, onto=false))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn extract_part<'py>(py: Python<'py>, phi: numpy::PyReadonlyArray3<'_, f64>, xs: Vec<f64>, ys: Vec<f64>, ts: Vec<f64>, delta: f64,
                         lower: numpy::PyReadonlyArray2<'_, f64>, lower_offsets: Vec<usize>, lower_areas: Vec<f64>,
                         upper: numpy::PyReadonlyArray2<'_, f64>, upper_offsets: Vec<usize>, upper_areas: Vec<f64>, z0: f64, z1: f64,
                         extractor: &str, void: bool, onto: bool)
                         -> PyResult<PartOut<'py>> {
    let extractor = extractor_of(extractor)?;
    let shape = phi.as_array().shape().to_vec();
    if shape != [xs.len(), ys.len(), ts.len()] {
        return Err(argument(format!("phi must have shape (len(xs), len(ys), len(ts)) = ({}, {}, {}), got {shape:?}",
                                    xs.len(), ys.len(), ts.len())));
    }
    if !(z0.is_finite() && z1.is_finite() && delta.is_finite()) {
        return Err(out_of_range(format!("the heights and delta must be finite (got {z0}, {z1}, {delta})")));
    }
    let field: Vec<f64> = phi.as_array().iter().copied().collect(); // (C order)
    let (lo, up) = sides(&lower, &lower_offsets, &lower_areas, &upper, &upper_offsets, &upper_areas)?;
    let got = guarded(py, move || {
        let lo_c = with_areas(&lo, &lower_offsets, &lower_areas);
        let up_c = with_areas(&up, &upper_offsets, &upper_areas);
        Ok(morph::extract_part(field, &xs, &ys, &ts, delta, z0, z1, &lo_c, &up_c, false, extractor, void, onto))
    })?;
    part_out(py, got)
}

/// onto_contours(vertices (V, 3), faces (F, 3), loops, contours) -> vertices (V, 3): each loop's
/// vertices (`loops[k]`, ids) moved to their nearest points of `contours[k]` ((n, 2)) in x and
/// y, except where a face of the part would turn over (the core's `morph::onto_contours`).
#[pyfunction]
pub fn onto_contours<'py>(py: Python<'py>, vertices: numpy::PyReadonlyArray2<'_, f64>, faces: numpy::PyReadonlyArray2<'_, i64>,
                          loops: Vec<Vec<usize>>, contours: Vec<numpy::PyReadonlyArray2<'_, f64>>)
                          -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let v = points3_of(&vertices)?;
    let f = faces_of(&faces, v.len())?;
    if loops.len() != contours.len() {
        return Err(argument(format!("one contour per loop ({} loops, {} contours)", loops.len(), contours.len())));
    }
    if loops.iter().flatten().any(|&x| x >= v.len()) {
        return Err(argument("a loop refers to a vertex that does not exist"));
    }
    let cs: Vec<Vec<Pt>> = contours.iter().map(points_of).collect::<PyResult<_>>()?;
    if cs.iter().any(|c| c.is_empty()) {
        return Err(out_of_range("a contour has no points"));
    }
    let n = v.len();
    let out = guarded(py, move || {
        let pairs: Vec<(&[usize], &[Pt])> = loops.iter().zip(&cs).map(|(l, c)| (l.as_slice(), c.as_slice())).collect();
        Ok(morph::onto_contours(&v, &f, &pairs))
    })?;
    array2(py, out.into_iter().flatten().collect(), n, 3)
}
