// Times the morph parts of a file of calls (written by a capture of toposlice._core.morph_part):
// cargo run --release --example morph_calls -- FILE
use toposlice_core::geometry::Pt;
use toposlice_core::morph::{morph_part, Blend, Contour, Extractor, Grid};

struct Call {
    blend: String,
    z0: f64,
    z1: f64,
    hb: f64,
    ha: f64,
    void: bool,
    onto: bool,
    groups: [Vec<(f64, Vec<Pt>)>; 4],
}

fn main() {
    let path = std::env::args().nth(1).expect("usage: morph_calls FILE");
    let text = std::fs::read_to_string(path).unwrap();
    let mut calls: Vec<Call> = Vec::new();
    for l in text.lines() {
        let w: Vec<&str> = l.split_whitespace().collect();
        if w[0] == "C" {
            let f = |k: usize| w[k].parse::<f64>().unwrap();
            calls.push(Call { blend: w[1].into(), z0: f(2), z1: f(3), hb: f(4), ha: f(5), void: w[6] == "1", onto: w[7] == "1",
                              groups: Default::default() });
        } else {
            let g = ["L", "U", "B", "A"].iter().position(|&t| t == w[0]).unwrap();
            let v: Vec<f64> = w[1..].iter().map(|x| x.parse().unwrap()).collect();
            let pts: Vec<Pt> = v[1..].chunks(2).map(|c| [c[0], c[1]]).collect();
            calls.last_mut().unwrap().groups[g].push((v[0], pts));
        }
    }
    let reps: usize = std::env::args().nth(2).map_or(3, |s| s.parse().unwrap());
    let mut best = f64::INFINITY;
    let mut faces = 0usize;
    for _ in 0..reps {
        let t = std::time::Instant::now();
        faces = 0;
        for c in &calls {
            let cs = |g: usize| -> Vec<Contour> { c.groups[g].iter().map(|(a, p)| Contour { points: p, signed_area: *a }).collect() };
            let refs = |g: usize| -> Vec<&[Pt]> { c.groups[g].iter().map(|(_, p)| p.as_slice()).collect() };
            let (b, a) = (refs(2), refs(3));
            let blend = match c.blend.as_str() {
                "dome" => Blend::Dome,
                "linear" => Blend::Linear,
                _ => Blend::Hermite { before: &b, h_before: c.hb, after: &a, h_after: c.ha },
            };
            if let Some(m) = morph_part(&cs(0), &cs(1), c.z0, c.z1, blend, Extractor::Auto, &Grid::default(), c.void, c.onto) {
                faces += m.faces.len();
            }
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    println!("{} calls, {faces} faces, best {:.1} ms", calls.len(), 1e3 * best);
}
