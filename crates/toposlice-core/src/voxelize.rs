//! Voxel masks of closed triangle meshes by winding numbers along rays.
//!
//! The mesh is given in *index coordinates* of the grid: voxel `(i, j, k)` is centred at the
//! point `(i, j, k)`. The caller maps patient coordinates to index coordinates (any origin,
//! spacing and direction, oblique grids included), so this module only knows a unit grid.
//!
//! One ray runs along +x through the centre row `(j, k)` of voxels. Each face whose
//! projection onto the (y, z) plane covers the ray's point crosses it at one x, with the sign
//! of the face's normal x-component (outward faces met first point towards -x). A voxel is
//! inside where the winding number, the sum of `-sign` over the crossings before its centre,
//! is positive: a union of the components, holes left empty, and independent of the
//! triangulation. A point on a shared edge or vertex belongs to exactly one face of each
//! sheet by the top-left rule, evaluated on each edge with its endpoints in a fixed order, so
//! a ray through a mesh edge counts it once (the common case here: voxel-centre planes
//! through the input contours).

use crate::error::{CoreError, Result};

type V3 = [f64; 3];

/// The largest grid a mask is computed on (voxels); the Python layer has its own limit.
pub const MAX_VOXELS: usize = 1 << 34;

/// Edge function of point `(pu, pv)` against the edge from `a` to `b`, computed with the two
/// endpoints in index order so that the two faces of an edge get the same number.
#[inline]
fn edge(a: usize, b: usize, pa: [f64; 2], pb: [f64; 2], pu: f64, pv: f64) -> f64 {
    let (lo, hi, s) = if a < b { (pa, pb, 1.0) } else { (pb, pa, -1.0) };
    s * ((hi[0] - lo[0]) * (pv - lo[1]) - (hi[1] - lo[1]) * (pu - lo[0]))
}

/// Whether a point with edge value `e` on the edge from `pa` to `pb` (of a counter-clockwise
/// triangle) belongs to the triangle: inside when positive; on the edge only for left edges
/// (going down) and top edges (horizontal, going left).
#[inline]
fn owns(e: f64, pa: [f64; 2], pb: [f64; 2]) -> bool {
    if e > 0.0 {
        return true;
    }
    if e < 0.0 {
        return false;
    }
    let (du, dv) = (pb[0] - pa[0], pb[1] - pa[1]);
    dv < 0.0 || (dv == 0.0 && du < 0.0)
}

/// The mask of the closed, outward-oriented mesh (`vertices` in index coordinates) on the
/// grid of `shape` voxels, flat in C order: `mask[(i * ny + j) * nz + k]`, 1 inside.
pub fn voxelize(vertices: &[V3], faces: &[[usize; 3]], shape: [usize; 3]) -> Result<Vec<u8>> {
    let [nx, ny, nz] = shape;
    let total = nx.checked_mul(ny).and_then(|a| a.checked_mul(nz));
    let total = match total {
        Some(t) if t <= MAX_VOXELS => t,
        _ => return Err(CoreError::TooLarge(format!("a grid of {nx} x {ny} x {nz} voxels is too large"))),
    };
    if vertices.iter().any(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(CoreError::InvalidArgument("vertex coordinates must be finite".into()));
    }
    if let Some(f) = faces.iter().find(|f| f.iter().any(|&v| v >= vertices.len())) {
        return Err(CoreError::InvalidArgument(format!("face {f:?} refers to a vertex out of range 0..{}", vertices.len())));
    }
    let mut mask = vec![0u8; total];
    if total == 0 {
        return Ok(mask);
    }
    // crossings: (column j * nz + k, x, contribution)
    let mut hits: Vec<(u64, f64, i8)> = Vec::new();
    for f in faces {
        let p = [vertices[f[0]], vertices[f[1]], vertices[f[2]]];
        let q = p.map(|v| [v[1], v[2]]);
        let area = (q[1][0] - q[0][0]) * (q[2][1] - q[0][1]) - (q[1][1] - q[0][1]) * (q[2][0] - q[0][0]);
        if area == 0.0 || !area.is_finite() {
            continue; // parallel to the rays: met by none
        }
        // counter-clockwise in (y, z): reorder; the normal's x-component has the sign of area
        let (ids, q) = if area > 0.0 { (*f, q) } else { ([f[0], f[2], f[1]], [q[0], q[2], q[1]]) };
        let contribution: i8 = if area > 0.0 { -1 } else { 1 };
        let (umin, umax) = (q[0][0].min(q[1][0]).min(q[2][0]), q[0][0].max(q[1][0]).max(q[2][0]));
        let (vmin, vmax) = (q[0][1].min(q[1][1]).min(q[2][1]), q[0][1].max(q[1][1]).max(q[2][1]));
        if umax < 0.0 || vmax < 0.0 || umin > (ny - 1) as f64 || vmin > (nz - 1) as f64 {
            continue;
        }
        let j0 = umin.ceil().max(0.0) as usize;
        let j1 = (umax.floor() as usize).min(ny - 1);
        let k0 = vmin.ceil().max(0.0) as usize;
        let k1 = (vmax.floor() as usize).min(nz - 1);
        let aa = area.abs();
        for j in j0..=j1 {
            let u = j as f64;
            for k in k0..=k1 {
                let v = k as f64;
                let e0 = edge(ids[1], ids[2], q[1], q[2], u, v);
                let e1 = edge(ids[2], ids[0], q[2], q[0], u, v);
                let e2 = edge(ids[0], ids[1], q[0], q[1], u, v);
                if !(owns(e0, q[1], q[2]) && owns(e1, q[2], q[0]) && owns(e2, q[0], q[1])) {
                    continue;
                }
                let pv = if area > 0.0 { p } else { [p[0], p[2], p[1]] };
                let x = (e0 * pv[0][0] + e1 * pv[1][0] + e2 * pv[2][0]) / aa;
                hits.push(((j * nz + k) as u64, x, contribution));
            }
        }
    }
    hits.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let stride = ny * nz;
    let mut s = 0;
    while s < hits.len() {
        let col = hits[s].0;
        let mut e = s;
        while e < hits.len() && hits[e].0 == col {
            e += 1;
        }
        let mut winding: i64 = 0;
        for c in s..e {
            winding += hits[c].2 as i64;
            if winding > 0 && c + 1 < e {
                // voxels i with x_c < i <= x_{c+1}
                let from = (hits[c].1.floor() + 1.0).max(0.0);
                let to = hits[c + 1].1.floor().min((nx - 1) as f64);
                if from <= to {
                    for i in from as usize..=to as usize {
                        mask[i * stride + col as usize] = 1;
                    }
                }
            }
        }
        s = e;
    }
    Ok(mask)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An axis-aligned box [a, b]^3 as 12 outward triangles.
    fn cube(a: V3, b: V3) -> (Vec<V3>, Vec<[usize; 3]>) {
        let v: Vec<V3> = (0..8)
            .map(|n| [if n & 1 == 0 { a[0] } else { b[0] }, if n & 2 == 0 { a[1] } else { b[1] }, if n & 4 == 0 { a[2] } else { b[2] }])
            .collect();
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let mut f = Vec::new();
        for q in quads {
            f.push([q[0], q[1], q[2]]);
            f.push([q[0], q[2], q[3]]);
        }
        (v, f)
    }

    fn count(m: &[u8]) -> usize {
        m.iter().map(|&x| x as usize).sum()
    }

    #[test]
    fn a_box_between_centres() {
        let (v, f) = cube([0.5, 1.5, 2.5], [4.5, 3.5, 6.5]);
        let m = voxelize(&v, &f, [8, 8, 8]).unwrap();
        assert_eq!(count(&m), 4 * 2 * 4);
        let at = |i: usize, j: usize, k: usize| m[(i * 8 + j) * 8 + k];
        assert_eq!(at(1, 2, 3), 1);
        assert_eq!(at(0, 2, 3), 0);
    }

    #[test]
    fn a_box_whose_faces_pass_through_centres_counts_each_once() {
        // faces exactly on voxel centres: each face plane holds a layer of centres, taken on
        // one side only, and the triangles' shared diagonals do not double count
        let (v, f) = cube([1.0, 1.0, 1.0], [5.0, 4.0, 3.0]);
        let m = voxelize(&v, &f, [8, 8, 8]).unwrap();
        let n = count(&m);
        // the exact number depends on the tie rule, but it lies between the open and the
        // closed box, and every interior voxel is in
        let (open, closed) = (3 * 2, 5 * 4 * 3);
        assert!((open..=closed).contains(&n), "{n}");
        for i in 2..5 {
            for j in 2..4 {
                assert_eq!(m[(i * 8 + j) * 8 + 2], 1);
            }
        }
    }

    #[test]
    fn a_hollow_box_and_overlapping_boxes() {
        let (mut v, mut f) = cube([0.5, 0.5, 0.5], [6.5, 6.5, 6.5]);
        let (v2, f2) = cube([2.5, 2.5, 2.5], [4.5, 4.5, 4.5]);
        let n = v.len();
        v.extend(v2);
        f.extend(f2.iter().map(|t| [t[0] + n, t[2] + n, t[1] + n])); // inward: a cavity
        let m = voxelize(&v, &f, [8, 8, 8]).unwrap();
        assert_eq!(count(&m), 6 * 6 * 6 - 2 * 2 * 2);
        // two overlapping outward boxes: their union
        let (mut v, mut f) = cube([0.5, 0.5, 0.5], [3.5, 3.5, 3.5]);
        let (v2, f2) = cube([2.5, 0.5, 0.5], [5.5, 3.5, 3.5]);
        let n = v.len();
        v.extend(v2);
        f.extend(f2.iter().map(|t| [t[0] + n, t[1] + n, t[2] + n]));
        let m = voxelize(&v, &f, [8, 8, 8]).unwrap();
        assert_eq!(count(&m), 5 * 3 * 3);
    }

    #[test]
    fn outside_the_grid_and_bad_input() {
        let (v, f) = cube([-10.0, -10.0, -10.0], [-5.0, -5.0, -5.0]);
        assert_eq!(count(&voxelize(&v, &f, [4, 4, 4]).unwrap()), 0);
        let (v, f) = cube([-10.5, -10.5, -10.5], [20.5, 20.5, 20.5]);
        assert_eq!(count(&voxelize(&v, &f, [4, 4, 4]).unwrap()), 64);
        assert!(voxelize(&[[f64::NAN, 0.0, 0.0]], &[], [2, 2, 2]).is_err());
        assert!(voxelize(&v, &[[0, 1, 99]], [2, 2, 2]).is_err());
        assert!(voxelize(&v, &f, [1 << 20, 1 << 20, 1 << 20]).is_err());
        assert!(voxelize(&v, &f, [0, 3, 3]).unwrap().is_empty());
    }
}
