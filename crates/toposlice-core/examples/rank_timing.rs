//! Timing of the exact top-k search (`cargo run --release --example rank_timing`).
use std::time::Instant;
use toposlice_core::geometry::Pt;
use toposlice_core::rank::{top_k, Features, Objective};
use toposlice_core::ContourTree;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn circle(c: Pt, r: f64) -> Vec<Pt> {
    (0..32).map(|k| {
        let t = k as f64 / 32.0 * std::f64::consts::TAU;
        [c[0] + r * t.cos(), c[1] + r * t.sin()]
    }).collect()
}

/// n disjoint random circles in a 100 x 100 field
fn field(rng: &mut Rng, n: usize, around: &[(Pt, f64)], jitter: f64) -> Vec<(Pt, f64)> {
    let mut out: Vec<(Pt, f64)> = Vec::new();
    let mut k = 0;
    while out.len() < n {
        let (c, r) = if k < around.len() {
            let (c, r) = around[k];
            ([c[0] + jitter * (rng.next() - 0.5), c[1] + jitter * (rng.next() - 0.5)], r * (0.8 + 0.4 * rng.next()))
        } else {
            ([100.0 * rng.next(), 100.0 * rng.next()], 3.0 + 4.0 * rng.next())
        };
        k += 1;
        if out.iter().all(|(d, s)| ((c[0] - d[0]).powi(2) + (c[1] - d[1]).powi(2)).sqrt() > r + s + 0.5) {
            out.push((c, r));
        }
    }
    out
}

fn run(name: &str, m: usize, n: usize, s: usize, seed: u64) {
    let mut rng = Rng(seed);
    let lo = field(&mut rng, m, &[], 0.0);
    let up = field(&mut rng, n, &lo, 6.0);
    let lc: Vec<Vec<Pt>> = lo.iter().map(|&(c, r)| circle(c, r)).collect();
    let uc: Vec<Vec<Pt>> = up.iter().map(|&(c, r)| circle(c, r)).collect();
    let (lt, ut) = (ContourTree::flat(m), ContourTree::flat(n));
    let t = Instant::now();
    let f = Features::new(&lc, &lt, &uc, &ut, 3.0).unwrap().with_cover_reach(Objective::overlap().cover_reach).unwrap();
    let tf = t.elapsed();
    for obj in [Objective::overlap(), Objective::paper()] {
        // (the paper objective has no cover term: the reach is not read)
        let t = Instant::now();
        let r = top_k(&lt, &ut, &f, obj, 20, Some(s), std::env::var("NODES").ok().and_then(|v| v.parse().ok()).unwrap_or(50_000_000));
        println!("{name} {:?}: features {:.2} ms, top-20 in {:.2} ms, {} nodes, exhaustive {}, best {:.4}",
                 obj.kind, tf.as_secs_f64() * 1e3, t.elapsed().as_secs_f64() * 1e3, r.nodes, r.exhaustive, r.best[0].cost);
    }
}

fn main() {
    for seed in [1u64, 2, 3] {
        run("7-6 s=3", 7, 6, 3, seed * 977);
        run("12-12 s=4", 12, 12, 4, seed * 977);
    }
}
