//! Contour trees, exact counts and the streaming enumeration.

use std::sync::Arc;

use num_bigint::BigUint;
use pyo3::prelude::*;
use toposlice_core::{count as core_count, CandidateStream, ContourTree, Fate, Side, SingularPoint};

use crate::convert::{side_of, singularities, tree};
use crate::guarded;

/// validate_tree(parents, side=None) -> None
///
/// Raises InvalidTreeError when `parents` is not a forest under the VHC.
#[pyfunction]
#[pyo3(signature = (parents, side=None))]
pub fn validate_tree(py: Python<'_>, parents: Vec<i64>, side: Option<String>) -> PyResult<()> {
    let side = side.as_deref().and_then(side_of);
    guarded(py, move || tree(&parents, side).map(|_| ()))
}

/// count(lower, upper, singularities=None) -> int
#[pyfunction]
#[pyo3(signature = (lower, upper, singularities=None))]
pub fn count(py: Python<'_>, lower: Vec<i64>, upper: Vec<i64>, singularities: Option<i64>) -> PyResult<BigUint> {
    let s = self::singularities(singularities)?;
    guarded(py, move || {
        let (l, u) = (tree(&lower, Some(Side::Lower))?, tree(&upper, Some(Side::Upper))?);
        core_count(&l, &u, s)
    })
}

/// census(lower, upper) -> list[tuple[int, int]]: (singular points, candidates), ascending.
#[pyfunction]
pub fn census(py: Python<'_>, lower: Vec<i64>, upper: Vec<i64>) -> PyResult<Vec<(usize, BigUint)>> {
    guarded(py, move || {
        let (l, u) = (tree(&lower, Some(Side::Lower))?, tree(&upper, Some(Side::Upper))?);
        Ok(toposlice_core::census(&l, &u)?.into_iter().collect())
    })
}

/// min_singularities(lower, upper) -> int
#[pyfunction]
pub fn min_singularities(py: Python<'_>, lower: Vec<i64>, upper: Vec<i64>) -> PyResult<usize> {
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
pub fn stream_count(py: Python<'_>, lower: Vec<i64>, upper: Vec<i64>, singularities: Option<i64>) -> PyResult<(u64, u64)> {
    let s = self::singularities(singularities)?;
    guarded(py, move || {
        let (l, u) = (tree(&lower, Some(Side::Lower))?, tree(&upper, Some(Side::Upper))?);
        let mut st = CandidateStream::new(Arc::new(l), Arc::new(u), s)?;
        let mut sum: u64 = 0;
        while st.advance() {
            let mut h: u64 = 0;
            for &x in st.matching() {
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

pub type RawPoint = (&'static str, &'static str, Vec<usize>, Vec<usize>);
pub type RawCandidate = (Vec<i64>, Vec<i64>, Vec<i64>, Vec<i64>, Vec<u32>, Vec<RawPoint>);

/// A candidate as the raw tuple the Python side wraps.
pub fn raw_candidate(cand: toposlice_core::Candidate, lt: &ContourTree, ut: &ContourTree) -> RawCandidate {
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
pub struct CandidateIterator {
    stream: CandidateStream,
}

#[pymethods]
impl CandidateIterator {
    #[new]
    #[pyo3(signature = (lower, upper, singularities=None))]
    fn new(py: Python<'_>, lower: Vec<i64>, upper: Vec<i64>, singularities: Option<i64>) -> PyResult<Self> {
        let s = self::singularities(singularities)?;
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
