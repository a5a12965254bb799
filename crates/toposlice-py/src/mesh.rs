//! Triangle meshes: bands between contours, crossings and their untangling, components, and
//! the topology report.

use pyo3::prelude::*;
use toposlice_core::meshcheck;
use toposlice_core::meshtopo;
use toposlice_core::CoreError;

use crate::convert::{array2, faces_of, index_rows, points3_of, points_of};
use crate::errors::{argument, out_of_range};
use crate::guarded;

fn at_least_three(n: usize, m: usize) -> PyResult<()> {
    if n < 3 || m < 3 {
        return Err(out_of_range("a contour to tile needs at least 3 points"));
    }
    Ok(())
}

/// tile(lower, z_lower, upper, z_upper) -> (area, faces (F, 3) int64)
///
/// The minimal-area band of triangles between two contours (Fuchs, Kedem, Uselton), with
/// vertex indices into [lower..., upper...].
#[pyfunction]
pub fn tile<'py>(py: Python<'py>, lower: numpy::PyReadonlyArray2<'_, f64>, z_lower: f64, upper: numpy::PyReadonlyArray2<'_, f64>, z_upper: f64)
                 -> PyResult<(f64, Bound<'py, numpy::PyArray2<i64>>)> {
    let (p, q) = (points_of(&lower)?, points_of(&upper)?);
    at_least_three(p.len(), q.len())?;
    let (cost, faces) = guarded(py, move || {
        let (cost, j, moves) = toposlice_core::tiling::optimal_tiling(&p, z_lower, &q, z_upper);
        Ok((cost, toposlice_core::tiling::tiling_faces(p.len(), q.len(), j, &moves)))
    })?;
    Ok((cost, face_array(py, faces)?))
}

/// Faces as an (F, 3) int64 array.
fn face_array<'py>(py: Python<'py>, faces: Vec<[usize; 3]>) -> PyResult<Bound<'py, numpy::PyArray2<i64>>> {
    let n = faces.len();
    array2(py, faces.into_iter().flat_map(|t| t.map(|x| x as i64)).collect(), n, 3)
}

/// tile3(lower, upper) -> (area, faces): as `tile` for closed 3D polylines ((m, 3), (n, 3)).
#[pyfunction]
pub fn tile3<'py>(py: Python<'py>, lower: numpy::PyReadonlyArray2<'_, f64>, upper: numpy::PyReadonlyArray2<'_, f64>)
                  -> PyResult<(f64, Bound<'py, numpy::PyArray2<i64>>)> {
    let (p, q) = (points3_of(&lower)?, points3_of(&upper)?);
    at_least_three(p.len(), q.len())?;
    let (cost, faces) = guarded(py, move || {
        let (cost, j, moves) = toposlice_core::tiling::optimal_tiling_3d(&p, &q);
        Ok((cost, toposlice_core::tiling::tiling_faces(p.len(), q.len(), j, &moves)))
    })?;
    Ok((cost, face_array(py, faces)?))
}

/// stitch3(lower, upper) -> faces: a fast band between two loops that run close to each other
/// (arc-length parametric tiling), faces as `tile3` gives them.
#[pyfunction]
pub fn stitch3<'py>(py: Python<'py>, lower: numpy::PyReadonlyArray2<'_, f64>, upper: numpy::PyReadonlyArray2<'_, f64>)
                   -> PyResult<Bound<'py, numpy::PyArray2<i64>>> {
    let (p, q) = (points3_of(&lower)?, points3_of(&upper)?);
    at_least_three(p.len(), q.len())?;
    let faces = guarded(py, move || {
        let (j, moves) = toposlice_core::tiling::parametric_tiling_3d(&p, &q);
        Ok(toposlice_core::tiling::tiling_faces(p.len(), q.len(), j, &moves))
    })?;
    face_array(py, faces)
}

/// self_intersections(vertices (V, 3), faces (F, 3), limit, active=None) -> list of (i, j)
/// face pairs that share no edge and intersect (only pairs with an `active` face, if given).
#[pyfunction]
#[pyo3(signature = (vertices, faces, limit, active=None))]
pub fn self_intersections(py: Python<'_>, vertices: numpy::PyReadonlyArray2<'_, f64>, faces: numpy::PyReadonlyArray2<'_, i64>, limit: usize,
                          active: Option<numpy::PyReadonlyArray1<'_, bool>>) -> PyResult<Vec<(usize, usize)>> {
    let verts = points3_of(&vertices)?;
    let fs = faces_of(&faces, verts.len())?;
    let active: Option<Vec<bool>> = active.map(|a| a.as_array().to_vec());
    if active.as_ref().is_some_and(|a| a.len() != fs.len()) {
        return Err(argument("active must have one flag per face"));
    }
    guarded(py, move || Ok(meshcheck::self_intersections_among(&verts, &fs, active.as_deref(), limit)))
}

/// mesh_topology(vertices (V, 3), faces (F, 3), crossing_limit=None) -> dict
///
/// The topology of the mesh once its vertices are merged by float32 position (what an STL
/// reader sees): closed, oriented, vertex_manifold, components, euler, genus (or None),
/// boundary_edges, crossings (None unless `crossing_limit`), merged_vertices,
/// degenerate_faces.
#[pyfunction]
#[pyo3(signature = (vertices, faces, crossing_limit=None))]
pub fn mesh_topology<'py>(py: Python<'py>, vertices: numpy::PyReadonlyArray2<'_, f64>, faces: numpy::PyReadonlyArray2<'_, i64>,
                          crossing_limit: Option<usize>) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    let verts = points3_of(&vertices)?;
    let fs = faces_of(&faces, verts.len())?;
    let t = guarded(py, move || Ok(meshtopo::mesh_topology(&verts, &fs, crossing_limit)))?;
    let d = pyo3::types::PyDict::new(py);
    d.set_item("closed", t.closed)?;
    d.set_item("oriented", t.oriented)?;
    d.set_item("vertex_manifold", t.vertex_manifold)?;
    d.set_item("components", t.components)?;
    d.set_item("cavities", t.cavities)?;
    d.set_item("euler", t.euler)?;
    d.set_item("genus", t.genus)?;
    d.set_item("boundary_edges", t.boundary_edges)?;
    d.set_item("crossings", t.crossings)?;
    d.set_item("merged_vertices", t.merged_vertices)?;
    d.set_item("degenerate_faces", t.degenerate_faces)?;
    Ok(d)
}

/// written_degenerate(vertices (V, 3), faces (F, 3), active=None) -> face indices (ascending)
/// that float32 coordinates make degenerate (two corners at one position, or zero area).
#[pyfunction]
#[pyo3(signature = (vertices, faces, active=None))]
pub fn written_degenerate<'py>(py: Python<'py>, vertices: numpy::PyReadonlyArray2<'_, f64>, faces: numpy::PyReadonlyArray2<'_, i64>,
                               active: Option<numpy::PyReadonlyArray1<'_, bool>>) -> PyResult<Bound<'py, numpy::PyArray1<i64>>> {
    let verts = points3_of(&vertices)?;
    let fs = faces_of(&faces, verts.len())?;
    let active: Option<Vec<bool>> = active.map(|a| a.as_array().to_vec());
    if active.as_ref().is_some_and(|a| a.len() != fs.len()) {
        return Err(argument("active must have one flag per face"));
    }
    let out = guarded(py, move || Ok(meshtopo::written_degenerate(&verts, &fs, active.as_deref())))?;
    Ok(numpy::PyArray1::from_vec(py, out.into_iter().map(|x| x as i64).collect()))
}

/// weld_float32(vertices (V, 3)) -> (merged (U, 3), index (V,)): vertices merged by float32
/// position, in order of first appearance, and the merged index of each vertex.
#[pyfunction]
pub fn weld_float32<'py>(py: Python<'py>, vertices: numpy::PyReadonlyArray2<'_, f64>)
                         -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray1<i64>>)> {
    let verts = points3_of(&vertices)?;
    let (w, map) = guarded(py, move || Ok(meshtopo::weld_float32(&verts)))?;
    let n = w.len();
    Ok((array2(py, w.into_iter().flatten().collect(), n, 3)?, numpy::PyArray1::from_vec(py, map.into_iter().map(|x| x as i64).collect())))
}

/// coincident_vertices(vertices (V, 3)) -> list of (k,) int64 arrays: the groups of two or
/// more vertices that share a float32 position, ids ascending, in order of first appearance.
#[pyfunction]
pub fn coincident_vertices<'py>(py: Python<'py>, vertices: numpy::PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Bound<'py, numpy::PyArray1<i64>>>> {
    let verts = points3_of(&vertices)?;
    let groups = guarded(py, move || Ok(meshtopo::coincident_vertices(&verts)))?;
    Ok(groups.into_iter().map(|g| numpy::PyArray1::from_vec(py, g.into_iter().map(|x| x as i64).collect())).collect())
}

/// untangle_by_flips(vertices (V, 3), faces (F, 3), protected (E, 2), movable (V,), rounds,
///     known=None) -> (vertices, faces, crossings left); `known`: the crossing pairs, if found
#[pyfunction]
#[pyo3(signature = (vertices, faces, protected, movable, rounds, known=None))]
pub fn untangle_by_flips<'py>(py: Python<'py>, vertices: numpy::PyReadonlyArray2<'_, f64>, faces: numpy::PyReadonlyArray2<'_, i64>,
                              protected: numpy::PyReadonlyArray2<'_, i64>, movable: numpy::PyReadonlyArray1<'_, bool>, rounds: usize,
                              known: Option<Vec<(usize, usize)>>)
                              -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray2<i64>>, usize)> {
    let verts = points3_of(&vertices)?;
    let movable: Vec<bool> = movable.as_array().to_vec();
    if movable.len() != verts.len() {
        return Err(argument("movable must have one flag per vertex"));
    }
    let nv = verts.len();
    let fs = faces_of(&faces, nv)?;
    let prot: Vec<(usize, usize)> = index_rows::<2>(&protected, nv, "protected edge")?.into_iter().map(|[a, b]| (a, b)).collect();
    let (verts, fs, left) = guarded(py, move || {
        let (mut verts, mut fs) = (verts, fs);
        if let Some(k) = &known {
            if k.iter().any(|&(a, b)| a >= fs.len() || b >= fs.len()) {
                return Err(CoreError::InvalidArgument("a known crossing pair refers to a face that does not exist".into()));
            }
        }
        let left = meshcheck::untangle_by_flips(&mut verts, &mut fs, &prot, &movable, rounds, known.as_deref());
        Ok((verts, fs, left))
    })?;
    let (n, nv) = (fs.len(), verts.len());
    let flat: Vec<i64> = fs.into_iter().flat_map(|t| t.map(|x| x as i64)).collect();
    Ok((array2(py, verts.into_iter().flatten().collect(), nv, 3)?, array2(py, flat, n, 3)?, left))
}

/// boundary_loops(faces (F, 3)) -> list of vertex loops, or None (the core's
/// `meshcheck::boundary_loops`).
#[pyfunction]
pub fn boundary_loops(py: Python<'_>, faces: numpy::PyReadonlyArray2<'_, i64>) -> PyResult<Option<Vec<Vec<usize>>>> {
    let fs = faces_of(&faces, usize::MAX)?;
    guarded(py, move || Ok(meshcheck::boundary_loops(&fs)))
}

/// euler_characteristic(faces (F, 3)) -> (V - E + F, V) over the vertices the faces use.
#[pyfunction]
pub fn euler_characteristic(py: Python<'_>, faces: numpy::PyReadonlyArray2<'_, i64>) -> PyResult<(i64, usize)> {
    let fs = faces_of(&faces, usize::MAX)?;
    guarded(py, move || Ok(meshcheck::euler_characteristic(&fs)))
}

/// graph_components(n, a (E,), b (E,)) -> labels (n,): the smallest node of each node's
/// component in the graph with edges (a[k], b[k]).
#[pyfunction]
pub fn graph_components<'py>(py: Python<'py>, n: usize, a: numpy::PyReadonlyArray1<'_, i64>, b: numpy::PyReadonlyArray1<'_, i64>)
                             -> PyResult<Bound<'py, numpy::PyArray1<i64>>> {
    let conv = |x: &numpy::PyReadonlyArray1<'_, i64>| -> PyResult<Vec<usize>> {
        x.as_array().iter().map(|&v| if v >= 0 && (v as usize) < n { Ok(v as usize) } else {
            Err(out_of_range(format!("node {v} out of range 0..{n}")))
        }).collect()
    };
    let (a, b) = (conv(&a)?, conv(&b)?);
    if a.len() != b.len() {
        return Err(out_of_range("edge lists of different lengths"));
    }
    let lab = guarded(py, move || Ok(meshcheck::graph_components(n, &a, &b)))?;
    Ok(numpy::PyArray1::from_vec(py, lab.into_iter().map(|x| x as i64).collect()))
}

/// marching_cubes(phi (nx, ny, nz) float64, xs, ys, zs, zero_rel) -> (vertices (V, 3), faces (F, 3)):
/// the zero set of the field (positive inside), outward, by marching cubes (the core's
/// `marching`).
#[pyfunction]
pub fn marching_cubes<'py>(py: Python<'py>, phi: numpy::PyReadonlyArray3<'_, f64>, xs: Vec<f64>, ys: Vec<f64>, zs: Vec<f64>,
                           zero_rel: f64) -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray2<i64>>)> {
    extract(py, phi, xs, ys, zs, zero_rel, toposlice_core::marching::marching_cubes)
}

/// marching_tetrahedra(phi (nx, ny, nz) float64, xs, ys, zs, zero_rel) -> (vertices (V, 3), faces (F, 3)):
/// the zero set of the field (positive inside), outward, by marching tetrahedra (the core's
/// `marching`).
#[pyfunction]
pub fn marching_tetrahedra<'py>(py: Python<'py>, phi: numpy::PyReadonlyArray3<'_, f64>, xs: Vec<f64>, ys: Vec<f64>, zs: Vec<f64>,
                               zero_rel: f64)
                               -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray2<i64>>)> {
    extract(py, phi, xs, ys, zs, zero_rel, toposlice_core::marching::marching_tetrahedra)
}

type Extractor = fn(&[f64], &[f64], &[f64], &[f64], f64) -> (Vec<[f64; 3]>, Vec<[usize; 3]>);

/// One extraction of the zero set, its inputs checked.
fn extract<'py>(py: Python<'py>, phi: numpy::PyReadonlyArray3<'_, f64>, xs: Vec<f64>, ys: Vec<f64>, zs: Vec<f64>,
                zero_rel: f64, how: Extractor)
                -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray2<i64>>)> {
    let a = phi.as_array();
    let shape = a.shape().to_vec();
    if shape != [xs.len(), ys.len(), zs.len()] {
        return Err(argument(format!("phi has shape {shape:?}, the axes {} x {} x {}", xs.len(), ys.len(), zs.len())));
    }
    if !a.iter().all(|v| v.is_finite()) || !(zero_rel.is_finite() && zero_rel >= 0.0) {
        return Err(argument("phi and zero_rel must be finite (zero_rel >= 0)"));
    }
    let flat: Vec<f64> = a.iter().copied().collect(); // row-major (C order): (i * ny + j) * nz + k
    let (v, f) = guarded(py, move || Ok(how(&flat, &xs, &ys, &zs, zero_rel)))?;
    let (nv, nf) = (v.len(), f.len());
    Ok((array2(py, v.into_iter().flatten().collect(), nv, 3)?,
        array2(py, f.into_iter().flat_map(|t| t.map(|x| x as i64)).collect(), nf, 3)?))
}

/// voxelize(vertices (V, 3) float64 in index coordinates, faces (F, 3) int64, shape (3,)) ->
/// mask (nx, ny, nz) uint8: 1 where the winding number of the closed, outward mesh is
/// positive at the voxel centre (voxel (i, j, k) centred at (i, j, k); the core's `voxelize`).
#[pyfunction]
pub fn voxelize<'py>(py: Python<'py>, vertices: numpy::PyReadonlyArray2<'_, f64>, faces: numpy::PyReadonlyArray2<'_, i64>,
                     shape: [usize; 3]) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
    let v = points3_of(&vertices)?;
    let f = faces_of(&faces, v.len())?;
    let flat = guarded(py, move || toposlice_core::voxelize::voxelize(&v, &f, shape))?;
    let a = numpy::ndarray::Array3::from_shape_vec(shape, flat)
        .map_err(|e| argument(format!("mask of shape {shape:?}: {e}")))?;
    Ok(numpy::PyArray3::from_owned_array(py, a))
}

/// hermite_bands(vertices (V, 3), faces (F, 3), fixed (V,) bool, tangents (k, 3), base_pairs)
///     -> (vertices (V', 3), faces (F', 3), crossings or None)
///
/// tangent_sums(vertices (V, 3), faces (F, 3), n_fixed) -> (ids (k,), up_sum (k, 3),
/// up_n (k,), down_sum (k, 3), down_n (k,)): what the faces contribute to the vertical
/// tangents of the input points (`toposlice_core::hermite::tangent_sums`).
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn tangent_sums<'py>(py: Python<'py>, vertices: numpy::PyReadonlyArray2<'_, f64>, faces: numpy::PyReadonlyArray2<'_, i64>,
                         n_fixed: usize)
                         -> PyResult<(Bound<'py, numpy::PyArray1<i64>>, Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray1<f64>>,
                                      Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray1<f64>>)> {
    let verts = points3_of(&vertices)?;
    let fs = faces_of(&faces, verts.len())?;
    if n_fixed > verts.len() {
        return Err(out_of_range("n_fixed is more than the vertices"));
    }
    let (ids, up, up_n, down, down_n) = guarded(py, move || Ok(toposlice_core::hermite::tangent_sums(&verts, &fs, n_fixed)))?;
    let k = ids.len();
    Ok((numpy::PyArray1::from_vec(py, ids.into_iter().map(|x| x as i64).collect()),
        array2(py, up.into_iter().flatten().collect(), k, 3)?, numpy::PyArray1::from_vec(py, up_n),
        array2(py, down.into_iter().flatten().collect(), k, 3)?, numpy::PyArray1::from_vec(py, down_n)))
}

/// Interpolating smoothing of the band faces (`toposlice_core::hermite`): the fixed vertices
/// are the first k, `tangents` their vertical tangents, `base_pairs` the crossing face pairs
/// of the input (inherited). Crossings are None when nothing was refined.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn hermite_bands<'py>(py: Python<'py>, vertices: numpy::PyReadonlyArray2<'_, f64>, faces: numpy::PyReadonlyArray2<'_, i64>,
                          fixed: numpy::PyReadonlyArray1<'_, bool>, tangents: numpy::PyReadonlyArray2<'_, f64>,
                          base_pairs: Vec<(usize, usize)>)
                          -> PyResult<(Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray2<i64>>, Option<Vec<(usize, usize)>>)> {
    let verts = points3_of(&vertices)?;
    let fs = faces_of(&faces, verts.len())?;
    let fixed: Vec<bool> = fixed.as_array().to_vec();
    let t = points3_of(&tangents)?;
    if fixed.len() != verts.len() {
        return Err(argument("fixed must have one flag per vertex"));
    }
    if fixed.iter().take(t.len()).any(|&x| !x) || fixed.iter().skip(t.len()).any(|&x| x) {
        return Err(argument("the fixed vertices must be the first ones, one tangent each"));
    }
    if base_pairs.iter().any(|&(a, b)| a >= fs.len() || b >= fs.len()) {
        return Err(out_of_range("a base pair names a face out of range"));
    }
    let r = guarded(py, move || Ok(toposlice_core::hermite::hermite_bands(&verts, &fs, &fixed, &t, &base_pairs)))?;
    let (nv, nf) = (r.vertices.len(), r.faces.len());
    Ok((array2(py, r.vertices.into_iter().flatten().collect(), nv, 3)?,
        array2(py, r.faces.into_iter().flatten().map(|x| x as i64).collect(), nf, 3)?, r.crossings))
}

/// What `block_checks` gives: the used vertex ids, the faces on them, their positions, whether
/// two share a float32 position, the crossing pairs and the degenerate faces.
type BlockChecks<'py> = (Bound<'py, numpy::PyArray1<i64>>, Bound<'py, numpy::PyArray2<i64>>, Bound<'py, numpy::PyArray2<f64>>, bool,
                         Vec<(usize, usize)>, Bound<'py, numpy::PyArray1<i64>>);

/// block_checks(base (N, 3), own (K, 3), faces (F, 3), limit) -> (ids (U,), faces (F, 3),
/// vertices (U, 3), coincident, crossing pairs, degenerate faces (D,))
///
/// A block's checks in one call: the vertices its faces use (ids into `base` then `own`,
/// ascending) with the faces renumbered on them; whether two of them share a float32
/// position (then no pair or degenerate face is looked for: they are moved apart first);
/// else the crossing pairs and the degenerate faces as a float32 file has them.
#[pyfunction]
pub fn block_checks<'py>(py: Python<'py>, base: numpy::PyReadonlyArray2<'_, f64>, own: numpy::PyReadonlyArray2<'_, f64>,
                         faces: numpy::PyReadonlyArray2<'_, i64>, limit: usize) -> PyResult<BlockChecks<'py>> {
    let (b, o) = (base.as_array(), own.as_array());
    if b.ncols() != 3 || o.ncols() != 3 {
        return Err(argument("base and own must have shape (n, 3)"));
    }
    let nb = b.nrows();
    let fs = faces_of(&faces, nb + o.nrows())?;
    // (the used rows gathered here: the stack's points are not copied whole)
    let (ids, fc) = meshtopo::used_ids(&fs, nb + o.nrows());
    let verts: Vec<[f64; 3]> = ids
        .iter()
        .map(|&v| if v < nb { [b[[v, 0]], b[[v, 1]], b[[v, 2]]] } else { [o[[v - nb, 0]], o[[v - nb, 1]], o[[v - nb, 2]]] })
        .collect();
    let (verts, fc, (coincident, pairs, flat)) = guarded(py, move || {
        let got = meshtopo::block_checks(&verts, &fc, limit);
        Ok((verts, fc, got))
    })?;
    let (nu, nf) = (verts.len(), fc.len());
    Ok((
        numpy::PyArray1::from_vec(py, ids.into_iter().map(|x| x as i64).collect()),
        array2(py, fc.into_iter().flatten().map(|x| x as i64).collect(), nf, 3)?,
        array2(py, verts.into_iter().flatten().collect(), nu, 3)?,
        coincident,
        pairs,
        numpy::PyArray1::from_vec(py, flat.into_iter().map(|x| x as i64).collect()),
    ))
}
