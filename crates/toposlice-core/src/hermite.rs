//! Interpolating smoothing (`toposlice.mesh.smoothing`, `"interpolating"`): every band
//! triangle between two slices (two fixed points of one slice, one of the other) is split
//! through the midpoints of its slanted edges, placed on the cubic Hermite curve between the
//! edge's ends with the ends' vertical tangents; where the bent surface crosses itself (as a
//! file holding float32 coordinates sees it), the midpoints go back to the straight band, and
//! where a straight split still crosses, the split itself is undone.

use rustc_hash::FxHashSet as HashSet;

use crate::meshcheck::self_intersections_among;
use crate::meshtopo::written_position;

type V3 = [f64; 3];

/// What the faces contribute to the vertical tangents of the input points (the vertices
/// below `n_fixed`): per input point that starts an edge (ascending), the sums of the
/// neighbours above and below it along the faces' distinct edges and their counts,
/// `(ids, up_sum, up_n, down_sum, down_n)`. The sums run over the edges in order of
/// `(smaller id, larger id)`, first from the smaller end, then from the larger (the order of
/// the numpy reference, `reference_tangent_sums` in `tests/hermite_reference.py`, so that the
/// floating sums agree bit for bit).
#[allow(clippy::type_complexity)]
pub fn tangent_sums(v: &[V3], f: &[[usize; 3]], n_fixed: usize) -> (Vec<usize>, Vec<V3>, Vec<f64>, Vec<V3>, Vec<f64>) {
    let edges = sorted_edges(f.iter().flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3]))), v.len(), true);
    let directed = || edges.iter().copied().chain(edges.iter().map(|&(a, b)| (b, a))).filter(|&(src, _)| src < n_fixed);
    let mut starts = vec![false; n_fixed];
    for (src, _) in directed() {
        starts[src] = true;
    }
    let ids: Vec<usize> = (0..n_fixed).filter(|&i| starts[i]).collect();
    let mut pos = vec![usize::MAX; n_fixed];
    for (k, &i) in ids.iter().enumerate() {
        pos[i] = k;
    }
    let k = ids.len();
    let (mut up, mut up_n, mut down, mut down_n) = (vec![[0.0; 3]; k], vec![0.0; k], vec![[0.0; 3]; k], vec![0.0; k]);
    for (src, dst) in directed() {
        let dz = v[dst][2] - v[src][2];
        let (sum, n) = if dz > 0.0 { (&mut up, &mut up_n) } else if dz < 0.0 { (&mut down, &mut down_n) } else { continue };
        let p = pos[src];
        for c in 0..3 {
            sum[p][c] += v[dst][c];
        }
        n[p] += 1.0;
    }
    (ids, up, up_n, down, down_n)
}

/// The edges `(a, b)` as `(smaller, larger)`, sorted (and without repeats when `dedup`), every
/// vertex below `nv`: bucketed by the smaller end (a counting sort, linear), then each small
/// bucket sorted: the same list as sorting them all.
pub(crate) fn sorted_edges(edges: impl Iterator<Item = (usize, usize)> + Clone, nv: usize, dedup: bool) -> Vec<(usize, usize)> {
    let mut start = vec![0usize; nv + 1];
    for (a, b) in edges.clone() {
        start[a.min(b) + 1] += 1;
    }
    for x in 0..nv {
        start[x + 1] += start[x];
    }
    let mut next = start.clone();
    let mut larger = vec![0usize; start[nv]];
    for (a, b) in edges {
        let lo = a.min(b);
        larger[next[lo]] = a.max(b);
        next[lo] += 1;
    }
    let mut out = Vec::with_capacity(larger.len());
    for a in 0..nv {
        let bucket = &mut larger[start[a]..start[a + 1]];
        bucket.sort_unstable();
        let mut last = usize::MAX;
        for &b in bucket.iter() {
            if !dedup || b != last {
                out.push((a, b));
            }
            last = b;
        }
    }
    out
}

/// The outcome of [`hermite_bands`].
#[derive(Debug, Clone)]
pub struct Refined {
    pub vertices: Vec<V3>,
    pub faces: Vec<[usize; 3]>,
    /// the crossing face pairs of the result; None when nothing was refined (the input's)
    pub crossings: Option<Vec<(usize, usize)>>,
}

/// Pairs at most this many per crossing test.
const PAIR_LIMIT: usize = 100_000;
/// Rounds of undoing crossings.
const ROUNDS: usize = 12;

/// The crossing face pairs as a file holding float32 coordinates has them.
fn crossings(x: &[V3], f: &[[usize; 3]], active: Option<&[bool]>) -> Vec<(usize, usize)> {
    let written: Vec<V3> = x.iter().map(written_position).collect();
    self_intersections_among(&written, f, active, PAIR_LIMIT)
}

struct Bands {
    /// the band faces (ids into the input faces), ascending
    ids: Vec<usize>,
    /// each band face rotated so that its lone corner is last: (p, q, r)
    pqr: Vec<[usize; 3]>,
    /// the slanted edge (p, r), resp. (q, r), of each band face: an index into the edges
    e1: Vec<usize>,
    e2: Vec<usize>,
}

/// Faces split through the midpoints of their split edges: (faces, the band face each comes
/// from, or usize::MAX), in the order: the other faces, then by kind (both edges split, only
/// (p, r), only (q, r), none) and within a kind by template, band faces ascending.
fn split_faces(f: &[[usize; 3]], band: &[bool], b: &Bands, split: &[bool], base: usize) -> (Vec<[usize; 3]>, Vec<usize>) {
    let mut out = Vec::with_capacity(f.len() + 2 * b.pqr.len());
    let mut parent = Vec::with_capacity(out.capacity());
    for (k, face) in f.iter().enumerate() {
        if !band[k] {
            out.push(*face);
            parent.push(usize::MAX);
        }
    }
    let n = b.pqr.len();
    let kind = |k: usize| (split[b.e1[k]], split[b.e2[k]]);
    type Template = fn(usize, usize, usize, usize, usize) -> [usize; 3];
    let both: [Template; 3] = [|p, q, _r, _m1, m2| [p, q, m2], |p, _q, _r, m1, m2| [p, m2, m1], |_p, _q, r, m1, m2| [m1, m2, r]];
    let only1: [Template; 2] = [|p, q, _r, m1, _m2| [p, q, m1], |_p, q, r, m1, _m2| [m1, q, r]];
    let only2: [Template; 2] = [|p, q, _r, _m1, m2| [p, q, m2], |p, _q, r, _m1, m2| [p, m2, r]];
    let none: [Template; 1] = [|p, q, r, _m1, _m2| [p, q, r]];
    let groups: [(bool, bool, &[Template]); 4] = [(true, true, &both), (true, false, &only1), (false, true, &only2), (false, false, &none)];
    for (s1, s2, templates) in groups {
        let members: Vec<usize> = (0..n).filter(|&k| kind(k) == (s1, s2)).collect();
        for t in templates {
            for &k in &members {
                let [p, q, r] = b.pqr[k];
                out.push(t(p, q, r, base + b.e1[k], base + b.e2[k]));
                parent.push(k);
            }
        }
    }
    (out, parent)
}

fn sorted_unique(mut x: Vec<usize>) -> Vec<usize> {
    x.sort_unstable();
    x.dedup();
    x
}

/// Refine the band faces of `f` (see the module). `fixed[v]`: whether vertex `v` is an input
/// point; the fixed vertices are the first `tangents.len()`, and `tangents[v]` is the
/// vertical tangent of fixed vertex `v` (dz = 1). `base_pairs`: the crossing face pairs of
/// `f` itself (they are inherited, not caused by the refinement).
pub fn hermite_bands(v: &[V3], f: &[[usize; 3]], fixed: &[bool], tangents: &[V3], base_pairs: &[(usize, usize)]) -> Refined {
    let nv = v.len();
    let z = |i: usize| v[i][2];
    let mut band = vec![false; f.len()];
    let mut b = Bands { ids: Vec::new(), pqr: Vec::new(), e1: Vec::new(), e2: Vec::new() };
    for (k, &[a, bb, c]) in f.iter().enumerate() {
        if !(fixed[a] && fixed[bb] && fixed[c]) {
            continue;
        }
        let (ab, bc, ca) = (z(a) == z(bb), z(bb) == z(c), z(c) == z(a));
        if (ab && !bc) || (bc && !ca) || (ca && !ab) {
            band[k] = true;
            b.ids.push(k);
            let rot = if ab { 0 } else if bc { 1 } else { 2 };
            let fc = f[k];
            b.pqr.push([fc[rot], fc[(rot + 1) % 3], fc[(rot + 2) % 3]]);
        }
    }
    if b.ids.is_empty() {
        return Refined { vertices: v.to_vec(), faces: f.to_vec(), crossings: None };
    }
    let nb = b.pqr.len();
    // the slanted edges, (p, r) of every band face then (q, r), as sorted unique keys
    let ord = |a: usize, c: usize| if a <= c { (a, c) } else { (c, a) };
    let mut slots: Vec<(usize, usize)> = b.pqr.iter().map(|&[p, _, r]| ord(p, r)).collect();
    slots.extend(b.pqr.iter().map(|&[_, q, r]| ord(q, r)));
    let edges = sorted_edges(slots.iter().copied(), nv, true);
    let inv: Vec<usize> = slots.iter().map(|e| edges.binary_search(e).unwrap()).collect();
    b.e1 = inv[..nb].to_vec();
    b.e2 = inv[nb..].to_vec();
    let ne = edges.len();
    // midpoints: straight, and bent along the Hermite curve (moved at most a quarter of the edge)
    let mut v_lin = v.to_vec();
    let mut x = v.to_vec();
    for &(a, c) in &edges {
        let (x0, x1) = (v[a], v[c]);
        let dz = x1[2] - x0[2];
        let lin = [0.5 * (x0[0] + x1[0]), 0.5 * (x0[1] + x1[1]), 0.5 * (x0[2] + x1[2])];
        let mut off = [dz / 8.0 * (tangents[a][0] - tangents[c][0]), dz / 8.0 * (tangents[a][1] - tangents[c][1]), 0.0];
        let l = ((x1[0] - x0[0]).powi(2) + (x1[1] - x0[1]).powi(2) + (x1[2] - x0[2]).powi(2)).sqrt();
        let mag = (off[0] * off[0] + off[1] * off[1] + off[2] * off[2]).sqrt();
        let s = (0.25 * l / mag.max(1e-300)).min(1.0);
        off[0] *= s;
        off[1] *= s;
        v_lin.push(lin);
        x.push([lin[0] + off[0], lin[1] + off[1], lin[2] + off[2]]);
    }
    // an edge is split only when every face on it is a band face (no T-junction)
    let all = sorted_edges(f.iter().flat_map(|&[a, bb, c]| [(a, bb), (bb, c), (c, a)]), nv, false);
    let mut n_band = vec![0usize; ne];
    for &e in &inv {
        n_band[e] += 1;
    }
    let mut split: Vec<bool> = edges.iter().enumerate().map(|(k, e)| {
        let lo = all.partition_point(|x| x < e);
        let hi = all.partition_point(|x| x <= e);
        hi - lo == n_band[k]
    }).collect();
    let inherited: HashSet<(usize, usize)> = base_pairs.iter().map(|&(a, c)| ord(a, c)).collect();
    let other_ids: Vec<usize> = (0..f.len()).filter(|&k| !band[k]).collect();
    let origin = |parent: &[usize]| -> Vec<usize> {
        let mut o = Vec::with_capacity(parent.len());
        let mut next_other = 0;
        for &p in parent {
            if p == usize::MAX {
                o.push(other_ids[next_other]);
                next_other += 1;
            } else {
                o.push(b.ids[p]);
            }
        }
        o
    };
    let (mut f_new, mut parent) = split_faces(f, &band, &b, &split, nv);
    let new_pairs = |pairs: Vec<(usize, usize)>, parent: &[usize]| -> Vec<(usize, usize)> {
        if inherited.is_empty() || pairs.is_empty() {
            return pairs;
        }
        let o = origin(parent);
        pairs.into_iter().filter(|&(a, c)| !inherited.contains(&ord(o[a], o[c]))).collect()
    };
    let mut reverted = vec![false; x.len()];
    reverted[..nv].iter_mut().for_each(|r| *r = true);
    let mut active: Vec<bool> = parent.iter().map(|&p| p != usize::MAX).collect();
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    for _ in 0..ROUNDS {
        pairs = new_pairs(crossings(&x, &f_new, Some(&active)), &parent);
        if pairs.is_empty() {
            break;
        }
        let faces_bad = sorted_unique(pairs.iter().flat_map(|&(a, c)| [a, c]).collect());
        let mut is_bad_v = vec![false; x.len()];
        for &k in &faces_bad {
            for &u in &f_new[k] {
                is_bad_v[u] = true;
            }
        }
        let mut in_ring = vec![false; x.len()];
        for face in &f_new {
            if face.iter().any(|&u| is_bad_v[u]) {
                for &u in face {
                    in_ring[u] = true;
                }
            }
        }
        let movable: Vec<usize> = (0..x.len()).filter(|&u| in_ring[u] && !reverted[u]).collect();
        if !movable.is_empty() {
            let mut is_mov = vec![false; x.len()];
            for &u in &movable {
                x[u] = v_lin[u];
                reverted[u] = true;
                is_mov[u] = true;
            }
            active = f_new.iter().map(|face| face.iter().any(|&u| is_mov[u])).collect();
            for &k in &faces_bad {
                active[k] = true;
            }
            continue;
        }
        let bad = sorted_unique(faces_bad.iter().map(|&k| parent[k]).filter(|&p| p != usize::MAX).collect());
        let e_bad = sorted_unique(bad.iter().flat_map(|&k| [b.e1[k], b.e2[k]]).collect());
        if !e_bad.iter().any(|&e| split[e]) {
            break; // what is left crosses in the unrefined surface too
        }
        for &e in &e_bad {
            split[e] = false;
        }
        (f_new, parent) = split_faces(f, &band, &b, &split, nv);
        active = parent.iter().map(|&p| p != usize::MAX).collect();
    }
    let found = if base_pairs.is_empty() && pairs.is_empty() {
        Vec::new()
    } else if !pairs.is_empty() {
        crossings(&x, &f_new, None) // something new still crosses: find everything
    } else {
        // only the inherited crossings are left, among the faces they involved
        let mut involved = vec![false; f.len()];
        for &(a, c) in &inherited {
            involved[a] = true;
            involved[c] = true;
        }
        let o = origin(&parent);
        let act: Vec<bool> = o.iter().map(|&k| involved[k]).collect();
        crossings(&x, &f_new, Some(&act))
    };
    // drop the midpoints of edges left whole (the input points keep their ids)
    let mut used = vec![false; x.len()];
    used[..nv].iter_mut().for_each(|u| *u = true);
    for face in &f_new {
        for &u in face {
            used[u] = true;
        }
    }
    let mut remap = vec![usize::MAX; x.len()];
    let mut verts = Vec::with_capacity(x.len());
    for (u, p) in x.iter().enumerate() {
        if used[u] {
            remap[u] = verts.len();
            verts.push(*p);
        }
    }
    let faces = f_new.iter().map(|face| face.map(|u| remap[u])).collect();
    Refined { vertices: verts, faces, crossings: Some(found) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sorted_edges_is_the_plain_sort() {
        let mut g = crate::testing::XorShift(0x9e37_79b9_7f4a_7c15);
        let mut rnd = |n: usize| (g.next_u64() % n as u64) as usize;
        for case in 0..50 {
            let nv = 1 + rnd(40);
            let edges: Vec<(usize, usize)> = (0..rnd(200)).map(|_| (rnd(nv), rnd(nv))).collect();
            let mut want: Vec<(usize, usize)> = edges.iter().map(|&(a, b)| (a.min(b), a.max(b))).collect();
            want.sort_unstable();
            assert_eq!(sorted_edges(edges.iter().copied(), nv, false), want, "case {case}");
            want.dedup();
            assert_eq!(sorted_edges(edges.iter().copied(), nv, true), want, "case {case}");
        }
    }

    #[test]
    fn a_band_between_two_squares_is_refined_and_keeps_its_input_points() {
        // a square tube between z = 0 and z = 1, its walls banded
        let sq = |z: f64| [[0.0, 0.0, z], [1.0, 0.0, z], [1.0, 1.0, z], [0.0, 1.0, z]];
        let v: Vec<V3> = sq(0.0).into_iter().chain(sq(1.0)).collect();
        let mut f = Vec::new();
        for k in 0..4 {
            let (a, b, c, d) = (k, (k + 1) % 4, 4 + k, 4 + (k + 1) % 4);
            f.push([a, b, d]);
            f.push([a, d, c]);
        }
        let fixed = vec![true; 8];
        let t = vec![[0.0, 0.0, 1.0]; 8];
        let r = hermite_bands(&v, &f, &fixed, &t, &[]);
        assert_eq!(&r.vertices[..8], &v[..]);
        assert!(r.faces.len() > f.len());
        assert_eq!(r.crossings, Some(vec![]));
        // straight tangents: every midpoint on its edge's midpoint
        for p in &r.vertices[8..] {
            assert!((p[2] - 0.5).abs() < 1e-12);
        }
    }
}
