//! The geometry of one slice: defects, containment trees, keyholes, nearest points, signed
//! distances.

use pyo3::prelude::*;
use toposlice_core::geometry;

use crate::convert::{array2, check_offsets, contour_slices, points_of};
use crate::errors::out_of_range;
use crate::guarded;

pub type RawDefect = (&'static str, &'static str, usize, usize, usize, usize, f64, f64);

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
pub fn slice_defects(py: Python<'_>, points: numpy::PyReadonlyArray2<'_, f64>, offsets: Vec<usize>, tol: f64) -> PyResult<Vec<RawDefect>> {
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
pub fn containment_parents(py: Python<'_>, points: numpy::PyReadonlyArray2<'_, f64>, offsets: Vec<usize>, tol: f64) -> PyResult<(Vec<i64>, Option<RawDefect>)> {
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
pub fn split_self_touching<'py>(py: Python<'py>, points: numpy::PyReadonlyArray2<'_, f64>, tol: f64) -> PyResult<Vec<Bound<'py, numpy::PyArray2<f64>>>> {
    let pts = points_of(&points)?;
    let rings = guarded(py, move || Ok(geometry::split_self_touching(&pts, geometry::Tolerance { dist: tol })))?;
    rings
        .into_iter()
        .map(|r| {
            let n = r.len();
            array2(py, r.into_iter().flatten().collect(), n, 2)
        })
        .collect()
}

/// inside_region(points (m, 2), contour points (N, 2), offsets) -> (m,) bool: whether each
/// point lies in the even-odd region of the contours (contour k is points[offsets[k]:offsets[k+1]]).
#[pyfunction]
pub fn inside_region<'py>(py: Python<'py>, points: numpy::PyReadonlyArray2<'_, f64>, contours: numpy::PyReadonlyArray2<'_, f64>,
                          offsets: Vec<usize>) -> PyResult<Bound<'py, numpy::PyArray1<bool>>> {
    let (pts, cps) = (points_of(&points)?, points_of(&contours)?);
    check_offsets(cps.len(), &offsets)?;
    let inside = guarded(py, move || Ok(geometry::inside_region(&pts, &contour_slices(&cps, &offsets))))?;
    Ok(numpy::PyArray1::from_vec(py, inside))
}

/// nearest_on_polygon(points (m, 2), polygon (n, 2)) -> (nearest (m, 2), distance (m,))
#[pyfunction]
pub fn nearest_on_polygon<'py>(py: Python<'py>, points: numpy::PyReadonlyArray2<'_, f64>, polygon: numpy::PyReadonlyArray2<'_, f64>)
                               -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray1<f64>>)> {
    let (pts, poly) = (points_of(&points)?, points_of(&polygon)?);
    if poly.is_empty() {
        return Err(out_of_range("the polygon has no points"));
    }
    let r = guarded(py, move || Ok(geometry::nearest_on_polygon(&pts, &poly)))?;
    let m = r.len();
    let near: Vec<f64> = r.iter().flat_map(|(q, _)| [q[0], q[1]]).collect();
    let dist: Vec<f64> = r.iter().map(|(_, d)| *d).collect();
    Ok((array2(py, near, m, 2)?, numpy::PyArray1::from_vec(py, dist)))
}

/// signed_distance_grid(points (N, 2), offsets, xs (nx,), ys (ny,)) -> (nx, ny) float64
///
/// Signed distance (positive inside, even-odd) to the region bounded by the contours, at
/// grid points (xs[i], ys[j]); xs and ys increasing.
#[pyfunction]
pub fn signed_distance_grid<'py>(py: Python<'py>, points: numpy::PyReadonlyArray2<'_, f64>, offsets: Vec<usize>, xs: Vec<f64>,
                                 ys: Vec<f64>) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let pts = points_of(&points)?;
    check_offsets(pts.len(), &offsets)?;
    let increasing = |v: &[f64]| v.iter().all(|x| x.is_finite()) && v.windows(2).all(|w| w[0] < w[1]);
    if !increasing(&xs) || !increasing(&ys) || xs.len().saturating_mul(ys.len()) > 100_000_000 {
        return Err(out_of_range(format!("grid axes must be finite and increasing, at most 1e8 points ({} x {})", xs.len(), ys.len())));
    }
    let (nx, ny) = (xs.len(), ys.len());
    let g = guarded(py, move || {
        let refs = contour_slices(&pts, &offsets);
        Ok(geometry::signed_distance_grid(&refs, &xs, &ys))
    })?;
    array2(py, g, nx, ny)
}

/// decimal_strings(raw) -> (n,) float64 array | None
///
/// The numbers of a DICOM decimal-string value (backslash-separated, space-padded), each
/// correctly rounded as Python's float gives it; None when a value is not a number (the
/// caller's slower path names it).
#[pyfunction]
pub fn decimal_strings<'py>(py: Python<'py>, raw: &[u8]) -> PyResult<Option<Bound<'py, numpy::PyArray1<f64>>>> {
    Ok(toposlice_core::text::decimal_strings(raw).map(|v| numpy::PyArray1::from_vec(py, v)))
}

/// A slice cleaned by the core: its contours ((n, 2) float64), the input contour of each and
/// each one's parent by containment.
type CleanedSlice<'py> = (Vec<Bound<'py, numpy::PyArray2<f64>>>, Vec<usize>, Vec<i64>);

/// clean_slices(points (N, 2 or 3) float64, contour_offsets, slice_offsets, zs, plane_tol,
/// split_keyholes) -> list of (contours, origin, parents) or None
///
/// The usual path of `toposlice.stack._build_slice` for every slice at once (see the core's
/// `geometry::clean_slices`): None for a slice with anything to name or mend (the interpreter's
/// path then runs on it). Contour k is points[contour_offsets[k]:contour_offsets[k+1]]; slice s
/// holds contours slice_offsets[s]:slice_offsets[s+1], at height zs[s].
#[pyfunction]
#[pyo3(signature = (points, contour_offsets, slice_offsets, zs, plane_tol, split_keyholes))]
pub fn clean_slices<'py>(py: Python<'py>, points: numpy::PyReadonlyArray2<'_, f64>, contour_offsets: Vec<usize>,
                         slice_offsets: Vec<usize>, zs: Vec<f64>, plane_tol: Option<f64>,
                         split_keyholes: bool) -> PyResult<Vec<Option<CleanedSlice<'py>>>> {
    let a = points.as_array();
    let cols = a.ncols();
    if cols != 2 && cols != 3 {
        return Err(out_of_range("points must have shape (n, 2) or (n, 3)"));
    }
    let flat: Vec<f64> = match a.as_slice() {
        Some(s) => s.to_vec(),
        None => a.iter().copied().collect(),
    };
    let got = guarded(py, move || {
        Ok(geometry::clean_slices(&flat, cols, &contour_offsets, &slice_offsets, &zs, plane_tol, split_keyholes))
    })?
    .ok_or_else(|| out_of_range("contour_offsets and slice_offsets must be ascending, within the points, one slice a height"))?;
    got.into_iter()
        .map(|s| {
            s.map(|c| {
                let arrays = c
                    .contours
                    .into_iter()
                    .map(|r| {
                        let n = r.len();
                        array2(py, r.into_iter().flatten().collect(), n, 2)
                    })
                    .collect::<PyResult<Vec<_>>>()?;
                Ok((arrays, c.origin, c.parents))
            })
            .transpose()
        })
        .collect()
}
