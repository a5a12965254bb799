//! Times the exact top-20 on interspaces read from a file (`cargo run --release --example
//! rank_file -- FILE`): per case a line `h s m n`, then m lower and n upper contours, one a line
//! (`parent x y x y ...`, parent -1 for none). Prints each case's best time of 3 (`REPEAT` to change), its nodes and
//! a checksum of the 20 costs (to compare two builds). `WEIGHTS=name=value,...` overrides the
//! default objective's weights.
use std::time::Instant;
use toposlice_core::geometry::Pt;
use toposlice_core::rank::{top_k, Features, Objective};
use toposlice_core::ContourTree;

fn main() {
    let path = std::env::args().nth(1).expect("usage: rank_file FILE");
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let mut total = 0.0;
    let weights: Vec<(String, f64)> = std::env::var("WEIGHTS").ok().map(|w| {
        w.split(',').filter(|x| !x.is_empty()).map(|x| {
            let (k, v) = x.split_once('=').expect("WEIGHTS: name=value,...");
            (k.to_string(), v.parse().expect("a number"))
        }).collect()
    }).unwrap_or_default();
    let obj = Objective::by_name("overlap", &weights).unwrap();
    while let Some(head) = lines.next() {
        let v: Vec<f64> = head.split_whitespace().map(|x| x.parse().unwrap()).collect();
        let (h, s, m, n) = (v[0], v[1] as usize, v[2] as usize, v[3] as usize);
        let mut read = |k: usize| {
            let (mut cs, mut ps): (Vec<Vec<Pt>>, Vec<i64>) = (Vec::new(), Vec::new());
            for _ in 0..k {
                let v: Vec<f64> = lines.next().unwrap().split_whitespace().map(|x| x.parse().unwrap()).collect();
                ps.push(v[0] as i64);
                cs.push(v[1..].chunks(2).map(|c| [c[0], c[1]]).collect());
            }
            (cs, ps)
        };
        let (lc, lp) = read(m);
        let (uc, up) = read(n);
        let (lt, ut) = (ContourTree::from_parents(&lp).unwrap(), ContourTree::from_parents(&up).unwrap());
        let tb = Instant::now();
        let _ = toposlice_core::count::blocks_for(&lt, &ut, Some(s));
        let blocks_ms = tb.elapsed().as_secs_f64() * 1e3;
        let t0 = Instant::now();
        let f = Features::new(&lc, &lt, &uc, &ut, h).unwrap().with_cover_reach(obj.cover_reach).unwrap();
        let feat_ms = t0.elapsed().as_secs_f64() * 1e3;
        let mut best = f64::INFINITY;
        let (mut nodes, mut sum) = (0, 0.0);
        let repeat: usize = std::env::var("REPEAT").ok().and_then(|r| r.parse().ok()).unwrap_or(3);
        for _ in 0..repeat {
            let t = Instant::now();
            let r = top_k(&lt, &ut, &f, obj, 20, Some(s), u64::MAX);
            best = best.min(t.elapsed().as_secs_f64());
            nodes = r.nodes;
            sum = r.best.iter().map(|b| b.cost).sum::<f64>();
        }
        total += best;
        println!("{m}-{n} s={s}: {:.1} ms, {nodes} nodes, cost sum {sum:.12} (features {feat_ms:.1} ms, the check of s {blocks_ms:.1} ms, once)", best * 1e3);
    }
    println!("total {:.1} ms", total * 1e3);
}
