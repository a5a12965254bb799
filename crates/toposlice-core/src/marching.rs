//! Marching tetrahedra: the zero set of a scalar field sampled on a rectilinear grid, as a
//! triangle mesh. Each cube is split into the same six tetrahedra (Freudenthal: along the
//! main diagonal), so that the surface is a closed 2-manifold inside the grid, with no
//! ambiguous case. Faces are oriented from positive (inside) to negative (outside).

use std::collections::HashMap;

/// The six tetrahedra of the unit cube: corner offsets (x, y, z bits), one per axis order.
const PERMS: [[usize; 3]; 6] = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];

fn tets() -> [[[usize; 3]; 4]; 6] {
    let mut out = [[[0usize; 3]; 4]; 6];
    for (t, p) in PERMS.iter().enumerate() {
        let mut c = [0usize; 3];
        out[t][0] = c;
        for (k, &ax) in p.iter().enumerate() {
            c[ax] = 1;
            out[t][k + 1] = c;
        }
    }
    out
}

/// The zero set of `phi` (`nx * ny * nz` values, index `(i * ny + j) * nz + k`, positive
/// inside) sampled at `(xs[i], ys[j], zs[k])`: vertices (one per grid edge the set crosses,
/// in the order of the edges' node pairs) and faces, outward. Values within `1e-9` of the
/// field's largest magnitude count as outside, so that no vertex falls on a grid node.
pub fn marching_tetrahedra(phi: &[f64], xs: &[f64], ys: &[f64], zs: &[f64], zero_rel: f64) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let (nx, ny, nz) = (xs.len(), ys.len(), zs.len());
    if nx < 2 || ny < 2 || nz < 2 || phi.len() != nx * ny * nz {
        return (Vec::new(), Vec::new());
    }
    let scale = phi.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    let z = zero_rel * scale;
    let f: Vec<f64> = phi.iter().map(|&v| if v.abs() < z { -z } else { v }).collect();
    let n = (nx * ny * nz) as u64;
    let id = |i: usize, j: usize, k: usize| (i * ny + j) * nz + k;
    let pos = |node: usize| -> [f64; 3] { [xs[node / (ny * nz)], ys[(node / nz) % ny], zs[node % nz]] };
    let tt = tets();
    // triangles as node-pair edges, with the reference direction (outside - inside), grouped
    // as the cases come: one inside, three inside, two inside (first and second triangle)
    let mut groups: [Vec<([(usize, usize); 3], [f64; 3])>; 4] = Default::default();
    for i in 0..nx - 1 {
        for j in 0..ny - 1 {
            for k in 0..nz - 1 {
                let mut any_in = false;
                let mut any_out = false;
                for a in 0..2 {
                    for b in 0..2 {
                        for c in 0..2 {
                            if f[id(i + a, j + b, k + c)] > 0.0 {
                                any_in = true;
                            } else {
                                any_out = true;
                            }
                        }
                    }
                }
                if !(any_in && any_out) {
                    continue;
                }
                for t in &tt {
                    let nid: [usize; 4] = [0, 1, 2, 3].map(|q| id(i + t[q][0], j + t[q][1], k + t[q][2]));
                    let inside: [bool; 4] = nid.map(|x| f[x] > 0.0);
                    let cnt = inside.iter().filter(|&&b| b).count();
                    if cnt == 0 || cnt == 4 {
                        continue;
                    }
                    let p: [[f64; 3]; 4] = nid.map(pos);
                    let (mut ic, mut oc) = ([0.0; 3], [0.0; 3]);
                    for q in 0..4 {
                        let target = if inside[q] { &mut ic } else { &mut oc };
                        for d in 0..3 {
                            target[d] += p[q][d];
                        }
                    }
                    let r = [0, 1, 2].map(|d| oc[d] / (4 - cnt) as f64 - ic[d] / cnt as f64);
                    if cnt == 1 || cnt == 3 {
                        let odd = (0..4).find(|&q| inside[q] == (cnt == 1)).unwrap();
                        let others: Vec<usize> = (0..4).filter(|&q| q != odd).collect();
                        let e = [0, 1, 2].map(|q| (nid[odd], nid[others[q]]));
                        groups[if cnt == 1 { 0 } else { 1 }].push((e, r));
                    } else {
                        let mut order: Vec<usize> = (0..4).filter(|&q| inside[q]).collect();
                        order.extend((0..4).filter(|&q| !inside[q]));
                        let [a, b, c, d] = [0, 1, 2, 3].map(|q| nid[order[q]]);
                        groups[2].push(([(a, c), (a, d), (b, d)], r));
                        groups[3].push(([(a, c), (b, d), (b, c)], r));
                    }
                }
            }
        }
    }
    let tris: Vec<&([(usize, usize); 3], [f64; 3])> = groups.iter().flatten().collect();
    // one vertex per crossed edge, in the order of the edges' keys
    let key = |e: (usize, usize)| (e.0.min(e.1) as u64) * n + e.0.max(e.1) as u64;
    let mut keys: Vec<u64> = tris.iter().flat_map(|(e, _)| e.iter().map(|&x| key(x))).collect();
    keys.sort_unstable();
    keys.dedup();
    let index: HashMap<u64, usize> = keys.iter().enumerate().map(|(x, &k)| (k, x)).collect();
    let verts: Vec<[f64; 3]> = keys
        .iter()
        .map(|&kk| {
            let (a, b) = ((kk / n) as usize, (kk % n) as usize);
            let (pa, pb) = (pos(a), pos(b));
            let t = f[a] / (f[a] - f[b]);
            [0, 1, 2].map(|d| pa[d] + t * (pb[d] - pa[d]))
        })
        .collect();
    let faces = tris
        .iter()
        .map(|(e, r)| {
            let mut tri = e.map(|x| index[&key(x)]);
            let (a, b, c) = (verts[tri[0]], verts[tri[1]], verts[tri[2]]);
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let nrm = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]];
            if nrm[0] * r[0] + nrm[1] * r[1] + nrm[2] * r[2] < 0.0 {
                tri.reverse();
            }
            tri
        })
        .collect();
    (verts, faces)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::meshtopo::mesh_topology;

    /// A sphere's zero set is a closed, oriented sphere of about the right volume.
    #[test]
    fn sphere_is_a_closed_sphere() {
        let ax: Vec<f64> = (0..21).map(|i| -1.0 + 0.1 * i as f64).collect();
        let mut phi = Vec::new();
        for &x in &ax {
            for &y in &ax {
                for &z in &ax {
                    phi.push(0.7 - (x * x + y * y + z * z).sqrt());
                }
            }
        }
        let (v, f) = marching_tetrahedra(&phi, &ax, &ax, &ax, 1e-9);
        let t = mesh_topology(&v, &f, Some(10));
        assert!(t.closed && t.oriented && t.vertex_manifold);
        assert_eq!((t.components, t.genus, t.crossings), (1, Some(0), Some(0)));
        let vol: f64 = f.iter().map(|t| {
            let (a, b, c) = (v[t[0]], v[t[1]], v[t[2]]);
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6.0
        }).sum();
        let exact = 4.0 / 3.0 * std::f64::consts::PI * 0.343;
        assert!((vol / exact - 1.0).abs() < 0.03, "{vol} vs {exact}");
    }
}
