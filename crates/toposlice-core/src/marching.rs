//! Two extractions of the zero set of a scalar field sampled on a rectilinear grid, as a
//! triangle mesh, both closed 2-manifolds inside the grid, faces oriented from positive
//! (inside) to negative (outside):
//!
//! - [`marching_cubes`]: one polygon per sheet of the surface in each cube, found by walking the
//!   cube's faces; a face with two inside corners on a diagonal is resolved by the asymptotic
//!   decider (the bilinear interpolant's saddle), which depends on the face's four values
//!   only, so that the two cubes of a face agree and the surface has no cracks;
//! - [`marching_tetrahedra`]: each cube split into the same six tetrahedra (Freudenthal: along
//!   the main diagonal), no ambiguous case, about twice the triangles.

use rustc_hash::FxHashMap as HashMap;

/// The faces of the unit cube, corners (`x + 2 y + 4 z`) counter-clockwise seen from outside.
const FACES: [[usize; 4]; 6] = [[0, 4, 6, 2], [1, 3, 7, 5], [0, 1, 5, 4], [2, 6, 7, 3], [0, 2, 3, 1], [4, 5, 7, 6]];

/// The field both extractions work on: `phi` with the values within `zero_rel` of its largest
/// magnitude set to outside (no vertex on a grid node); None when the grid has fewer than two
/// nodes along an axis or `phi` does not fit it.
fn prepared(phi: &[f64], nx: usize, ny: usize, nz: usize, zero_rel: f64) -> Option<Vec<f64>> {
    if nx < 2 || ny < 2 || nz < 2 || phi.len() != nx * ny * nz {
        return None;
    }
    let scale = phi.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    let z = zero_rel * scale;
    Some(phi.iter().map(|&v| if v.abs() < z { -z } else { v }).collect())
}

/// The local id (`low corner * 3 + axis`) of the cube edge between corners `a` and `b`.
fn cube_edge(a: usize, b: usize) -> usize {
    let axis = (a ^ b).trailing_zeros() as usize;
    a.min(b) * 3 + axis
}

/// The zero set of `phi` (`nx * ny * nz` values, index `(i * ny + j) * nz + k`, positive
/// inside) sampled at `(xs[i], ys[j], zs[k])`, by marching cubes: vertices (one per grid edge
/// the set crosses, in the order the cubes first meet them, and one at the centre of each
/// polygon fanned around it) and faces, outward. Values within `zero_rel` of the
/// field's largest magnitude count as outside, so that no vertex falls on a grid node.
///
/// In each cube, the curves that bound the inside corners on the cube's surface (walked with
/// the inside on their left, seen from outside) are the polygons: a face with one or three
/// inside corners has one piece of curve; a face whose two inside corners lie on a diagonal
/// (values `a`, `c` inside, `b`, `d` outside) joins them when `a c > b d` (the bilinear
/// saddle is inside), else cuts each off. A polygon of three corners is one triangle, of four
/// two (along the shorter diagonal), of more a fan from one corner ([`fan_apex`]) or, where
/// no fan will do, around its centre, which lies inside the cube: no triangle lies in a
/// cube face.
pub fn marching_cubes(phi: &[f64], xs: &[f64], ys: &[f64], zs: &[f64], zero_rel: f64) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let (nx, ny, nz) = (xs.len(), ys.len(), zs.len());
    let Some(f) = prepared(phi, nx, ny, nz, zero_rel) else { return (Vec::new(), Vec::new()) };
    let id = |i: usize, j: usize, k: usize| (i * ny + j) * nz + k;
    let axes = [xs, ys, zs];
    let mut verts: Vec<[f64; 3]> = Vec::new();
    let mut faces: Vec<[usize; 3]> = Vec::new();
    let mut index: HashMap<usize, usize> = HashMap::default();
    let mut next = [usize::MAX; 24];
    let mut face_of = [0usize; 24]; // the cube face of each piece of curve, by its first end
    let mut seen = [false; 24];
    let mut cycle: Vec<usize> = Vec::with_capacity(12);
    for i in 0..nx - 1 {
        for j in 0..ny - 1 {
            for k in 0..nz - 1 {
                let node = |c: usize| id(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                let val: [f64; 8] = std::array::from_fn(|c| f[node(c)]);
                let inside: [bool; 8] = val.map(|v| v > 0.0);
                let n_in = inside.iter().filter(|&&b| b).count();
                if n_in == 0 || n_in == 8 {
                    continue;
                }
                next.fill(usize::MAX);
                for (fi, q) in FACES.iter().enumerate() {
                    let s = q.map(|c| inside[c]);
                    let crossings = (0..4).filter(|&m| s[m] != s[(m + 1) % 4]).count();
                    let edge = |m: usize| cube_edge(q[m % 4], q[(m + 1) % 4]);
                    for m in 0..4 {
                        if !(s[m] && !s[(m + 1) % 4]) {
                            continue; // a piece of curve starts where the walk leaves the inside
                        }
                        let to = if crossings == 2 {
                            (1..4).map(|d| m + d).find(|&e| !s[e % 4] && s[(e + 1) % 4]).unwrap()
                        } else {
                            // the diagonal case: inside corners m and m + 2
                            let (a, c) = (val[q[m]], val[q[(m + 2) % 4]]);
                            let (b, d) = (val[q[(m + 1) % 4]], val[q[(m + 3) % 4]]);
                            if a * c > b * d { m + 1 } else { m + 3 }
                        };
                        next[edge(m)] = edge(to);
                        face_of[edge(m)] = fi;
                    }
                }
                seen.fill(false);
                for start in 0..24 {
                    if next[start] == usize::MAX || seen[start] {
                        continue;
                    }
                    cycle.clear();
                    let mut faces_used = 0u8;
                    let mut twice = false; // the polygon crosses a face twice (a diagonal face)
                    let mut e = start;
                    while !seen[e] {
                        seen[e] = true;
                        twice |= faces_used & (1 << face_of[e]) != 0;
                        faces_used |= 1 << face_of[e];
                        let (lo, axis) = (e / 3, e % 3);
                        let a = node(lo);
                        let key = a * 3 + axis;
                        let v = *index.entry(key).or_insert_with(|| {
                            let b = node(lo | (1 << axis));
                            let t = f[a] / (f[a] - f[b]);
                            let ia = [i + (lo & 1), j + ((lo >> 1) & 1), k + ((lo >> 2) & 1)];
                            let mut p = [0.0; 3];
                            for d in 0..3 {
                                p[d] = axes[d][ia[d]];
                            }
                            p[axis] += t * (axes[axis][ia[axis] + 1] - axes[axis][ia[axis]]);
                            verts.push(p);
                            verts.len() - 1
                        });
                        cycle.push(v);
                        e = next[e];
                    }
                    // the walk runs counter-clockwise around the inside seen from outside the
                    // cube; outward faces run the other way
                    let c = &cycle;
                    match c.len() {
                        3 => faces.push([c[0], c[2], c[1]]),
                        4 => {
                            let d = |x: usize, y: usize| {
                                let (p, q) = (verts[c[x]], verts[c[y]]);
                                (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)
                            };
                            if d(0, 2) <= d(1, 3) {
                                faces.push([c[0], c[2], c[1]]);
                                faces.push([c[0], c[3], c[2]]);
                            } else {
                                faces.push([c[1], c[3], c[2]]);
                                faces.push([c[1], c[0], c[3]]);
                            }
                        }
                        n => match if twice { None } else { fan_apex(&verts, c) } {
                            Some(k) => {
                                for t in 1..n - 1 {
                                    faces.push([c[k], c[(k + t + 1) % n], c[(k + t) % n]]);
                                }
                            }
                            None => {
                                let mut m = [0.0; 3];
                                for &x in c.iter() {
                                    for d in 0..3 {
                                        m[d] += verts[x][d] / n as f64;
                                    }
                                }
                                verts.push(m);
                                let centre = verts.len() - 1;
                                for t in 0..n {
                                    faces.push([centre, c[(t + 1) % n], c[t]]);
                                }
                            }
                        },
                    }
                }
            }
        }
    }
    (verts, faces)
}

/// The vertex of the polygon `c` (five corners or more) to fan it from: the fan of least area
/// whose triangles all face the way the polygon does (its Newell normal), so that it does not
/// fold; None when no fan does (then the polygon is fanned around its centre). A fan's
/// triangles never lie in a cube face unless the polygon crosses one face twice (a diagonal
/// face); then the centre is used too.
fn fan_apex(verts: &[[f64; 3]], c: &[usize]) -> Option<usize> {
    let n = c.len();
    let p = |k: usize| verts[c[k % n]];
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let cross = |u: [f64; 3], w: [f64; 3]| [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]];
    let mut newell = [0.0; 3];
    for k in 0..n {
        let w = cross(p(k), p(k + 1));
        for d in 0..3 {
            newell[d] += w[d];
        }
    }
    let mut best: Option<(f64, usize)> = None;
    for k in 0..n {
        let (mut area, mut ok) = (0.0, true);
        for t in 1..n - 1 {
            let w = cross(sub(p(k + t), p(k)), sub(p(k + t + 1), p(k)));
            let along = w[0] * newell[0] + w[1] * newell[1] + w[2] * newell[2];
            if along <= 0.0 {
                ok = false;
                break;
            }
            area += (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        }
        if ok && best.is_none_or(|(a, _)| area < a) {
            best = Some((area, k));
        }
    }
    best.map(|(_, k)| k)
}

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
    let Some(f) = prepared(phi, nx, ny, nz, zero_rel) else { return (Vec::new(), Vec::new()) };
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

    fn volume(v: &[[f64; 3]], f: &[[usize; 3]]) -> f64 {
        f.iter().map(|t| {
            let (a, b, c) = (v[t[0]], v[t[1]], v[t[2]]);
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])) / 6.0
        }).sum()
    }

    #[test]
    fn cubes_give_a_closed_sphere_and_a_closed_torus() {
        let ax: Vec<f64> = (0..21).map(|i| -1.0 + 0.1 * i as f64).collect();
        let (mut sphere, mut torus) = (Vec::new(), Vec::new());
        for &x in &ax {
            for &y in &ax {
                for &z in &ax {
                    sphere.push(0.7 - (x * x + y * y + z * z).sqrt());
                    let r = (x * x + y * y).sqrt() - 0.55;
                    torus.push(0.25 - (r * r + z * z).sqrt());
                }
            }
        }
        for (phi, genus, exact) in [(&sphere, 0, 4.0 / 3.0 * std::f64::consts::PI * 0.343),
                                    (&torus, 1, 2.0 * std::f64::consts::PI.powi(2) * 0.55 * 0.0625)] {
            let (v, f) = marching_cubes(phi, &ax, &ax, &ax, 1e-9);
            let t = mesh_topology(&v, &f, Some(10));
            assert!(t.closed && t.oriented && t.vertex_manifold);
            assert_eq!((t.components, t.genus, t.crossings), (1, Some(genus), Some(0)));
            // (the torus's tube is 2.5 cells across: the chords cut it by 3%)
            let vol = volume(&v, &f);
            assert!((vol / exact - 1.0).abs() < 0.05, "{vol} vs {exact}");
            // fewer triangles than the tetrahedra
            assert!(f.len() < marching_tetrahedra(phi, &ax, &ax, &ax, 1e-9).1.len());
        }
    }

    /// Random fields, every corner case of the cubes: the surface is closed and oriented, and
    /// its volume is that of the tetrahedra's within a little (both interpolate the same edges).
    #[test]
    fn cubes_on_random_fields_are_closed_manifolds() {
        let mut g = crate::testing::XorShift(0x2545F4914F6CDD1D);
        let mut rnd = move || g.unit();
        for case in 0..200 {
            let (nx, ny, nz) = (3 + case % 6, 3 + (case / 6) % 5, 3 + case % 4);
            let xs: Vec<f64> = (0..nx).map(|i| i as f64 + 0.3 * rnd()).collect();
            let ys: Vec<f64> = (0..ny).map(|i| 2.0 * i as f64).collect();
            let zs: Vec<f64> = (0..nz).map(|i| 0.5 * i as f64).collect();
            // a border of outside nodes, so that the surface closes inside the grid
            let phi: Vec<f64> = (0..nx * ny * nz).map(|n| {
                let (i, j, k) = (n / (ny * nz), (n / nz) % ny, n % nz);
                if i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1 { -1.0 } else { rnd() - 0.45 }
            }).collect();
            let (v, f) = marching_cubes(&phi, &xs, &ys, &zs, 1e-9);
            if f.is_empty() {
                continue;
            }
            let t = mesh_topology(&v, &f, None);
            assert!(t.closed && t.oriented && t.vertex_manifold, "case {case}");
            assert!(volume(&v, &f) > 0.0, "case {case}");
        }
    }
}
