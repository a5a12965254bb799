//! PyO3 bindings of toposlice-core (the `toposlice._core` extension): type conversion and
//! error mapping only, by topic:
//!
//! - [`errors`]: core errors to `toposlice.errors` classes (an exhaustive `match`);
//! - [`convert`]: numpy arrays and lists to the core's types, with shape and index checks;
//! - [`trees`]: contour trees, counts, the candidate stream;
//! - [`slices`]: the geometry of one slice;
//! - [`ranking`]: ranking an interspace, candidates from components;
//! - [`mesh`]: tiling, crossings, untangling, the mesh topology report;
//! - [`morph`]: the morph part of one component.
//!
//! Every entry point runs the core under `catch_unwind` without the GIL ([`guarded`]), so that
//! a bug can never surface in Python as a `PanicException`: it becomes
//! `toposlice.errors.InternalError`.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::prelude::*;
use toposlice_core::CoreError;

mod convert;
mod errors;
mod mesh;
mod morph;
mod ranking;
mod slices;
mod trees;

/// Runs `f` without the GIL, mapping core errors and panics to Python exceptions.
pub(crate) fn guarded<T: Send>(py: Python<'_>, f: impl FnOnce() -> Result<T, CoreError> + Send) -> PyResult<T> {
    match py.detach(|| catch_unwind(AssertUnwindSafe(f))) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(errors::to_py(e)),
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(errors::to_py(CoreError::Internal(what)))
        }
    }
}

/// _panic_for_test() -> None: panics inside the core guard (tests that no panic escapes).
#[pyfunction]
fn _panic_for_test(py: Python<'_>) -> PyResult<()> {
    guarded(py, || -> Result<(), CoreError> { panic!("deliberate panic for the test suite") })
}

/// glibc's malloc, told to keep freed memory for reuse: a build allocates and frees many
/// arrays of a few megabytes (a mesh's faces, half-edges, union-finds, numpy's copies), and by
/// default each one above the mmap threshold is mapped fresh and returned on free, so that
/// every call pays its page faults again (half the mesh topology's time on a 190 000-face
/// mesh). Allocations below 32 MB (glibc's largest threshold) come from the heap, and the heap
/// is trimmed once 256 MB lie free at its top. `TOPOSLICE_MALLOC=system` leaves glibc's
/// defaults; other platforms and C libraries are left alone. Returns whether it was set.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn keep_freed_memory() -> bool {
    extern "C" {
        fn mallopt(param: std::ffi::c_int, value: std::ffi::c_int) -> std::ffi::c_int;
    }
    const M_TRIM_THRESHOLD: std::ffi::c_int = -1; // (glibc's malloc.h)
    const M_MMAP_THRESHOLD: std::ffi::c_int = -3;
    if std::env::var("TOPOSLICE_MALLOC").is_ok_and(|v| v == "system") {
        return false;
    }
    // SAFETY: mallopt only sets the allocator's parameters (it takes the arena lock)
    unsafe { mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1 && mallopt(M_TRIM_THRESHOLD, 256 << 20) == 1 }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_freed_memory() -> bool {
    false
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("MALLOC_TUNED", keep_freed_memory())?;
    // a panic becomes InternalError with its message; the default hook would also print it
    // (and a backtrace) to standard error. TOPOSLICE_PANIC_TRACE=1 keeps the default hook.
    if std::env::var_os("TOPOSLICE_PANIC_TRACE").is_none() {
        std::panic::set_hook(Box::new(|_| {}));
    }
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("OBJECTIVES", toposlice_core::rank::OBJECTIVES.to_vec())?;
    m.add("WEIGHTS", toposlice_core::rank::WEIGHTS.to_vec())?;
    m.add("TERMS", toposlice_core::rank::TERMS.to_vec())?;
    m.add("COVER_REACH", toposlice_core::rank::COVER_REACH)?;
    // the core's tolerances, mirrored by toposlice.geometry.predicates.TOLERANCES (a test checks)
    let tol = pyo3::types::PyDict::new(m.py());
    tol.set_item("rel", toposlice_core::geometry::REL_TOL)?;
    tol.set_item("min_abs", toposlice_core::geometry::MIN_TOL)?;
    tol.set_item("contact_rel", toposlice_core::meshcheck::CONTACT_REL)?;
    tol.set_item("shared_vertex_rel", toposlice_core::meshcheck::SHARED_VERTEX_REL)?;
    tol.set_item("inside_rel", toposlice_core::meshcheck::INSIDE_REL)?;
    tol.set_item("field_zero_rel", toposlice_core::morph::FIELD_ZERO_REL)?;
    tol.set_item("field_off_node", toposlice_core::morph::FIELD_OFF_NODE)?;
    tol.set_item("dome_close_rel", toposlice_core::morph::DOME_CLOSE_REL)?;
    tol.set_item("level_rel", toposlice_core::morph::LEVEL_REL)?;
    m.add("TOLERANCES", tol)?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    m.add_function(wrap_pyfunction!(serial_on_this_thread, m)?)?;
    m.add_function(wrap_pyfunction!(trees::validate_tree, m)?)?;
    m.add_function(wrap_pyfunction!(trees::count, m)?)?;
    m.add_function(wrap_pyfunction!(trees::census, m)?)?;
    m.add_function(wrap_pyfunction!(trees::min_singularities, m)?)?;
    m.add_function(wrap_pyfunction!(trees::stream_count, m)?)?;
    m.add_class::<trees::CandidateIterator>()?;
    m.add_function(wrap_pyfunction!(slices::slice_defects, m)?)?;
    m.add_function(wrap_pyfunction!(slices::containment_parents, m)?)?;
    m.add_function(wrap_pyfunction!(slices::split_self_touching, m)?)?;
    m.add_function(wrap_pyfunction!(slices::clean_slices, m)?)?;
    m.add_function(wrap_pyfunction!(slices::decimal_strings, m)?)?;
    m.add_function(wrap_pyfunction!(slices::nearest_on_polygon, m)?)?;
    m.add_function(wrap_pyfunction!(slices::inside_region, m)?)?;
    m.add_function(wrap_pyfunction!(slices::signed_distance_grid, m)?)?;
    m.add_function(wrap_pyfunction!(ranking::rank, m)?)?;
    m.add_function(wrap_pyfunction!(ranking::candidate_from_components, m)?)?;
    m.add_function(wrap_pyfunction!(ranking::candidate_terms, m)?)?;
    m.add_function(wrap_pyfunction!(ranking::continuation, m)?)?;
    m.add_function(wrap_pyfunction!(ranking::priced_programme, m)?)?;
    m.add_function(wrap_pyfunction!(ranking::priced_marginals, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::tile, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::tile3, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::stitch3, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::self_intersections, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::mesh_topology, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::weld_float32, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::coincident_vertices, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::written_degenerate, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::block_checks, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::boundary_loops, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::euler_characteristic, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::untangle_by_flips, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::graph_components, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::marching_cubes, m)?)?;
    m.add_function(wrap_pyfunction!(morph::morph_part, m)?)?;
    m.add_function(wrap_pyfunction!(morph::onto_contours, m)?)?;
    m.add_function(wrap_pyfunction!(morph::extract_part, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::marching_tetrahedra, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::voxelize, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::hermite_bands, m)?)?;
    m.add_function(wrap_pyfunction!(mesh::tangent_sums, m)?)?;
    Ok(())
}

/// serial_on_this_thread(on) -> None: marks the calling thread so that the core's kernels
/// called from it run on it alone (toposlice's own pools mark their threads: they already run
/// one kernel a core); see `toposlice_core::threads`.
#[pyfunction]
fn serial_on_this_thread(on: bool) {
    toposlice_core::threads::set_serial(on);
}
