//! Self-intersection of triangle meshes: pairs of triangles that share no edge and whose
//! interiors meet (an edge of one passes through the other's interior; touching at a shared
//! vertex does not count, nor do coplanar overlaps), found with a uniform grid.

type V3 = [f64; 3];

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Where segment pq crosses the interior of triangle abc, if it does: its ends lie on opposite
/// sides of the triangle's plane, farther than `tol` from it (an end within `tol` touches the
/// plane; a segment within `tol` of it is coplanar, neither counts), and the crossing point
/// lies inside the triangle by a relative margin.
fn segment_hit_point(p: V3, q: V3, a: V3, b: V3, c: V3, tol: f64) -> Option<V3> {
    let n = cross(sub(b, a), sub(c, a));
    let nn = dot(n, n).sqrt();
    if nn == 0.0 {
        return None; // a degenerate triangle has no interior
    }
    let dp = dot(n, sub(p, a)) / nn;
    let dq = dot(n, sub(q, a)) / nn;
    if dp.abs() <= tol || dq.abs() <= tol || (dp > 0.0) == (dq > 0.0) {
        return None;
    }
    let t = dp / (dp - dq);
    let x = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), p[2] + t * (q[2] - p[2])];
    // barycentric coordinates of x (signed sub-areas over the whole)
    let eps = 1e-9;
    let nn2 = nn * nn;
    for (u, v) in [(a, b), (b, c), (c, a)] {
        let w = dot(cross(sub(v, u), sub(x, u)), n) / nn2;
        if w <= eps {
            return None;
        }
    }
    Some(x)
}

fn size(t: &[V3; 3]) -> f64 {
    (0..3).map(|k| dot(sub(t[k], t[(k + 1) % 3]), sub(t[k], t[(k + 1) % 3]))).fold(0.0, f64::max).sqrt()
}

/// Do the triangles cross? Distances below a billionth of their size count as contact; with a
/// `shared` vertex, a crossing within a millionth of their size from it is their contact
/// there, not a crossing.
fn tri_intersect(t1: [V3; 3], t2: [V3; 3], shared: Option<V3>) -> bool {
    let scale = size(&t1).max(size(&t2));
    let tol = 1e-9 * scale;
    // quick rejection: one triangle strictly on one side of the other's plane
    let side_apart = |a: &[V3; 3], b: &[V3; 3]| -> bool {
        let n = cross(sub(a[1], a[0]), sub(a[2], a[0]));
        let nn = dot(n, n).sqrt();
        if nn == 0.0 {
            return true; // degenerate: no interior to cross
        }
        let (mut pos, mut neg) = (false, false);
        for p in b {
            let d = dot(n, sub(*p, a[0])) / nn;
            if d > tol {
                pos = true;
            } else if d < -tol {
                neg = true;
            }
        }
        !(pos && neg)
    };
    if side_apart(&t1, &t2) || side_apart(&t2, &t1) {
        return false;
    }
    let near_shared = 1e-6 * scale;
    let counts = |x: Option<V3>| match (x, shared) {
        (Some(pt), Some(sv)) => dot(sub(pt, sv), sub(pt, sv)).sqrt() > near_shared,
        (Some(_), None) => true,
        (None, _) => false,
    };
    for k in 0..3 {
        if counts(segment_hit_point(t1[k], t1[(k + 1) % 3], t2[0], t2[1], t2[2], tol)) {
            return true;
        }
        if counts(segment_hit_point(t2[k], t2[(k + 1) % 3], t1[0], t1[1], t1[2], tol)) {
            return true;
        }
    }
    false
}

/// Connected components of the graph on `n` nodes with edges `(a[k], b[k])`: the label of
/// each node is the smallest node of its component (union-find).
pub fn graph_components(n: usize, a: &[usize], b: &[usize]) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for (&x, &y) in a.iter().zip(b) {
        let (rx, ry) = (find(&mut parent, x), find(&mut parent, y));
        if rx != ry {
            let (lo, hi) = (rx.min(ry), rx.max(ry));
            parent[hi] = lo;
        }
    }
    (0..n).map(|x| find(&mut parent, x)).collect()
}

/// Pairs of faces (i < j, sharing no edge) that intersect, up to `limit` of them.
pub fn self_intersections(vertices: &[V3], faces: &[[usize; 3]], limit: usize) -> Vec<(usize, usize)> {
    self_intersections_among(vertices, faces, None, limit)
}

/// As [`self_intersections`], testing only pairs with at least one face marked in `active`
/// (all pairs when None): after a change to some faces, the pairs that can have changed.
pub fn self_intersections_among(vertices: &[V3], faces: &[[usize; 3]], active: Option<&[bool]>, limit: usize) -> Vec<(usize, usize)> {
    let nf = faces.len();
    if nf == 0 {
        return Vec::new();
    }
    let tri = |f: &[usize; 3]| [vertices[f[0]], vertices[f[1]], vertices[f[2]]];
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut mean_size = 0.0;
    let boxes: Vec<(V3, V3)> = faces.iter().map(|f| {
        let t = tri(f);
        let mut a = [f64::INFINITY; 3];
        let mut b = [f64::NEG_INFINITY; 3];
        for p in t {
            for k in 0..3 {
                a[k] = a[k].min(p[k]);
                b[k] = b[k].max(p[k]);
            }
        }
        for k in 0..3 {
            lo[k] = lo[k].min(a[k]);
            hi[k] = hi[k].max(b[k]);
        }
        mean_size += (0..3).map(|k| b[k] - a[k]).fold(0.0, f64::max);
        (a, b)
    }).collect();
    mean_size /= nf as f64;
    let cell = (mean_size * 1.5).max(1e-12);
    let dims: Vec<usize> = (0..3).map(|k| (((hi[k] - lo[k]) / cell).ceil() as usize).clamp(1, 512)).collect();
    let cellk: Vec<f64> = (0..3).map(|k| ((hi[k] - lo[k]) / dims[k] as f64).max(1e-12)).collect();
    let idx = |p: V3, k: usize| (((p[k] - lo[k]) / cellk[k]).floor().max(0.0) as usize).min(dims[k] - 1);
    let cell_id = |x: usize, y: usize, z: usize| ((x * dims[1] + y) * dims[2] + z) as u64;
    // with `active`, only the cells an active face touches matter
    let marked: Option<std::collections::HashSet<u64>> = active.map(|act| {
        let mut m = std::collections::HashSet::new();
        for (i, (a, b)) in boxes.iter().enumerate() {
            if !act[i] {
                continue;
            }
            for x in idx(*a, 0)..=idx(*b, 0) {
                for y in idx(*a, 1)..=idx(*b, 1) {
                    for z in idx(*a, 2)..=idx(*b, 2) {
                        m.insert(cell_id(x, y, z));
                    }
                }
            }
        }
        m
    });
    let mut entries: Vec<(u64, u32)> = Vec::new();
    for (i, (a, b)) in boxes.iter().enumerate() {
        for x in idx(*a, 0)..=idx(*b, 0) {
            for y in idx(*a, 1)..=idx(*b, 1) {
                for z in idx(*a, 2)..=idx(*b, 2) {
                    let c = cell_id(x, y, z);
                    if marked.as_ref().is_none_or(|m| m.contains(&c)) {
                        entries.push((c, i as u32));
                    }
                }
            }
        }
    }
    entries.sort_unstable();
    // the groups of faces sharing a cell, tested in parallel
    let mut groups: Vec<(usize, usize)> = Vec::new();
    let mut s0 = 0;
    while s0 < entries.len() {
        let mut s1 = s0;
        while s1 < entries.len() && entries[s1].0 == entries[s0].0 {
            s1 += 1;
        }
        if s1 - s0 > 1 {
            groups.push((s0, s1));
        }
        s0 = s1;
    }
    use rayon::prelude::*;
    let mut out: Vec<(usize, usize)> = groups
        .par_iter()
        .flat_map_iter(|&(s0, s1)| {
            let c = entries[s0].0;
            let list = &entries[s0..s1];
            let mut found = Vec::new();
            for (a, &(_, i)) in list.iter().enumerate() {
                for &(_, j) in &list[a + 1..] {
                    let (i, j) = (i.min(j) as usize, i.max(j) as usize);
                    if let Some(act) = active {
                        if !act[i] && !act[j] {
                            continue;
                        }
                    }
                    let (bi, bj) = (boxes[i], boxes[j]);
                    if (0..3).any(|k| bi.1[k] < bj.0[k] || bj.1[k] < bi.0[k]) {
                        continue;
                    }
                    // test each pair once: in the cell of the lower corner of the boxes' overlap
                    let corner = [bi.0[0].max(bj.0[0]), bi.0[1].max(bj.0[1]), bi.0[2].max(bj.0[2])];
                    if cell_id(idx(corner, 0), idx(corner, 1), idx(corner, 2)) != c {
                        continue;
                    }
                    let (fi, fj) = (faces[i], faces[j]);
                    // neighbours across an edge cannot cross; faces that share one vertex can
                    // (a fold at the vertex): their contact at the vertex itself is not counted
                    let common: Vec<usize> = fi.iter().copied().filter(|v| fj.contains(v)).collect();
                    if common.len() >= 2 {
                        continue;
                    }
                    if tri_intersect(tri(&fi), tri(&fj), common.first().map(|&c| vertices[c])) {
                        found.push((i, j));
                    }
                }
            }
            found
        })
        .collect();
    out.sort_unstable();
    out.truncate(limit);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_by_union_find() {
        assert_eq!(graph_components(6, &[0, 4, 2], &[1, 3, 1]), vec![0, 0, 0, 3, 3, 5]);
        assert!(graph_components(0, &[], &[]).is_empty());
    }

    #[test]
    fn finds_crossing_triangles() {
        let v = vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.5, 0.5, -1.0], [0.5, 0.5, 1.0], [3.0, 3.0, 0.0]];
        let f = vec![[0, 1, 2], [3, 4, 5]];
        assert_eq!(self_intersections(&v, &f, 10), vec![(0, 1)]);
        let f2 = vec![[0, 1, 2], [0, 4, 5]]; // sharing a vertex, touching only there
        assert!(self_intersections(&v, &f2, 10).is_empty());
        // sharing a vertex and folded through each other: counted
        let fold = vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [1.0, 0.5, -1.0], [0.6, 0.8, 1.0]];
        assert_eq!(self_intersections(&fold, &[[0, 1, 2], [0, 3, 4]], 10), vec![(0, 1)]);
        // neighbours across an edge: never
        assert!(self_intersections(&fold, &[[0, 1, 2], [0, 1, 4]], 10).is_empty());
        let far = vec![[0.0, 0.0, 5.0], [1.0, 0.0, 5.0], [0.0, 1.0, 5.0]];
        let mut v3 = v.clone();
        v3.extend(far);
        assert!(self_intersections(&v3, &[[0, 1, 2], [6, 7, 8]], 10).is_empty());
    }
}
