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

/// Leaves of a [`SegmentTree`] hold at most this many segments.
const LEAF_SEGMENTS: usize = 4;

/// A bounding-volume tree of segments (boxes split at the median of the longer side) for
/// exact nearest-segment queries.
struct SegmentTree<'a> {
    segs: &'a [(Pt, Pt)],
    /// the segments in leaf order
    order: Vec<u32>,
    /// per node: its box, and its children (`left`, `left + 1`) or, for a leaf, its range
    /// of `order` (`leaf`: start, count)
    lo: Vec<Pt>,
    hi: Vec<Pt>,
    left: Vec<u32>,
    leaf: Vec<(u32, u32)>,
}

impl<'a> SegmentTree<'a> {
    fn new(segs: &'a [(Pt, Pt)]) -> Self {
        let mut t = SegmentTree { segs, order: (0..segs.len() as u32).collect(), lo: Vec::new(), hi: Vec::new(), left: Vec::new(),
                                  leaf: Vec::new() };
        t.push_node();
        let mut todo = vec![(0usize, 0usize, segs.len())];
        while let Some((node, s, e)) = todo.pop() {
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for &k in &t.order[s..e] {
                let (a, b) = segs[k as usize];
                for d in 0..2 {
                    lo[d] = lo[d].min(a[d].min(b[d]));
                    hi[d] = hi[d].max(a[d].max(b[d]));
                }
            }
            t.lo[node] = lo;
            t.hi[node] = hi;
            if e - s <= LEAF_SEGMENTS {
                t.leaf[node] = (s as u32, (e - s) as u32);
                continue;
            }
            let d = if hi[0] - lo[0] >= hi[1] - lo[1] { 0 } else { 1 };
            let mid = (s + e) / 2;
            let centre = |k: &u32| {
                let (a, b) = segs[*k as usize];
                a[d] + b[d]
            };
            t.order[s..e].select_nth_unstable_by(mid - s, |x, y| centre(x).total_cmp(&centre(y)));
            let l = t.push_node();
            t.push_node();
            t.left[node] = l as u32;
            todo.push((l, s, mid));
            todo.push((l + 1, mid, e));
        }
        t
    }

    fn push_node(&mut self) -> usize {
        self.lo.push([0.0; 2]);
        self.hi.push([0.0; 2]);
        self.left.push(0);
        self.leaf.push((0, 0));
        self.lo.len() - 1
    }

    /// The squared distance from `p` to its box (0 inside).
    #[inline]
    fn box_distance_squared(&self, node: usize, p: Pt) -> f64 {
        let dx = (self.lo[node][0] - p[0]).max(p[0] - self.hi[node][0]).max(0.0);
        let dy = (self.lo[node][1] - p[1]).max(p[1] - self.hi[node][1]).max(0.0);
        dx * dx + dy * dy
    }

    /// The least squared distance from `p` to a segment, and that segment (the first of
    /// those at it, in the order searched), starting from segment `guess`. A box is passed
    /// over only where it lies farther than the best distance found (with a relative margin
    /// far above rounding), so the minimum is over every segment.
    fn nearest(&self, p: Pt, guess: usize, stack: &mut Vec<u32>) -> (f64, usize) {
        let (a, b) = self.segs[guess];
        let (mut best, mut arg) = (point_segment_distance_squared(p, a, b), guess);
        stack.clear();
        stack.push(0);
        while let Some(node) = stack.pop() {
            let node = node as usize;
            if self.box_distance_squared(node, p) > best * (1.0 + 1e-9) {
                continue;
            }
            let (s, n) = self.leaf[node];
            if n > 0 {
                for &k in &self.order[s as usize..(s + n) as usize] {
                    let (a, b) = self.segs[k as usize];
                    let d = point_segment_distance_squared(p, a, b);
                    if d < best {
                        best = d;
                        arg = k as usize;
                    }
                }
                continue;
            }
            // the nearer child is searched first (pushed last)
            let l = self.left[node] as usize;
            let (dl, dr) = (self.box_distance_squared(l, p), self.box_distance_squared(l + 1, p));
            if dl <= dr {
                stack.push((l + 1) as u32);
                stack.push(l as u32);
            } else {
                stack.push(l as u32);
                stack.push((l + 1) as u32);
            }
        }
        (best, arg)
    }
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
