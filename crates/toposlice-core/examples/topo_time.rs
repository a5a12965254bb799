//! Times the mesh topology report on a mesh dumped as raw float64 vertices and int64 faces:
//! `cargo run --release -p toposlice-core --example topo_time -- V.bin F.bin`.
use std::time::Instant;
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let vb = std::fs::read(&a[1]).unwrap();
    let fb = std::fs::read(&a[2]).unwrap();
    let v: Vec<[f64; 3]> = vb.chunks(24).map(|c| [0, 1, 2].map(|k| f64::from_le_bytes(c[8 * k..8 * k + 8].try_into().unwrap()))).collect();
    let f: Vec<[usize; 3]> = fb.chunks(24).map(|c| [0, 1, 2].map(|k| i64::from_le_bytes(c[8 * k..8 * k + 8].try_into().unwrap()) as usize)).collect();
    for _ in 0..std::env::var("REPEAT").ok().and_then(|r| r.parse().ok()).unwrap_or(3) {
        let t = Instant::now();
        let (w, _) = toposlice_core::meshtopo::weld_float32(&v);
        let t1 = t.elapsed();
        let r = toposlice_core::meshtopo::mesh_topology(&v, &f, None);
        println!("weld {:?} ({} of {}), topology {:?}: {:?}", t1, w.len(), v.len(), t.elapsed() - t1, r.genus);
    }
}
