//! Conversions between numpy arrays / Python lists and the core's types, with the checks of
//! shape and index that make every core call safe.

use numpy::PyArrayMethods;
use pyo3::prelude::*;
use toposlice_core::geometry::Pt;
use toposlice_core::{ContourTree, CoreError, Side};

use crate::errors::{argument, InfeasibleSingularitiesError};

pub fn side_of(name: &str) -> Option<Side> {
    match name {
        "lower" => Some(Side::Lower),
        "upper" => Some(Side::Upper),
        _ => None,
    }
}

pub fn tree(parents: &[i64], side: Option<Side>) -> Result<ContourTree, CoreError> {
    ContourTree::from_parents_on(parents, side)
}

pub fn singularities(s: Option<i64>) -> PyResult<Option<usize>> {
    match s {
        None => Ok(None),
        Some(v) if v >= 0 => Ok(Some(v as usize)),
        Some(v) => Err(InfeasibleSingularitiesError::new_err(format!("the number of singular points cannot be negative (got {v})"))),
    }
}

/// (n, 2) float64 → points.
pub fn points_of(arr: &numpy::PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Pt>> {
    let a = arr.as_array();
    if a.ncols() != 2 {
        return Err(argument("points must have shape (n, 2)"));
    }
    if let Some(flat) = a.as_slice() {
        return Ok(flat.chunks_exact(2).map(|r| [r[0], r[1]]).collect()); // (C order: one pass)
    }
    Ok(a.rows().into_iter().map(|r| [r[0], r[1]]).collect())
}

/// (n, 3) float64 → points.
pub fn points3_of(a: &numpy::PyReadonlyArray2<'_, f64>) -> PyResult<Vec<[f64; 3]>> {
    let v = a.as_array();
    if v.ncols() != 3 {
        return Err(argument("points must have shape (n, 3)"));
    }
    if let Some(flat) = v.as_slice() {
        return Ok(flat.chunks_exact(3).map(|r| [r[0], r[1], r[2]]).collect()); // (C order: one pass)
    }
    Ok(v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

/// (n, K) int64 → rows of vertex indices, every one below `nv` (`what`: "face", "edge", for
/// the messages).
pub fn index_rows<const K: usize>(a: &numpy::PyReadonlyArray2<'_, i64>, nv: usize, what: &str) -> PyResult<Vec<[usize; K]>> {
    let m = a.as_array();
    if m.ncols() != K {
        return Err(argument(format!("{what}s must have shape (n, {K})")));
    }
    if let Some(flat) = m.as_slice() {
        // (C order: the range checked in one pass over every index, then the rows copied)
        if flat.iter().any(|&x| x < 0 || x as usize >= nv) {
            return Err(argument(format!("a {what} refers to a vertex that does not exist")));
        }
        return Ok(flat.chunks_exact(K).map(|r| std::array::from_fn(|k| r[k] as usize)).collect());
    }
    let mut out = Vec::with_capacity(m.nrows());
    for r in m.rows() {
        if r.iter().any(|&x| x < 0 || x as usize >= nv) {
            return Err(argument(format!("a {what} refers to a vertex that does not exist")));
        }
        out.push(std::array::from_fn(|k| r[k] as usize));
    }
    Ok(out)
}

/// (F, 3) int64 → faces, every index below `nv`.
pub fn faces_of(a: &numpy::PyReadonlyArray2<'_, i64>, nv: usize) -> PyResult<Vec<[usize; 3]>> {
    index_rows::<3>(a, nv, "face")
}

/// Checks that `offsets` cut `npts` points into contours (ascending, within the points).
pub fn check_offsets(npts: usize, offsets: &[usize]) -> PyResult<()> {
    if offsets.windows(2).any(|w| w[0] > w[1]) || offsets.last().is_some_and(|&e| e > npts) {
        return Err(argument("offsets must be ascending and within the points"));
    }
    Ok(())
}

/// Contour k is `pts[offsets[k]..offsets[k + 1]]` (offsets already checked).
pub fn contour_slices<'a>(pts: &'a [Pt], offsets: &[usize]) -> Vec<&'a [Pt]> {
    offsets.windows(2).map(|w| &pts[w[0]..w[1]]).collect()
}

/// A flat vector as an (n, k) numpy array.
pub fn array2<'py, T: numpy::Element>(py: Python<'py>, flat: Vec<T>, n: usize, k: usize) -> PyResult<Bound<'py, numpy::PyArray2<T>>> {
    numpy::PyArray1::from_vec(py, flat).reshape([n, k])
}
