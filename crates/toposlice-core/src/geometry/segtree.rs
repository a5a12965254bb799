//! A bounding-volume tree of segments for exact nearest-segment queries (the signed distance
//! grid's, the nearest point of a polygon).

use super::*;

/// A box or a segment within this relative margin of the best squared distance is still
/// searched: far above rounding, so that no segment at the least distance is passed over.
pub(crate) const ROUNDING_MARGIN: f64 = 1e-9;

/// `f64::max` by a comparison (without its NaN handling, in the searches' inner loops): the
/// same value unless `b` alone is NaN, which cannot happen here (a point that is not finite
/// makes both of a box's gaps NaN, and both then give 0, as `f64::max` does).
#[inline(always)]
fn larger(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// Leaves of a [`SegmentTree`] hold at most this many segments.
const LEAF_SEGMENTS: usize = 4;

/// A bounding-volume tree of segments (boxes split at the median of the longer side) for
/// exact nearest-segment queries.
pub(crate) struct SegmentTree<'a> {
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
    pub(crate) fn new(segs: &'a [(Pt, Pt)]) -> Self {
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
        let dx = larger(larger(self.lo[node][0] - p[0], p[0] - self.hi[node][0]), 0.0);
        let dy = larger(larger(self.lo[node][1] - p[1], p[1] - self.hi[node][1]), 0.0);
        dx * dx + dy * dy
    }

    /// The least squared distance from `p` to a segment, and that segment (the first of
    /// those at it, in the order searched), starting from segment `guess`. A box is passed
    /// over only where it lies farther than the best distance found (with a relative margin
    /// far above rounding), so the minimum is over every segment.
    pub(crate) fn nearest(&self, p: Pt, guess: usize, stack: &mut Vec<u32>) -> (f64, usize) {
        let (a, b) = self.segs[guess];
        let (mut best, mut arg) = (point_segment_distance_squared(p, a, b), guess);
        self.search(p, best * (1.0 + ROUNDING_MARGIN), stack, |k, d| {
            if d < best {
                best = d;
                arg = k;
            }
            best * (1.0 + ROUNDING_MARGIN)
        });
        (best, arg)
    }

    /// Calls `f(k, d)` for every segment `k` whose squared distance `d` to `p` is at most
    /// `bound`.
    pub(crate) fn within(&self, p: Pt, bound: f64, stack: &mut Vec<u32>, mut f: impl FnMut(usize, f64)) {
        self.search(p, bound, stack, |k, d| {
            f(k, d);
            bound
        });
    }

    /// Calls `f(k)` for every segment `k` of the leaves whose boxes lie within `bound`
    /// (squared) of the box `lo .. hi` (every segment within that distance of it, and some
    /// others).
    pub(crate) fn near_box(&self, lo: Pt, hi: Pt, bound: f64, stack: &mut Vec<u32>, mut f: impl FnMut(usize)) {
        let gap = |node: usize| {
            let dx = larger(larger(self.lo[node][0] - hi[0], lo[0] - self.hi[node][0]), 0.0);
            let dy = larger(larger(self.lo[node][1] - hi[1], lo[1] - self.hi[node][1]), 0.0);
            dx * dx + dy * dy
        };
        stack.clear();
        stack.push(0);
        while let Some(node) = stack.pop() {
            let node = node as usize;
            if gap(node) > bound {
                continue;
            }
            let (s, n) = self.leaf[node];
            if n > 0 {
                for &k in &self.order[s as usize..(s + n) as usize] {
                    f(k as usize);
                }
                continue;
            }
            let l = self.left[node];
            stack.push(l + 1);
            stack.push(l);
        }
    }

    /// Visits every segment within `bound` (squared) of `p`, nearer boxes first; `visit(k, d)`
    /// returns the bound from then on (it may shrink it).
    fn search(&self, p: Pt, mut bound: f64, stack: &mut Vec<u32>, mut visit: impl FnMut(usize, f64) -> f64) {
        stack.clear();
        stack.push(0);
        while let Some(node) = stack.pop() {
            let node = node as usize;
            if self.box_distance_squared(node, p) > bound {
                continue;
            }
            let (s, n) = self.leaf[node];
            if n > 0 {
                for &k in &self.order[s as usize..(s + n) as usize] {
                    let (a, b) = self.segs[k as usize];
                    let d = point_segment_distance_squared(p, a, b);
                    if d <= bound {
                        bound = visit(k as usize, d);
                    }
                }
                continue;
            }
            // the nearer child is searched first (pushed last)
            let l = self.left[node] as usize;
            let (dl, dr) = (self.box_distance_squared(l, p), self.box_distance_squared(l + 1, p));
            let (first, second) = if dl <= dr { (l, l + 1) } else { (l + 1, l) };
            stack.push(second as u32);
            stack.push(first as u32);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The scan `nearest_on_polygon` was written as: the first edge at the least distance.
    fn scan(p: Pt, poly: &[Pt]) -> (Pt, f64) {
        let n = poly.len();
        let mut best = (f64::INFINITY, [f64::NAN, f64::NAN]);
        for k in 0..n {
            let (a, b) = (poly[k], poly[(k + 1) % n]);
            let (d, t) = point_segment_distance(p, a, b);
            if d < best.0 {
                best = (d, [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        (best.1, best.0)
    }

    #[test]
    fn the_tree_finds_the_scans_nearest_point_ties_included() {
        // a square of 64 edges (points equidistant from two or four edges: the centre, the
        // diagonals) and a wavy ring; points inside, outside, on vertices and edges
        let mut square: Vec<Pt> = Vec::new();
        for side in 0..4 {
            for k in 0..16 {
                let s = k as f64 / 16.0 * 2.0 - 1.0;
                square.push(match side { 0 => [s, -1.0], 1 => [1.0, s], 2 => [-s, 1.0], _ => [-1.0, -s] });
            }
        }
        let ring: Vec<Pt> = (0..97)
            .map(|k| {
                let t = k as f64 / 97.0 * std::f64::consts::TAU;
                let r = 3.0 + 0.4 * (5.0 * t).sin();
                [r * t.cos(), r * t.sin()]
            })
            .collect();
        let mut pts: Vec<Pt> = vec![[0.0, 0.0], [0.5, 0.5], [-0.5, 0.5], [1.0, 1.0], [2.0, 2.0], [0.0, -1.0], [0.125, -1.0]];
        pts.extend((0..200).map(|k| [-4.0 + 0.04 * k as f64, -3.3 + 0.033 * k as f64]));
        pts.extend((0..50).map(|k| [0.02 * k as f64 - 0.5, 0.02 * k as f64 - 0.5]));
        // a point that is not finite has no nearest point, as in the scan, with few points or many
        for k in [1usize, 40] {
            let mut bad = pts[..k].to_vec();
            bad[0] = [f64::NAN, 0.0];
            for poly in [&square, &ring] {
                let g = nearest_on_polygon(&bad, poly)[0];
                assert!(g.0[0].is_nan() && g.0[1].is_nan() && g.1 == f64::INFINITY);
                assert_eq!(scan(bad[0], poly).1, f64::INFINITY);
            }
        }
        for poly in [&square, &ring] {
            let got = nearest_on_polygon(&pts, poly);
            for (p, g) in pts.iter().zip(&got) {
                let want = scan(*p, poly);
                assert_eq!(g.1, want.1, "point {p:?}");
                assert_eq!(g.0, want.0, "point {p:?}");
            }
        }
    }
}
