//! PyO3 bindings of toposlice-core: type conversion and error mapping only.
//!
//! Every entry point runs the core under `catch_unwind`, so that a bug can never surface in
//! Python as a `PanicException`: it becomes `toposlice.errors.InternalError`. Core errors are
//! raised as the `toposlice.errors` class named by `CoreError::kind()`.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

use num_bigint::BigUint;
use pyo3::prelude::*;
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
                let cand = stream.current();
                let pts = cand.singular_points(stream.lower_tree(), stream.upper_tree());
                out.push((
                    fate_list(&cand.lower.fate),
                    parents_list(&cand.lower.block_parent),
                    fate_list(&cand.upper.fate),
                    parents_list(&cand.upper.block_parent),
                    cand.matching,
                    raw_points(pts),
                ));
            }
            Ok(out)
        })
    }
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
    m.add_class::<CandidateIterator>()?;
    Ok(())
}
