//! Signed distance to the region of a slice, sampled on a grid (the morph's fields).

use super::segtree::SegmentTree;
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
    // the distances: a nearest-segment query in a bounding-volume tree of the segments for
    // each node, started from the nearest segment of the node before it in its column (its
    // distance bounds this node's from the start, so that only the boxes nearer than that are
    // opened: the segments within about a grid step of the nearest)
    let tree = SegmentTree::new(&segs);
    let mut near = 0usize;
    let mut stack: Vec<u32> = Vec::new();
    for i in 0..nx {
        let x = xs[i];
        for j in 0..ny {
            let p = [x, ys[j]];
            let (best, k) = tree.nearest(p, near, &mut stack);
            near = k;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tree_search_is_the_least_distance_over_every_segment() {
        // jagged contours (a star and a hole in it, and a far square), nodes inside, outside
        // and on the boundary: every distance is the minimum over all segments, and the sign
        // is the even-odd interior's
        let star: Vec<Pt> = (0..57)
            .map(|k| {
                let t = k as f64 / 57.0 * std::f64::consts::TAU;
                let r = if k % 2 == 0 { 5.0 } else { 2.0 + 0.03 * k as f64 };
                [r * t.cos(), r * t.sin()]
            })
            .collect();
        let hole: Vec<Pt> = vec![[-0.5, -0.5], [-0.5, 0.5], [0.5, 0.5], [0.5, -0.5]];
        let far: Vec<Pt> = vec![[20.0, 20.0], [21.0, 20.0], [21.0, 21.0], [20.0, 21.0]];
        let contours: Vec<&[Pt]> = vec![&star, &hole, &far];
        let xs: Vec<f64> = (0..61).map(|i| -7.0137 + 0.25 * i as f64 + 1e-3 * (i % 3) as f64).collect();
        let ys: Vec<f64> = (0..53).map(|j| -6.5 + 0.27 * j as f64).collect();
        let got = signed_distance_grid(&contours, &xs, &ys);
        let segs: Vec<(Pt, Pt)> =
            contours.iter().flat_map(|c| (0..c.len()).map(move |k| (c[k], c[(k + 1) % c.len()]))).collect();
        for (i, &x) in xs.iter().enumerate() {
            for (j, &y) in ys.iter().enumerate() {
                let want = segs.iter().map(|&(a, b)| point_segment_distance_squared([x, y], a, b)).fold(f64::INFINITY, f64::min).sqrt();
                let g = got[i * ys.len() + j];
                assert_eq!(g.abs(), want, "node ({x}, {y})");
                let crossings = segs.iter().filter(|&&(a, b)| (a[0] <= x) != (b[0] <= x) && a[1] + (x - a[0]) * (b[1] - a[1]) / (b[0] - a[0]) < y).count();
                assert_eq!(g > 0.0, crossings % 2 == 1, "node ({x}, {y})");
            }
        }
        // no segment: outside everywhere
        assert!(signed_distance_grid(&[], &xs, &ys).iter().all(|&d| d == f64::NEG_INFINITY));
    }
}
