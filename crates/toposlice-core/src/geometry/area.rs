//! Areas of regions: centroids, boundary distances, the area of the intersection of two
//! regions.

use super::*;

/// Centroid of a polygon's region (area-weighted).
pub fn centroid(pts: &[Pt]) -> Pt {
    let n = pts.len();
    let (ox, oy) = (pts[0][0], pts[0][1]);
    let (mut a, mut cx, mut cy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (x0, y0) = (pts[i][0] - ox, pts[i][1] - oy);
        let (x1, y1) = (pts[(i + 1) % n][0] - ox, pts[(i + 1) % n][1] - oy);
        let w = x0 * y1 - x1 * y0;
        a += w;
        cx += (x0 + x1) * w;
        cy += (y0 + y1) * w;
    }
    if a.abs() < f64::MIN_POSITIVE {
        let m = pts.iter().fold([0.0, 0.0], |s, p| [s[0] + p[0], s[1] + p[1]]);
        return [m[0] / n as f64, m[1] / n as f64];
    }
    [ox + cx / (3.0 * a), oy + cy / (3.0 * a)]
}

/// Smallest distance between the boundaries of two polygons (0 when they meet).
///
/// The least vertex-to-edge distance, both ways. Pairs of [`Chunks`] (runs of consecutive
/// edges) are visited nearest box first and the visit stops once a pair's boxes are farther
/// apart than the best distance found (plus a margin far above rounding), so the result is
/// that of every vertex against every edge.
pub fn boundary_distance(p: &[Pt], q: &[Pt]) -> f64 {
    if p.is_empty() || q.is_empty() {
        return f64::INFINITY;
    }
    let (cp, cq) = (Chunks::of(p), Chunks::of(q));
    let margin = rounding_margin(&[&cp, &cq]);
    let mut pairs: Vec<(f64, usize, usize)> = Vec::with_capacity(cp.boxes.len() * cq.boxes.len());
    for (i, a) in cp.boxes.iter().enumerate() {
        for (j, b) in cq.boxes.iter().enumerate() {
            pairs.push((box_distance(a, b), i, j));
        }
    }
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
    // (squared distances: the square root, monotone, is taken where a distance is compared)
    let mut best = f64::INFINITY;
    // chunk i's vertices (the first ends of its edges) against chunk j's edges
    let visit = |best: &mut f64, a: &[Pt], ca: &Chunks, i: usize, b: &[Pt], cb: &Chunks, j: usize| {
        let m = b.len();
        for &v in &a[ca.edges(i)] {
            for e in cb.edges(j) {
                let d = point_segment_distance_squared(v, b[e], b[(e + 1) % m]);
                if d < *best {
                    *best = d;
                }
            }
        }
    };
    for &(lb, i, j) in &pairs {
        if lb > best.sqrt() + margin {
            break;
        }
        visit(&mut best, p, &cp, i, q, &cq, j);
        visit(&mut best, q, &cq, j, p, &cp, i);
    }
    best.sqrt()
}

/// Runs of [`CHUNK`] consecutive edges of a closed polygon with their bounding boxes: the
/// pruning of the pairwise edge tests (a contour's consecutive edges lie close together).
pub(crate) struct Chunks {
    n: usize,
    pub(crate) boxes: Vec<BBox>,
}

/// Edges per [`Chunks`] run.
const CHUNK: usize = 16;

impl Chunks {
    pub(crate) fn of(poly: &[Pt]) -> Self {
        let n = poly.len();
        let boxes = (0..n)
            .step_by(CHUNK)
            .map(|s| {
                let e = (s + CHUNK).min(n);
                let mut b = BBox::of(&poly[s..e]);
                let far = poly[e % n];
                for k in 0..2 {
                    b.min[k] = b.min[k].min(far[k]);
                    b.max[k] = b.max[k].max(far[k]);
                }
                b
            })
            .collect();
        Chunks { n, boxes }
    }
    /// The edges of chunk `c` (edge `e` joins vertices `e` and `e + 1 mod n`).
    pub(crate) fn edges(&self, c: usize) -> std::ops::Range<usize> {
        c * CHUNK..((c + 1) * CHUNK).min(self.n)
    }
}

/// A margin far above the rounding of distances among these chunks' coordinates (a pruning
/// test that keeps whatever lies within it never drops a pair the exact test would keep).
fn rounding_margin(chunks: &[&Chunks]) -> f64 {
    let mut m: f64 = 1.0;
    for c in chunks {
        for b in &c.boxes {
            m = m.max(b.min[0].abs()).max(b.min[1].abs()).max(b.max[0].abs()).max(b.max[1].abs());
        }
    }
    1e-9 * m
}

/// Distance between two boxes (0 when they overlap).
pub fn box_distance(a: &BBox, b: &BBox) -> f64 {
    let dx = (a.min[0] - b.max[0]).max(b.min[0] - a.max[0]).max(0.0);
    let dy = (a.min[1] - b.max[1]).max(b.min[1] - a.max[1]).max(0.0);
    (dx * dx + dy * dy).sqrt()
}

/// Whether box `b` comes within `slack` of the box `lo .. hi`.
fn near(b: &BBox, lo: Pt, hi: Pt, slack: f64) -> bool {
    b.min[0] <= hi[0] + slack && lo[0] <= b.max[0] + slack && b.min[1] <= hi[1] + slack && lo[1] <= b.max[1] + slack
}

/// The edges of a closed polygon by horizontal slabs: slab `k` lists (in edge order) every
/// edge whose height range, widened by `slack`, meets the slab's. A point's slab then holds
/// every edge within `slack` of it in y, so every edge it could lie on within the tolerance
/// and every edge that spans its height (the crossing rule's).
pub(crate) struct Slabs {
    y0: f64,
    y1: f64,
    h: f64,
    slack: f64,
    start: Vec<u32>,
    edges: Vec<u32>,
}

impl Slabs {
    pub(crate) fn of(poly: &[Pt], slack: f64) -> Self {
        let n = poly.len();
        let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in poly {
            y0 = y0.min(p[1]);
            y1 = y1.max(p[1]);
        }
        let count = (n / 2).clamp(1, 4096);
        let h = if y1 > y0 { (y1 - y0) / count as f64 } else { 1.0 };
        let mut s = Slabs { y0, y1, h, slack, start: vec![0; count + 1], edges: Vec::new() };
        if n == 0 || !(y0.is_finite() && y1.is_finite() && h > 0.0) {
            s.start = vec![0, 0];
            return s;
        }
        let span = |s: &Slabs, i: usize| {
            let (a, b) = (poly[i][1], poly[(i + 1) % n][1]);
            (s.slab(a.min(b) - slack), s.slab(a.max(b) + slack))
        };
        for i in 0..n {
            let (k0, k1) = span(&s, i);
            for k in k0..=k1 {
                s.start[k + 1] += 1;
            }
        }
        for k in 0..count {
            s.start[k + 1] += s.start[k];
        }
        let mut next = s.start.clone();
        s.edges = vec![0; s.start[count] as usize];
        for i in 0..n {
            let (k0, k1) = span(&s, i);
            for k in k0..=k1 {
                s.edges[next[k] as usize] = i as u32;
                next[k] += 1;
            }
        }
        s
    }
    /// The slab of height `y` (clamped to the first and the last).
    fn slab(&self, y: f64) -> usize {
        let last = self.start.len() - 2;
        let k = (y - self.y0) / self.h; // (truncation is the floor where it is kept)
        if k.is_nan() || k < 0.0 { 0 } else if k >= last as f64 { last } else { k as usize }
    }
    /// The slabs `k0..=k1` that every edge within `slack` of the heights `lo..=hi` is listed
    /// in (some slab of them), None when none is.
    fn range(&self, lo: f64, hi: f64) -> Option<(usize, usize)> {
        if self.edges.is_empty() || !(hi >= self.y0 - self.slack && lo <= self.y1 + self.slack) {
            return None;
        }
        Some((self.slab(lo), self.slab(hi)))
    }
    fn slab_edges(&self, k: usize) -> &[u32] {
        &self.edges[self.start[k] as usize..self.start[k + 1] as usize]
    }
    /// The slack the slabs were built with.
    pub(crate) fn slack(&self) -> f64 {
        self.slack
    }
    /// Every edge within `slack` of height `y` (and others), in edge order.
    pub(crate) fn near(&self, y: f64) -> &[u32] {
        if self.edges.is_empty() || !(y >= self.y0 - self.slack && y <= self.y1 + self.slack) {
            return &[];
        }
        let k = self.slab(y);
        &self.edges[self.start[k] as usize..self.start[k + 1] as usize]
    }
}

/// [`locate`] with `poly`'s [`Slabs`] (built with `slack` at least the tolerance plus a margin
/// far above rounding): the same answer, testing only the edges of `p`'s slab.
fn locate_in(p: Pt, poly: &[Pt], slabs: &Slabs, tol: Tolerance) -> Location {
    let n = poly.len();
    let near = slabs.near(p[1]);
    let slack = slabs.slack;
    for &i in near {
        let (a, b) = (poly[i as usize], poly[(i as usize + 1) % n]);
        if a[0].min(b[0]) - slack > p[0] || a[0].max(b[0]) + slack < p[0] {
            continue;
        }
        if point_segment_distance(p, a, b).0 <= tol.dist {
            return Location::Boundary;
        }
    }
    let mut inside = false;
    for &i in near {
        inside ^= ray_crosses(p, poly[i as usize], poly[(i as usize + 1) % n]);
    }
    if inside {
        Location::Inside
    } else {
        Location::Outside
    }
}

/// Area of the intersection of the regions of two simple polygons (either orientation).
///
/// The boundary of `P ∩ Q` is made of the pieces of `∂P` inside `Q` and of `∂Q` inside `P`;
/// the area is the shoelace sum over those pieces, with both polygons taken counter-clockwise.
/// Edges that coincide count once (and only where both run the same way).
pub fn intersection_area(p: &[Pt], q: &[Pt], tol: Tolerance) -> f64 {
    let (bp, bq) = (BBox::of(p), BBox::of(q));
    if bp.max[0] < bq.min[0] || bq.max[0] < bp.min[0] || bp.max[1] < bq.min[1] || bq.max[1] < bp.min[1] {
        return 0.0;
    }
    let ccw = |v: &[Pt]| -> Vec<Pt> {
        if signed_area(v) < 0.0 { v.iter().rev().copied().collect() } else { v.to_vec() }
    };
    let (p, q) = (ccw(p), ccw(q));
    let origin = [bp.min[0].min(bq.min[0]), bp.min[1].min(bq.min[1])];
    let shift = |v: &[Pt]| -> Vec<Pt> { v.iter().map(|a| [a[0] - origin[0], a[1] - origin[1]]).collect() };
    let (p, q) = (shift(&p), shift(&q));
    let area = clipped_sum(&p, &q, tol, true) + clipped_sum(&q, &p, tol, false);
    area.max(0.0)
}

/// Σ over the pieces of `a`'s edges inside `b` of ½ (x0 y1 − x1 y0).
///
/// Each of `a`'s edges is tested against the edges of `b`'s [`Chunks`] that come near it
/// (within the tolerance and a margin above rounding), which are all those the tests below
/// could keep.
fn clipped_sum(a: &[Pt], b: &[Pt], tol: Tolerance, keep_shared: bool) -> f64 {
    let (na, nb) = (a.len(), b.len());
    let bb = BBox::of(b);
    // (the margin of `rounding_margin` over b's points: its chunks' boxes hold exactly them)
    let slack = tol.dist + 1e-9 * b.iter().fold(1.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()));
    let slabs = Slabs::of(b, slack);
    let mut seen = vec![0usize; nb];
    let mut sum = 0.0;
    let mut ts: Vec<f64> = Vec::new();
    for i in 0..na {
        let (p0, p1) = (a[i], a[(i + 1) % na]);
        let d = sub(p1, p0);
        let len = norm(d);
        if len == 0.0 {
            continue;
        }
        ts.clear();
        ts.push(0.0);
        ts.push(1.0);
        let outside = p0[0].max(p1[0]) < bb.min[0] - tol.dist || p0[0].min(p1[0]) > bb.max[0] + tol.dist
            || p0[1].max(p1[1]) < bb.min[1] - tol.dist || p0[1].min(p1[1]) > bb.max[1] + tol.dist;
        if outside {
            continue; // an edge outside b's box lies outside b
        }
        let (lo, hi) = ([p0[0].min(p1[0]), p0[1].min(p1[1])], [p0[0].max(p1[0]), p0[1].max(p1[1])]);
        // b's edges that come near this one: a vertex within tol of it, or an edge that meets
        // it, has its box within `slack` of this edge's (each edge once: `seen`)
        let (k0, k1) = slabs.range(lo[1] - slack, hi[1] + slack).unwrap_or((1, 0));
        for k in k0..=k1 {
            for &e in slabs.slab_edges(k) {
                let e = e as usize;
                if seen[e] == i + 1 {
                    continue;
                }
                seen[e] = i + 1;
                let (c, dd) = (b[e], b[(e + 1) % nb]);
                if !near(&BBox { min: [c[0].min(dd[0]), c[1].min(dd[1])], max: [c[0].max(dd[0]), c[1].max(dd[1])] }, lo, hi, slack) {
                    continue;
                }
                // parameters along p0->p1 of b's vertices that lie on it, and of proper crossings
                for v in [c, dd] {
                    let (dist, t) = point_segment_distance(v, p0, p1);
                    if dist <= tol.dist && t > 0.0 && t < 1.0 {
                        ts.push(t);
                    }
                }
                if let Some(Meet::Cross(x)) = segments_meet(p0, p1, c, dd, tol) {
                    let t = dot(sub(x, p0), d) / (len * len);
                    if t > 0.0 && t < 1.0 {
                        ts.push(t);
                    }
                }
            }
        }
        ts.sort_by(|x, y| x.partial_cmp(y).unwrap_or(std::cmp::Ordering::Equal));
        for w in ts.windows(2) {
            let (t0, t1) = (w[0], w[1]);
            if (t1 - t0) * len <= tol.dist {
                continue;
            }
            let tm = 0.5 * (t0 + t1);
            let mid = [p0[0] + tm * d[0], p0[1] + tm * d[1]];
            let inside = match locate_in(mid, b, &slabs, tol) {
                Location::Inside => true,
                Location::Outside => false,
                Location::Boundary => keep_shared && shared_same_direction(mid, d, b, &slabs, tol),
            };
            if inside {
                let (x0, y0) = (p0[0] + t0 * d[0], p0[1] + t0 * d[1]);
                let (x1, y1) = (p0[0] + t1 * d[0], p0[1] + t1 * d[1]);
                sum += 0.5 * (x0 * y1 - x1 * y0);
            }
        }
    }
    sum
}

/// Whether the first edge of `b` (in order) within `tol` of `mid` runs the way `d` does.
fn shared_same_direction(mid: Pt, d: Pt, b: &[Pt], slabs: &Slabs, tol: Tolerance) -> bool {
    let n = b.len();
    for &e in slabs.near(mid[1]) {
        let (c, dd) = (b[e as usize], b[(e as usize + 1) % n]);
        if c[0].min(dd[0]) - slabs.slack > mid[0] || c[0].max(dd[0]) + slabs.slack < mid[0] {
            continue;
        }
        if point_segment_distance(mid, c, dd).0 <= tol.dist {
            return dot(sub(dd, c), d) > 0.0;
        }
    }
    false
}
