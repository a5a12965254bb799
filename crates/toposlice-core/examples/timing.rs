//! Rough timings of the exact count on nested trees (`cargo run --release --example timing`).
use std::time::Instant;
use toposlice_core::{census, ContourTree};

fn main() {
    let cases: Vec<(&str, Vec<i64>, Vec<i64>)> = vec![
        ("chain12 vs chain12", (0..12).map(|j| j as i64 - 1).collect(), (0..12).map(|j| j as i64 - 1).collect()),
        ("1 outer + 11 holes vs same", std::iter::once(-1).chain(std::iter::repeat(0).take(11)).collect(), std::iter::once(-1).chain(std::iter::repeat(0).take(11)).collect()),
        ("mixed depth 3", vec![-1, 0, 0, 1, -1, 4, 4, 6, -1, -1, 9, 10], vec![-1, -1, 1, 1, 3, -1, 5, 6, 6, -1, 9, 9]),
        ("binaryish", vec![-1, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5], vec![-1, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5]),
    ];
    for (name, l, u) in cases {
        let (lt, ut) = (ContourTree::from_parents(&l).unwrap(), ContourTree::from_parents(&u).unwrap());
        let t = Instant::now();
        let c = census(&lt, &ut).unwrap();
        let dt = t.elapsed();
        let (s, k) = c.iter().next().unwrap();
        println!("{name}: census of {} values in {:.3} s; minimum s={s}: {k}", c.len(), dt.as_secs_f64());
    }
}
