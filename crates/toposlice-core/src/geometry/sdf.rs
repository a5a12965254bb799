//! Signed distance to the region of a slice, sampled on a grid (the morph's fields).

use super::*;

/// Signed distance to a region bounded by polygons, sampled on a rectilinear grid.
///
/// The region is the even-odd interior of `contours` (an outer contour minus its holes, when
/// both are given). Grid point `(i, j)` is `(xs[i], ys[j])` (both increasing); the result is
/// `nx × ny` in row-major order (index `i * ny + j`), positive inside, negative outside, its
/// magnitude the exact distance to the nearest boundary segment.
pub fn signed_distance_grid(contours: &[&[Pt]], xs: &[f64], ys: &[f64]) -> Vec<f64> {
    let (nx, ny) = (xs.len(), ys.len());
    let mut out = vec![f64::INFINITY; nx * ny];
    if nx == 0 || ny == 0 {
        return out;
    }
    let segs: Vec<(Pt, Pt)> = contours
        .iter()
        .filter(|c| c.len() >= 2)
        .flat_map(|c| (0..c.len()).map(move |k| (c[k], c[(k + 1) % c.len()])))
        .collect();
    if segs.is_empty() {
        return vec![f64::NEG_INFINITY; nx * ny];
    }
    // buckets of segments over the grid's extent (segments outside are clamped in)
    let (x0, y0) = (xs[0], ys[0]);
    let span = (xs[nx - 1] - x0).max(ys[ny - 1] - y0).max(f64::MIN_POSITIVE);
    let nb = ((segs.len() as f64).sqrt().ceil() as usize).clamp(1, 256);
    let bsize = span / nb as f64;
    let bx = (((xs[nx - 1] - x0) / bsize).floor() as usize + 1).max(1);
    let by = (((ys[ny - 1] - y0) / bsize).floor() as usize + 1).max(1);
    let cell = |x: f64, y: f64| -> (usize, usize) {
        let i = ((x - x0) / bsize).floor().clamp(0.0, (bx - 1) as f64) as usize;
        let j = ((y - y0) / bsize).floor().clamp(0.0, (by - 1) as f64) as usize;
        (i, j)
    };
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); bx * by];
    for (k, &(a, b)) in segs.iter().enumerate() {
        let (i0, j0) = cell(a[0].min(b[0]), a[1].min(b[1]));
        let (i1, j1) = cell(a[0].max(b[0]), a[1].max(b[1]));
        for i in i0..=i1 {
            for j in j0..=j1 {
                buckets[i * by + j].push(k as u32);
            }
        }
    }
    for i in 0..nx {
        let x = xs[i];
        for j in 0..ny {
            let y = ys[j];
            let (ci, cj) = cell(x, y);
            // how far the point lies inside its own cell: a segment outside the rings 0..r
            // of cells around it lies at least r * bsize + that away
            let inset = (x - (x0 + ci as f64 * bsize)).min(x0 + (ci + 1) as f64 * bsize - x)
                .min(y - (y0 + cj as f64 * bsize)).min(y0 + (cj + 1) as f64 * bsize - y).max(0.0);
            // (squared distances: the square root, monotone, is taken once at the end)
            let mut best = f64::INFINITY;
            let mut r = 0usize;
            loop {
                let (ilo, ihi) = (ci.saturating_sub(r), (ci + r).min(bx - 1));
                let (jlo, jhi) = (cj.saturating_sub(r), (cj + r).min(by - 1));
                for bi in ilo..=ihi {
                    for bj in jlo..=jhi {
                        if bi.abs_diff(ci).max(bj.abs_diff(cj)) != r {
                            continue; // inner rings were searched already
                        }
                        for &k in &buckets[bi * by + bj] {
                            let (a, b) = segs[k as usize];
                            let d = point_segment_distance_squared([x, y], a, b);
                            if d < best {
                                best = d;
                            }
                        }
                    }
                }
                // a segment in no bucket of rings 0..r lies at least r * bsize + inset away
                let covered = ilo == 0 && jlo == 0 && ihi == bx - 1 && jhi == by - 1;
                let reach = r as f64 * bsize + inset;
                if covered || best <= reach * reach {
                    break;
                }
                r += 1;
            }
            out[i * ny + j] = best.sqrt();
        }
    }
    // even-odd inside test by scanlines along y for each grid column x
    let mut ys_cross: Vec<f64> = Vec::new();
    for i in 0..nx {
        let x = xs[i];
        ys_cross.clear();
        for &(a, b) in &segs {
            if (a[0] <= x) != (b[0] <= x) {
                ys_cross.push(a[1] + (x - a[0]) * (b[1] - a[1]) / (b[0] - a[0]));
            }
        }
        ys_cross.sort_by(|p, q| p.total_cmp(q));
        let mut k = 0;
        for j in 0..ny {
            while k < ys_cross.len() && ys_cross[k] < ys[j] {
                k += 1;
            }
            if k % 2 == 0 {
                out[i * ny + j] = -out[i * ny + j];
            }
        }
    }
    out
}
