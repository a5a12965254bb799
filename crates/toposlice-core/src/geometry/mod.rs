//! Planar geometry of one slice: areas, point location, segment intersection with a uniform
//! grid index, containment trees and keyhole splitting; areas and overlaps of regions
//! ([`area`]); signed distances on a grid ([`sdf`]).
//!
//! **Tolerances live here and only here.** Every predicate takes a [`Tolerance`], built from
//! the extent of the slice: a distance below `tol.dist` counts as zero (two points closer than
//! that are the same point; a point closer than that to an edge lies on it).

/// A point of a slice.
pub type Pt = [f64; 2];

/// Relative tolerance: `dist = REL_TOL * extent` of the slice (1 nm for a 1 m slice).
pub const REL_TOL: f64 = 1e-9;
/// Smallest absolute distance tolerance (coordinates near the origin).
pub const MIN_TOL: f64 = 1e-12;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    pub dist: f64,
}

impl Tolerance {
    /// The tolerance for contours within `extent` (largest coordinate range or magnitude).
    pub fn for_extent(extent: f64) -> Self {
        Tolerance { dist: (REL_TOL * extent.abs()).max(MIN_TOL) }
    }
    /// The tolerance for a set of contours.
    pub fn for_contours(contours: &[&[Pt]]) -> Self {
        let mut m: f64 = 0.0;
        for c in contours {
            for p in c.iter() {
                m = m.max(p[0].abs()).max(p[1].abs());
            }
        }
        Self::for_extent(m.max(1.0))
    }
}

/// Signed area (shoelace): positive for counter-clockwise.
pub fn signed_area(pts: &[Pt]) -> f64 {
    let n = pts.len();
    if n < 3 {
        return 0.0;
    }
    let (ox, oy) = (pts[0][0], pts[0][1]); // shift for accuracy
    let mut a = 0.0;
    for i in 0..n {
        let p = pts[i];
        let q = pts[(i + 1) % n];
        a += (p[0] - ox) * (q[1] - oy) - (q[0] - ox) * (p[1] - oy);
    }
    0.5 * a
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BBox {
    pub min: Pt,
    pub max: Pt,
}

impl BBox {
    pub fn of(pts: &[Pt]) -> Self {
        let mut b = BBox { min: [f64::INFINITY; 2], max: [f64::NEG_INFINITY; 2] };
        for p in pts {
            for k in 0..2 {
                b.min[k] = b.min[k].min(p[k]);
                b.max[k] = b.max[k].max(p[k]);
            }
        }
        b
    }
    pub fn contains(&self, o: &BBox, tol: f64) -> bool {
        (0..2).all(|k| self.min[k] <= o.min[k] + tol && self.max[k] >= o.max[k] - tol)
    }
}

fn sub(a: Pt, b: Pt) -> Pt {
    [a[0] - b[0], a[1] - b[1]]
}
fn cross(a: Pt, b: Pt) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}
fn dot(a: Pt, b: Pt) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}
fn norm(a: Pt) -> f64 {
    dot(a, a).sqrt()
}

/// The square of [`point_segment_distance`]'s distance (the same arithmetic, without the root).
pub fn point_segment_distance_squared(p: Pt, a: Pt, b: Pt) -> f64 {
    let ab = sub(b, a);
    let l2 = dot(ab, ab);
    let t = if l2 > 0.0 { (dot(sub(p, a), ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
    let c = [a[0] + t * ab[0], a[1] + t * ab[1]];
    let d = sub(p, c);
    dot(d, d)
}

/// Distance from `p` to segment `ab`, and the parameter of the closest point.
pub fn point_segment_distance(p: Pt, a: Pt, b: Pt) -> (f64, f64) {
    let ab = sub(b, a);
    let l2 = dot(ab, ab);
    let t = if l2 > 0.0 { (dot(sub(p, a), ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
    let c = [a[0] + t * ab[0], a[1] + t * ab[1]];
    (norm(sub(p, c)), t)
}

/// Whether each of `points` lies in the even-odd region of `contours` (inside an outer contour
/// and not in its holes): a point is inside where a ray toward +x crosses an odd number of
/// edges, an edge `ab` counting where it straddles the point's y (`(a.y > y) != (b.y > y)`)
/// and meets that line beyond the point (`x < a.x + (y - a.y) (b.x - a.x) / (b.y - a.y)`).
/// The arithmetic of the numpy broadcast it replaced, operation for operation (kept as the
/// reference in `tests/test_untangle.py`).
pub fn inside_region(points: &[Pt], contours: &[&[Pt]]) -> Vec<bool> {
    let mut odd = vec![false; points.len()];
    for c in contours {
        let n = c.len();
        for k in 0..n {
            let (a, b) = (c[k], c[(k + 1) % n]);
            for (o, p) in odd.iter_mut().zip(points) {
                let (x, y) = (p[0], p[1]);
                if (a[1] > y) != (b[1] > y) && x < a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]) {
                    *o = !*o;
                }
            }
        }
    }
    odd
}

/// The nearest point of the closed polygon `poly` to each of `points`, and its distance.
pub fn nearest_on_polygon(points: &[Pt], poly: &[Pt]) -> Vec<(Pt, f64)> {
    let n = poly.len();
    if n == 0 {
        return vec![([f64::NAN, f64::NAN], f64::INFINITY); points.len()];
    }
    // the nearest point of segment k (the same arithmetic either way); none where no distance
    // is below infinity (a point not finite), as the scan had it
    let point = |p: Pt, k: usize| -> (Pt, f64) {
        if k == usize::MAX {
            return ([f64::NAN, f64::NAN], f64::INFINITY);
        }
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        let (d, t) = point_segment_distance(p, a, b);
        ([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])], d)
    };
    if points.len() < TREE_FROM || n < TREE_FROM {
        return points.iter().map(|&p| point(p, (0..n).fold((f64::INFINITY, usize::MAX), |best, k| {
            let d = point_segment_distance(p, poly[k], poly[(k + 1) % n]).0;
            if d < best.0 { (d, k) } else { best }
        }).1)).collect();
    }
    // many points: a tree of the segments. The answer is the first segment (by index) at the
    // least distance, as the scan above finds it: the least squared distance from the tree,
    // then, of the segments within rounding of it, the first whose distance is the least
    let segs: Vec<(Pt, Pt)> = (0..n).map(|k| (poly[k], poly[(k + 1) % n])).collect();
    let tree = segtree::SegmentTree::new(&segs);
    let (mut guess, mut stack) = (0usize, Vec::new());
    points
        .iter()
        .map(|&p| {
            let (d2, k) = tree.nearest(p, guess, &mut stack);
            guess = k;
            let mut best = (f64::INFINITY, usize::MAX);
            tree.within(p, d2 * (1.0 + segtree::ROUNDING_MARGIN), &mut stack, |k, _| {
                let d = point_segment_distance(p, poly[k], poly[(k + 1) % n]).0;
                if d < best.0 || (d == best.0 && k < best.1) {
                    best = (d, k);
                }
            });
            point(p, best.1)
        })
        .collect()
}

/// Nearest points of at least this many points to a polygon of at least this many edges
/// are found in a tree of its edges.
const TREE_FROM: usize = 16;

/// Where a point lies with respect to a polygon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    Inside,
    Outside,
    Boundary,
}

/// Locates `p` in the polygon `poly` (either orientation): on its boundary when closer than
/// `tol.dist` to an edge, else inside or outside by the crossing rule.
pub fn locate(p: Pt, poly: &[Pt], tol: Tolerance) -> Location {
    let n = poly.len();
    let mut inside = false;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        if point_segment_distance(p, a, b).0 <= tol.dist {
            return Location::Boundary;
        }
        inside ^= ray_crosses(p, a, b);
    }
    if inside {
        Location::Inside
    } else {
        Location::Outside
    }
}

/// Whether the ray from `p` toward +x crosses the edge `a b` (the crossing rule's step: an
/// odd count of crossings puts `p` inside).
#[inline]
pub(crate) fn ray_crosses(p: Pt, a: Pt, b: Pt) -> bool {
    (a[1] > p[1]) != (b[1] > p[1]) && a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]) > p[0]
}

/// How two segments meet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Meet {
    /// They cross at one point interior to both.
    Cross(Pt),
    /// They touch at a point (an endpoint of one on the other, or shared endpoints).
    Touch(Pt),
    /// They overlap along a piece of positive length (collinear).
    Overlap(Pt),
}

/// How segments `ab` and `cd` meet, if they do (within `tol`).
pub fn segments_meet(a: Pt, b: Pt, c: Pt, d: Pt, tol: Tolerance) -> Option<Meet> {
    let e = tol.dist;
    // quick reject by bounding boxes
    for k in 0..2 {
        if a[k].max(b[k]) + e < c[k].min(d[k]) || c[k].max(d[k]) + e < a[k].min(b[k]) {
            return None;
        }
    }
    let (lab, lcd) = (norm(sub(b, a)), norm(sub(d, c)));
    // signed distances of each endpoint to the other segment's line
    let dc = if lab > 0.0 { cross(sub(b, a), sub(c, a)) / lab } else { 0.0 };
    let dd = if lab > 0.0 { cross(sub(b, a), sub(d, a)) / lab } else { 0.0 };
    let da = if lcd > 0.0 { cross(sub(d, c), sub(a, c)) / lcd } else { 0.0 };
    let db = if lcd > 0.0 { cross(sub(d, c), sub(b, c)) / lcd } else { 0.0 };
    let near = |x: f64| x.abs() <= e;
    if near(dc) && near(dd) && near(da) && near(db) {
        // collinear: overlap length along ab
        if lab == 0.0 {
            return if point_segment_distance(a, c, d).0 <= e { Some(Meet::Touch(a)) } else { None };
        }
        let u = [(b[0] - a[0]) / lab, (b[1] - a[1]) / lab];
        let (t0, t1) = (dot(sub(c, a), u), dot(sub(d, a), u));
        let (lo, hi) = (t0.min(t1).max(0.0), t0.max(t1).min(lab));
        if hi - lo > e {
            let t = 0.5 * (lo + hi);
            return Some(Meet::Overlap([a[0] + t * u[0], a[1] + t * u[1]]));
        }
        if hi - lo >= -e {
            let t = 0.5 * (lo + hi);
            return Some(Meet::Touch([a[0] + t * u[0], a[1] + t * u[1]]));
        }
        return None;
    }
    // an endpoint on the other segment: a touch
    for (p, s0, s1) in [(a, c, d), (b, c, d), (c, a, b), (d, a, b)] {
        if point_segment_distance(p, s0, s1).0 <= e {
            return Some(Meet::Touch(p));
        }
    }
    if (dc > e && dd < -e || dc < -e && dd > e) && (da > e && db < -e || da < -e && db > e) {
        let t = da / (da - db);
        return Some(Meet::Cross([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]));
    }
    None
}

/// A uniform grid over segments, to find the pairs that may meet without testing all pairs.
struct SegmentGrid {
    origin: Pt,
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<u32>>,
}

impl SegmentGrid {
    /// `segs[i] = (a, b)`.
    fn new(segs: &[(Pt, Pt)], tol: Tolerance) -> Self {
        let mut bb = BBox { min: [f64::INFINITY; 2], max: [f64::NEG_INFINITY; 2] };
        let mut total = 0.0;
        for &(a, b) in segs {
            for p in [a, b] {
                for k in 0..2 {
                    bb.min[k] = bb.min[k].min(p[k]);
                    bb.max[k] = bb.max[k].max(p[k]);
                }
            }
            total += norm(sub(b, a));
        }
        let n = segs.len().max(1);
        let w = (bb.max[0] - bb.min[0]).max(tol.dist);
        let h = (bb.max[1] - bb.min[1]).max(tol.dist);
        // cells about twice the mean segment length, at most ~4 cells per segment on average
        let mean = (total / n as f64).max(tol.dist);
        let min_cell = ((w * h) / (4.0 * n as f64)).sqrt();
        let cell = (2.0 * mean).max(min_cell).max(tol.dist * 16.0);
        let nx = ((w / cell).ceil() as usize).clamp(1, 4096);
        let ny = ((h / cell).ceil() as usize).clamp(1, 4096);
        let cell = (w / nx as f64).max(h / ny as f64);
        let mut g = SegmentGrid { origin: bb.min, cell, nx, ny, cells: vec![Vec::new(); nx * ny] };
        for (i, &(a, b)) in segs.iter().enumerate() {
            let (x0, y0) = g.index([a[0].min(b[0]) - tol.dist, a[1].min(b[1]) - tol.dist]);
            let (x1, y1) = g.index([a[0].max(b[0]) + tol.dist, a[1].max(b[1]) + tol.dist]);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    g.cells[y * g.nx + x].push(i as u32);
                }
            }
        }
        g
    }

    fn index(&self, p: Pt) -> (usize, usize) {
        let x = ((p[0] - self.origin[0]) / self.cell).floor();
        let y = ((p[1] - self.origin[1]) / self.cell).floor();
        ((x.max(0.0) as usize).min(self.nx - 1), (y.max(0.0) as usize).min(self.ny - 1))
    }

    /// Every unordered pair of segments sharing a cell, once.
    fn candidate_pairs(&self) -> Vec<(u32, u32)> {
        let mut pairs = Vec::new();
        for c in &self.cells {
            for (k, &i) in c.iter().enumerate() {
                for &j in &c[k + 1..] {
                    pairs.push(if i < j { (i, j) } else { (j, i) });
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        pairs
    }
}

/// A defect found in a slice's contours.
#[derive(Debug, Clone, PartialEq)]
pub enum Defect {
    /// Two non-adjacent edges of one contour cross, touch or overlap.
    SelfIntersection { contour: usize, edge_a: usize, edge_b: usize, at: Pt, kind: &'static str },
    /// Edges of two contours cross or overlap.
    Crossing { contour_a: usize, edge_a: usize, contour_b: usize, edge_b: usize, at: Pt, kind: &'static str },
    /// Two contours coincide (every vertex of one on the other's boundary).
    Coincide { contour_a: usize, contour_b: usize },
}

fn meet_kind(m: Meet) -> (&'static str, Pt) {
    match m {
        Meet::Cross(p) => ("cross", p),
        Meet::Touch(p) => ("touch", p),
        Meet::Overlap(p) => ("overlap", p),
    }
}

/// Finds self-intersections and crossings among the contours of one slice. Touching at a point
/// between two different contours is allowed (near-touching contours are common in real data);
/// a contour touching itself is not. Defects are sorted by the contours and edges involved.
pub fn find_defects(contours: &[&[Pt]], tol: Tolerance) -> Vec<Defect> {
    let mut segs = Vec::new();
    let mut owner = Vec::new(); // (contour, edge)
    for (ci, c) in contours.iter().enumerate() {
        let n = c.len();
        for e in 0..n {
            segs.push((c[e], c[(e + 1) % n]));
            owner.push((ci, e));
        }
    }
    let mut out = Vec::new();
    if segs.is_empty() {
        return out;
    }
    let grid = SegmentGrid::new(&segs, tol);
    for (i, j) in grid.candidate_pairs() {
        let (ci, ei) = owner[i as usize];
        let (cj, ej) = owner[j as usize];
        let (a, b) = segs[i as usize];
        let (c, d) = segs[j as usize];
        if ci == cj {
            let n = contours[ci].len();
            let adjacent = ej == (ei + 1) % n || ei == (ej + 1) % n;
            match segments_meet(a, b, c, d, tol) {
                None => {}
                Some(m) if adjacent => {
                    // adjacent edges share a vertex; only a fold back onto itself is a defect
                    if let Meet::Overlap(p) = m {
                        out.push(Defect::SelfIntersection { contour: ci, edge_a: ei.min(ej), edge_b: ei.max(ej), at: p, kind: "overlap" });
                    }
                }
                Some(m) => {
                    let (kind, at) = meet_kind(m);
                    out.push(Defect::SelfIntersection { contour: ci, edge_a: ei.min(ej), edge_b: ei.max(ej), at, kind });
                }
            }
        } else if let Some(m) = segments_meet(a, b, c, d, tol) {
            let (kind, at) = meet_kind(m);
            if kind != "touch" {
                let ((ca, ea), (cb, eb)) = if (ci, ei) < (cj, ej) { ((ci, ei), (cj, ej)) } else { ((cj, ej), (ci, ei)) };
                out.push(Defect::Crossing { contour_a: ca, edge_a: ea, contour_b: cb, edge_b: eb, at, kind });
            }
        }
    }
    out.sort_by(|x, y| defect_key(x).partial_cmp(&defect_key(y)).unwrap_or(std::cmp::Ordering::Equal));
    out
}

fn defect_key(d: &Defect) -> (usize, usize, usize, usize) {
    match *d {
        Defect::SelfIntersection { contour, edge_a, edge_b, .. } => (contour, contour, edge_a, edge_b),
        Defect::Crossing { contour_a, edge_a, contour_b, edge_b, .. } => (contour_a, contour_b, edge_a, edge_b),
        Defect::Coincide { contour_a, contour_b } => (contour_a, contour_b, 0, 0),
    }
}

/// A uniform grid over bounding boxes, for containment queries.
struct BoxGrid {
    origin: Pt,
    cell: [f64; 2],
    n: usize,
    cells: Vec<Vec<u32>>,
}

impl BoxGrid {
    fn new(boxes: &[BBox]) -> Self {
        let mut bb = BBox { min: [f64::INFINITY; 2], max: [f64::NEG_INFINITY; 2] };
        for b in boxes {
            for k in 0..2 {
                bb.min[k] = bb.min[k].min(b.min[k]);
                bb.max[k] = bb.max[k].max(b.max[k]);
            }
        }
        let n = ((boxes.len() as f64).sqrt().ceil() as usize).clamp(1, 256);
        let cell = [
            ((bb.max[0] - bb.min[0]) / n as f64).max(f64::MIN_POSITIVE),
            ((bb.max[1] - bb.min[1]) / n as f64).max(f64::MIN_POSITIVE),
        ];
        let mut g = BoxGrid { origin: bb.min, cell, n, cells: vec![Vec::new(); n * n] };
        for (i, b) in boxes.iter().enumerate() {
            let (x0, y0) = g.index(b.min);
            let (x1, y1) = g.index(b.max);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    g.cells[y * g.n + x].push(i as u32);
                }
            }
        }
        g
    }
    fn index(&self, p: Pt) -> (usize, usize) {
        let f = |k: usize| (((p[k] - self.origin[k]) / self.cell[k]).floor().max(0.0) as usize).min(self.n - 1);
        (f(0), f(1))
    }
    fn at(&self, p: Pt) -> &[u32] {
        let (x, y) = self.index(p);
        &self.cells[y * self.n + x]
    }
}

/// The contour tree of a slice (SPEC §2): `parents[j]` is the smallest contour containing
/// contour `j`, or -1. Contours must not cross (see [`find_defects`]); two contours that
/// coincide are reported as [`Defect::Coincide`]. A contour may touch its container.
pub fn containment_parents(contours: &[&[Pt]], tol: Tolerance) -> Result<Vec<i64>, Defect> {
    let n = contours.len();
    let boxes: Vec<BBox> = contours.iter().map(|c| BBox::of(c)).collect();
    let areas: Vec<f64> = contours.iter().map(|c| signed_area(c).abs()).collect();
    let grid = BoxGrid::new(&boxes);
    let mut parents = vec![-1i64; n];
    for b in 0..n {
        if contours[b].is_empty() {
            continue;
        }
        let mut best: Option<usize> = None;
        for &a in grid.at(contours[b][0]) {
            let a = a as usize;
            if a == b || !boxes[a].contains(&boxes[b], tol.dist) {
                continue;
            }
            if areas[a] < areas[b] || (areas[a] == areas[b] && a > b) {
                continue; // a container is at least as large; ties resolved below
            }
            if let Some(k) = best {
                if areas[a] >= areas[k] {
                    continue;
                }
            }
            // first vertex of b not on a's boundary decides
            let mut decided = None;
            for &p in contours[b].iter() {
                match locate(p, contours[a], tol) {
                    Location::Boundary => continue,
                    l => {
                        decided = Some(l);
                        break;
                    }
                }
            }
            match decided {
                Some(Location::Inside) => best = Some(a),
                Some(_) => {}
                None => {
                    // every vertex of b is on a's boundary: same contour, or b spans a's edges
                    return Err(Defect::Coincide { contour_a: a.min(b), contour_b: a.max(b) });
                }
            }
        }
        if let Some(a) = best {
            parents[b] = a as i64;
        }
    }
    Ok(parents)
}

/// Splits a contour that touches itself (a keyhole: a hole joined to its outer contour by a
/// zero-width channel, or several loops pinched at a point) into simple rings. Vertices lying
/// on a non-adjacent edge are first inserted into that edge; the ring is then cut at every
/// repeated vertex; rings of (near) zero area, such as the channel itself, are dropped.
/// A contour that touches nothing comes back unchanged (as the only ring).
pub fn split_self_touching(pts: &[Pt], tol: Tolerance) -> Vec<Vec<Pt>> {
    let n = pts.len();
    if n < 3 {
        return vec![pts.to_vec()];
    }
    // 1. node: insert vertices that lie on non-adjacent edges
    let segs: Vec<(Pt, Pt)> = (0..n).map(|e| (pts[e], pts[(e + 1) % n])).collect();
    let grid = SegmentGrid::new(&segs, tol);
    let mut inserts: Vec<Vec<(f64, Pt)>> = vec![Vec::new(); n];
    let mut touched = false;
    for (i, j) in grid.candidate_pairs() {
        let (i, j) = (i as usize, j as usize);
        if j == (i + 1) % n || i == (j + 1) % n {
            continue;
        }
        for (e, other) in [(i, j), (j, i)] {
            let (a, b) = segs[e];
            for &p in [segs[other].0, segs[other].1].iter() {
                let (d, t) = point_segment_distance(p, a, b);
                if d <= tol.dist {
                    touched = true;
                    let len = norm(sub(b, a));
                    if t * len > tol.dist && (1.0 - t) * len > tol.dist {
                        inserts[e].push((t, p));
                    }
                }
            }
        }
    }
    if !touched {
        return vec![pts.to_vec()];
    }
    let mut ring: Vec<Pt> = Vec::with_capacity(n);
    for e in 0..n {
        ring.push(pts[e]);
        let ins = &mut inserts[e];
        ins.sort_by(|x, y| x.0.partial_cmp(&y.0).unwrap_or(std::cmp::Ordering::Equal));
        for &(_, p) in ins.iter() {
            if norm(sub(*ring.last().unwrap(), p)) > tol.dist {
                ring.push(p);
            }
        }
    }
    // 2. cut at repeated vertices (a stack walk; positions matched within tol via a hash grid)
    let key = |p: Pt| ((p[0] / (4.0 * tol.dist)).round() as i64, (p[1] / (4.0 * tol.dist)).round() as i64);
    let same = |p: Pt, q: Pt| norm(sub(p, q)) <= 4.0 * tol.dist;
    let mut where_: std::collections::HashMap<(i64, i64), Vec<usize>> = std::collections::HashMap::new();
    let mut stack: Vec<Pt> = Vec::new();
    let mut rings: Vec<Vec<Pt>> = Vec::new();
    for &p in ring.iter().chain(std::iter::once(&ring[0])) {
        let (kx, ky) = key(p);
        let mut hit = None;
        'look: for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(v) = where_.get(&(kx + dx, ky + dy)) {
                    for &pos in v.iter().rev() {
                        if pos < stack.len() && same(stack[pos], p) {
                            hit = Some(pos);
                            break 'look;
                        }
                    }
                }
            }
        }
        match hit {
            Some(pos) => {
                let lp: Vec<Pt> = stack.drain(pos..).collect();
                rings.push(lp);
                stack.push(p);
                // indices beyond the stack are stale; filter lazily via `pos < stack.len()`
                where_.entry(key(p)).or_default().push(stack.len() - 1);
            }
            None => {
                stack.push(p);
                where_.entry((kx, ky)).or_default().push(stack.len() - 1);
            }
        }
    }
    if stack.len() > 1 {
        rings.push(stack);
    }
    // 3. drop degenerate rings
    let scale = tol.dist / REL_TOL.max(f64::MIN_POSITIVE);
    let min_area = (tol.dist * scale).max(tol.dist * tol.dist);
    rings.retain(|r| r.len() >= 3 && signed_area(r).abs() > min_area);
    rings
}

mod area;
mod clean;
mod sdf;
mod segtree;
pub use area::{boundary_distance, box_distance, centroid, intersection_area};
pub(crate) use area::Slabs;
pub use clean::{clean_slice, clean_slices, CleanSlice};
pub use sdf::signed_distance_grid;

#[cfg(test)]
mod tests;
