//! Streams the 7-6, s=3 interspace (`cargo run --release --example stream`).
use std::sync::Arc;
use std::time::Instant;
use toposlice_core::{CandidateStream, ContourTree};

fn main() {
    for _ in 0..5 {
        let t = Instant::now();
        let mut st = CandidateStream::new(Arc::new(ContourTree::flat(7)), Arc::new(ContourTree::flat(6)), Some(3)).unwrap();
        let mut sum = 0u64;
        while st.advance() {
            sum = sum.wrapping_add(st.matching()[0] as u64);
        }
        println!("{} candidates in {:.3} ms (checksum {sum})", st.produced(), t.elapsed().as_secs_f64() * 1e3);
    }
}
