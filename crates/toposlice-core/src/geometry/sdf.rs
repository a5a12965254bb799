//! Signed distance to the region of a slice, sampled on a grid (the morph's fields).

use super::segtree::{SegmentTree, ROUNDING_MARGIN};

/// Nodes per side of the blocks whose candidate segments are gathered at once.
const BLOCK: usize = 8;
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
    // the distances, by blocks of nodes: the segment nearest the block's centre bounds every
    // node's distance (by its farthest corner: the distance to a segment is convex), so only
    // the segments within that bound of the block (the tree's leaves near it, with a margin
    // far above rounding) can be nearest to one of its nodes; each node's distance is the
    // least over those, the same value as over every segment
    let tree = SegmentTree::new(&segs);
    let scale = segs.iter().fold(1.0f64, |m, (a, b)| m.max(a[0].abs()).max(a[1].abs()).max(b[0].abs()).max(b[1].abs()));
    let scale = xs.iter().chain(ys).fold(scale, |m, v| m.max(v.abs()));
    let margin = 1e-9 * scale;
    let mut near = 0usize;
    let mut stack: Vec<u32> = Vec::new();
    let (mut ax, mut ay, mut ex, mut ey, mut l2) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut cand: Vec<usize> = Vec::new();
    let (mut node_x, mut node_y, mut best) = (Vec::new(), Vec::new(), Vec::new());
    for bi in (0..nx).step_by(BLOCK) {
        let i1 = (bi + BLOCK).min(nx);
        for bj in (0..ny).step_by(BLOCK) {
            let j1 = (bj + BLOCK).min(ny);
            let (lo, hi) = ([xs[bi], ys[bj]], [xs[i1 - 1], ys[j1 - 1]]);
            let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
            let (_, k) = tree.nearest(centre, near, &mut stack);
            near = k;
            let (a, b) = segs[k];
            let u = [lo, [lo[0], hi[1]], [hi[0], lo[1]], hi].iter().map(|&c| point_segment_distance_squared(c, a, b)).fold(0.0f64, f64::max).sqrt();
            let bound = (u * (1.0 + ROUNDING_MARGIN) + margin).powi(2);
            ax.clear();
            ay.clear();
            ex.clear();
            ey.clear();
            l2.clear();
            // (the leaves' segments whose own boxes lie within the bound)
            cand.clear();
            tree.near_box(lo, hi, bound, &mut stack, |k| cand.push(k));
            for &k in &cand {
                let (a, b) = segs[k];
                let dx = (a[0].min(b[0]) - hi[0]).max(lo[0] - a[0].max(b[0])).max(0.0);
                let dy = (a[1].min(b[1]) - hi[1]).max(lo[1] - a[1].max(b[1])).max(0.0);
                if dx * dx + dy * dy > bound {
                    continue;
                }
                let e = [b[0] - a[0], b[1] - a[1]];
                ax.push(a[0]);
                ay.push(a[1]);
                ex.push(e[0]);
                ey.push(e[1]);
                l2.push(e[0] * e[0] + e[1] * e[1]);
            }
            // the block's nodes side by side, then the least over the candidates of each
            node_x.clear();
            node_y.clear();
            for &x in &xs[bi..i1] {
                for &y in &ys[bj..j1] {
                    node_x.push(x);
                    node_y.push(y);
                }
            }
            best.clear();
            best.resize(node_x.len(), f64::INFINITY);
            let segs = (&ax[..], &ay[..], &ex[..], &ey[..], &l2[..]);
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above)
                unsafe { least_squared_distances_avx2(&node_x, &node_y, &mut best, segs) }
            } else {
                least_squared_distances(&node_x, &node_y, &mut best, segs)
            }
            #[cfg(not(target_arch = "x86_64"))]
            least_squared_distances(&node_x, &node_y, &mut best, segs);
            let w = j1 - bj;
            for (k, d) in best.iter().enumerate() {
                out[(bi + k / w) * ny + bj + k % w] = d.sqrt();
            }
        }
    }
    // even-odd inside test by scanlines along y for each grid column x: the crossings of the
    // column's line with the segments, sorted; a node is inside past an odd number of them.
    // A segment crosses the lines of the columns from its smaller x (included) to its larger
    // (excluded), found by bisection (the columns increase), so each column gathers its own
    // crossings without going through every segment
    let finite = segs.iter().all(|(a, b)| a[0].is_finite() && b[0].is_finite());
    let mut start = vec![0usize; nx + 1];
    let spans: Vec<(usize, usize)> = segs
        .iter()
        .map(|(a, b)| {
            if !finite {
                return (0, nx); // (every column tests the segment, as written below)
            }
            let (lo, hi) = if a[0] <= b[0] { (a[0], b[0]) } else { (b[0], a[0]) };
            (xs.partition_point(|&x| x < lo), xs.partition_point(|&x| x < hi))
        })
        .collect();
    for &(i0, i1) in &spans {
        for i in i0..i1 {
            start[i + 1] += 1;
        }
    }
    for i in 0..nx {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut crossings = vec![0.0f64; start[nx]];
    for (&(a, b), &(i0, i1)) in segs.iter().zip(&spans) {
        for i in i0..i1 {
            let x = xs[i];
            if (a[0] <= x) != (b[0] <= x) {
                crossings[fill[i]] = a[1] + (x - a[0]) * (b[1] - a[1]) / (b[0] - a[0]);
                fill[i] += 1;
            }
        }
    }
    for i in 0..nx {
        let ys_cross = &mut crossings[start[i]..fill[i]];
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

/// Segments side by side: their first ends' x and y, their vectors' x and y, their squared
/// lengths.
type Segments<'a> = (&'a [f64], &'a [f64], &'a [f64], &'a [f64], &'a [f64]);

/// Into `best[n]`, the least of itself and the squared distances from node `(x[n], y[n])` to
/// the segments `a + t e` (`t` in [0, 1], `l2 = |e|²`): `point_segment_distance_squared`,
/// operation for operation, segment by segment across the nodes (a loop the compiler runs
/// on several nodes at once; the least of the same values in any order is the same value).
#[inline(always)]
fn least_squared_distances(x: &[f64], y: &[f64], best: &mut [f64], (ax, ay, ex, ey, l2): Segments) {
    let m = best.len();
    let (x, y) = (&x[..m], &y[..m]);
    for c in 0..ax.len() {
        let (a0, a1, e0, e1, l) = (ax[c], ay[c], ex[c], ey[c], l2[c]);
        let degenerate = l.is_nan() || l <= 0.0; // (where the reference takes t = 0)
        for n in 0..m {
            let (px, py) = (x[n] - a0, y[n] - a1);
            let t = if degenerate { 0.0 } else { ((px * e0 + py * e1) / l).clamp(0.0, 1.0) };
            let (qx, qy) = (a0 + t * e0, a1 + t * e1);
            let (dx, dy) = (x[n] - qx, y[n] - qy);
            let d = dx * dx + dy * dy;
            best[n] = if d < best[n] { d } else { best[n] };
        }
    }
}

/// [`least_squared_distances`] compiled for AVX2 (four nodes at once; the same IEEE
/// operations, so the same values: no fused multiply-add is enabled).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn least_squared_distances_avx2(x: &[f64], y: &[f64], best: &mut [f64], segs: Segments) {
    least_squared_distances(x, y, best, segs)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The least distance from (x, y) to every segment of the contours, and how many of their
    /// segments cross the column's line below y (the even-odd count).
    fn brute_force(contours: &[&[Pt]], x: f64, y: f64) -> (f64, usize) {
        let segs: Vec<(Pt, Pt)> = contours.iter().flat_map(|c| (0..c.len()).map(move |k| (c[k], c[(k + 1) % c.len()]))).collect();
        let want = segs.iter().map(|&(a, b)| point_segment_distance_squared([x, y], a, b)).fold(f64::INFINITY, f64::min).sqrt();
        let crossings = segs.iter().filter(|&&(a, b)| (a[0] <= x) != (b[0] <= x) && a[1] + (x - a[0]) * (b[1] - a[1]) / (b[0] - a[0]) < y).count();
        (want, crossings)
    }

    #[test]
    fn columns_through_vertices_and_vertical_edges_take_the_brute_force_sign() {
        // grid columns exactly at the vertices' x (a segment crosses the columns from its
        // smaller x, included, to its larger, excluded) and vertical edges along columns
        let poly: Vec<Pt> = vec![[0.0, 0.0], [2.0, -1.0], [4.0, 0.0], [4.0, 3.0], [2.0, 1.0], [1.0, 3.0], [0.0, 3.0]];
        let hole: Vec<Pt> = vec![[2.5, 0.0], [3.5, 0.5], [3.0, 1.5], [2.5, 1.5]];
        let xs: Vec<f64> = vec![-1.0, 0.0, 0.5, 1.0, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0];
        let ys: Vec<f64> = (0..25).map(|j| -1.5 + 0.2 * j as f64).collect();
        let contours: Vec<&[Pt]> = vec![&poly, &hole];
        let got = signed_distance_grid(&contours, &xs, &ys);
        for (i, &x) in xs.iter().enumerate() {
            for (j, &y) in ys.iter().enumerate() {
                let (want, crossings) = brute_force(&contours, x, y);
                let g = got[i * ys.len() + j];
                assert_eq!(g, if crossings % 2 == 1 { want } else { -want }, "node ({x}, {y})");
            }
        }
    }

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
        for (i, &x) in xs.iter().enumerate() {
            for (j, &y) in ys.iter().enumerate() {
                let (want, crossings) = brute_force(&contours, x, y);
                let g = got[i * ys.len() + j];
                assert_eq!(g.abs(), want, "node ({x}, {y})");
                assert_eq!(g > 0.0, crossings % 2 == 1, "node ({x}, {y})");
            }
        }
        // random jagged polygons on uneven grids (blocks cut at the grid's edges): every
        // distance is still the least over every segment, bit for bit
        let mut g = crate::testing::XorShift(0x2545_f491_4f6c_dd1d);
        let mut rnd = || g.unit();
        for _ in 0..12 {
            let n = 3 + (rnd() * 90.0) as usize;
            let (cx, cy, r) = (rnd() * 10.0 - 5.0, rnd() * 10.0 - 5.0, 0.5 + rnd() * 6.0);
            let poly: Vec<Pt> = (0..n)
                .map(|k| {
                    let t = k as f64 / n as f64 * std::f64::consts::TAU;
                    let rr = r * (0.3 + 0.7 * rnd());
                    [cx + rr * t.cos(), cy + rr * t.sin()]
                })
                .collect();
            let mut xs: Vec<f64> = (0..(5 + (rnd() * 40.0) as usize)).map(|_| rnd() * 24.0 - 12.0).collect();
            let mut ys: Vec<f64> = (0..(5 + (rnd() * 40.0) as usize)).map(|_| rnd() * 24.0 - 12.0).collect();
            xs.sort_by(f64::total_cmp);
            ys.sort_by(f64::total_cmp);
            let got = signed_distance_grid(&[&poly], &xs, &ys);
            for (i, &x) in xs.iter().enumerate() {
                for (j, &y) in ys.iter().enumerate() {
                    let want = (0..n).map(|k| point_segment_distance_squared([x, y], poly[k], poly[(k + 1) % n])).fold(f64::INFINITY, f64::min).sqrt();
                    assert_eq!(got[i * ys.len() + j].abs(), want, "node ({x}, {y}) of a {n}-gon");
                }
            }
        }
        // no segment: outside everywhere
        assert!(signed_distance_grid(&[], &xs, &ys).iter().all(|&d| d == f64::NEG_INFINITY));
    }
}
