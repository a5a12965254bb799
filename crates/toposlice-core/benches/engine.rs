//! Criterion benchmarks of the engine: `cargo bench -p toposlice-core`.
use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, Criterion};
use toposlice_core::{census, count, CandidateStream, ContourTree};

fn bench(c: &mut Criterion) {
    c.bench_function("count 7-6 s=3 (flat)", |b| {
        let (l, u) = (ContourTree::flat(7), ContourTree::flat(6));
        b.iter(|| count(black_box(&l), black_box(&u), Some(3)).unwrap())
    });
    c.bench_function("census nested 8 vs 8", |b| {
        let l = ContourTree::from_parents(&[-1, 0, 0, 1, -1, 4, 4, -1]).unwrap();
        let u = ContourTree::from_parents(&[-1, -1, 1, 1, 3, -1, 5, 5]).unwrap();
        b.iter(|| census(black_box(&l), black_box(&u)).unwrap())
    });
    let mut g = c.benchmark_group("stream");
    g.sample_size(20);
    g.bench_function("stream 7-6 s=3 (670,320 candidates)", |b| {
        let (l, u) = (Arc::new(ContourTree::flat(7)), Arc::new(ContourTree::flat(6)));
        b.iter(|| {
            let mut st = CandidateStream::new(l.clone(), u.clone(), Some(3)).unwrap();
            let mut sum = 0u64;
            while st.advance() {
                sum = sum.wrapping_add(st.matching()[0] as u64);
            }
            black_box(sum)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
