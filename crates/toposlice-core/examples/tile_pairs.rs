// Times the band tiling on pairs of closed 3D polylines read from a file (two lines a pair,
// x y z ... each): cargo run --release --example tile_pairs -- FILE
fn main() {
    let path = std::env::args().nth(1).expect("usage: tile_pairs FILE");
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<Vec<[f64; 3]>> = text
        .lines()
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            v.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
        })
        .collect();
    let mut total = 0.0;
    let mut cost_sum = 0.0;
    for rep in 0..3 {
        let t = std::time::Instant::now();
        cost_sum = 0.0;
        for pair in lines.chunks(2) {
            let (c, j, moves) = toposlice_core::tiling::optimal_tiling_3d(&pair[0], &pair[1]);
            cost_sum += c;
            if rep == 0 && std::env::var("TILE_PAIRS_PRINT").is_ok() {
                println!("{c:.17e} {j} {}", moves.iter().map(|&b| if b { '1' } else { '0' }).collect::<String>());
            }
        }
        total = t.elapsed().as_secs_f64();
        eprintln!("rep {rep}: {:.1} ms", 1000.0 * total);
    }
    println!("{} pairs, {:.1} ms, cost sum {cost_sum:.9}", lines.len() / 2, 1000.0 * total);
}
