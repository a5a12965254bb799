//! Times the crossing test on meshes read from a file (`cargo run --release --example
//! crossings_file -- FILE`): per mesh a line `V F active`, a line of 3 V coordinates, a line of
//! 3 F vertex ids, and with `active` 1 a line of F flags. Prints the best of 3 and the pairs
//! found (to compare two builds); REPEAT=n for the best of n.
fn main() {
    let path = std::env::args().nth(1).expect("usage: crossings_file FILE");
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let mut meshes = Vec::new();
    while let Some(head) = lines.next() {
        let h: Vec<usize> = head.split_whitespace().map(|x| x.parse().unwrap()).collect();
        let v: Vec<f64> = lines.next().unwrap().split_whitespace().map(|x| x.parse().unwrap()).collect();
        let f: Vec<usize> = lines.next().unwrap_or("").split_whitespace().map(|x| x.parse().unwrap()).collect();
        let a: Option<Vec<bool>> = (h[2] == 1).then(|| lines.next().unwrap().split_whitespace().map(|x| x == "1").collect());
        let v: Vec<[f64; 3]> = v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        let f: Vec<[usize; 3]> = f.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        meshes.push((v, f, a));
    }
    let mut best = f64::INFINITY;
    let mut pairs = 0;
    let mut digest = 0u64;
    let reps: usize = std::env::var("REPEAT").ok().and_then(|r| r.parse().ok()).unwrap_or(3);
    for _ in 0..reps {
        let t = std::time::Instant::now();
        pairs = 0;
        digest = 0xcbf2_9ce4_8422_2325;
        for (v, f, a) in &meshes {
            let found = toposlice_core::meshcheck::self_intersections_among(v, f, a.as_deref(), 100_000);
            pairs += found.len();
            digest = found.iter().fold(digest, |h, &(i, j)| (h ^ (i as u64 * 1_000_003 + j as u64)).wrapping_mul(0x100_0000_01b3));
        }
        best = best.min(t.elapsed().as_secs_f64());
    }

    println!("{} meshes, {} faces, {pairs} pairs (digest {digest:x}), best {:.1} ms", meshes.len(), meshes.iter().map(|m| m.1.len()).sum::<usize>(),
             best * 1e3);
}
