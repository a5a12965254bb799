//! Planar geometry of one slice: areas, point location, segment intersection with a uniform
//! grid index, containment trees and keyhole splitting.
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

/// Distance from `p` to segment `ab`, and the parameter of the closest point.
pub fn point_segment_distance(p: Pt, a: Pt, b: Pt) -> (f64, f64) {
    let ab = sub(b, a);
    let l2 = dot(ab, ab);
    let t = if l2 > 0.0 { (dot(sub(p, a), ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
    let c = [a[0] + t * ab[0], a[1] + t * ab[1]];
    (norm(sub(p, c)), t)
}

/// The nearest point of the closed polygon `poly` to each of `points`, and its distance.
pub fn nearest_on_polygon(points: &[Pt], poly: &[Pt]) -> Vec<(Pt, f64)> {
    let n = poly.len();
    points
        .iter()
        .map(|&p| {
            let mut best = (f64::INFINITY, [f64::NAN, f64::NAN]);
            for k in 0..n {
                let (a, b) = (poly[k], poly[(k + 1) % n]);
                let (d, t) = point_segment_distance(p, a, b);
                if d < best.0 {
                    best = (d, [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
                }
            }
            (best.1, best.0)
        })
        .collect()
}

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
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if x > p[0] {
                inside = !inside;
            }
        }
    }
    if inside {
        Location::Inside
    } else {
        Location::Outside
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: f64, y: f64, s: f64) -> Vec<Pt> {
        vec![[x, y], [x + s, y], [x + s, y + s], [x, y + s]]
    }

    #[test]
    fn area_and_location() {
        let sq = square(0.0, 0.0, 2.0);
        assert_eq!(signed_area(&sq), 4.0);
        let t = Tolerance::for_extent(10.0);
        assert_eq!(locate([1.0, 1.0], &sq, t), Location::Inside);
        assert_eq!(locate([3.0, 1.0], &sq, t), Location::Outside);
        assert_eq!(locate([2.0, 1.0], &sq, t), Location::Boundary);
    }

    #[test]
    fn containment_tree() {
        let outer = square(0.0, 0.0, 10.0);
        let hole = square(2.0, 2.0, 4.0);
        let island = square(3.0, 3.0, 1.0);
        let apart = square(20.0, 0.0, 1.0);
        let touching: Vec<Pt> = vec![[0.0, 5.0], [1.0, 4.5], [1.0, 5.5]]; // touches the outer contour from inside
        let cs: Vec<&[Pt]> = vec![&island, &outer, &apart, &hole, &touching];
        let t = Tolerance::for_contours(&cs);
        assert!(find_defects(&cs, t).is_empty());
        assert_eq!(containment_parents(&cs, t).unwrap(), vec![3, -1, -1, 1, 1]);
    }

    #[test]
    fn defects_are_found() {
        let a = square(0.0, 0.0, 2.0);
        let b = square(1.0, 1.0, 2.0);
        let bow: Vec<Pt> = vec![[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 2.0]];
        let cs: Vec<&[Pt]> = vec![&a, &b, &bow];
        let t = Tolerance::for_contours(&cs);
        let d = find_defects(&cs, t);
        assert!(d.iter().any(|x| matches!(x, Defect::Crossing { contour_a: 0, contour_b: 1, kind: "cross", .. })));
        assert!(d.iter().any(|x| matches!(x, Defect::SelfIntersection { contour: 2, kind: "cross", .. })));
        let same: Vec<&[Pt]> = vec![&a, &a];
        assert!(matches!(containment_parents(&same, t), Err(Defect::Coincide { .. })));
    }

    #[test]
    fn keyhole_is_split() {
        // outer square, channel from (0,5) to (2,5), hole square traversed clockwise
        let k: Vec<Pt> = vec![
            [0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [0.0, 5.0],
            [2.0, 5.0], [2.0, 8.0], [8.0, 8.0], [8.0, 2.0], [2.0, 2.0], [2.0, 5.0], [0.0, 5.0],
        ];
        let t = Tolerance::for_extent(10.0);
        let rings = split_self_touching(&k, t);
        assert_eq!(rings.len(), 2, "{rings:?}");
        let mut areas: Vec<f64> = rings.iter().map(|r| signed_area(r).abs()).collect();
        areas.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert!((areas[0] - 36.0).abs() < 1e-9 && (areas[1] - 100.0).abs() < 1e-9, "{areas:?}");
        // a plain square is unchanged
        assert_eq!(split_self_touching(&square(0.0, 0.0, 1.0), t).len(), 1);
    }

    #[test]
    fn keyhole_without_shared_vertices() {
        // the channel's return passes through points of the way in only on the edges
        let k: Vec<Pt> = vec![
            [0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0], [0.0, 5.0],
            [3.0, 5.0], [3.0, 7.0], [7.0, 7.0], [7.0, 3.0], [3.0, 3.0], [3.0, 5.0], [1.0, 5.0], [0.0, 5.0],
        ];
        let rings = split_self_touching(&k, Tolerance::for_extent(10.0));
        let mut areas: Vec<f64> = rings.iter().map(|r| signed_area(r).abs()).collect();
        areas.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(areas.len(), 2, "{rings:?}");
        assert!((areas[0] - 16.0).abs() < 1e-9 && (areas[1] - 100.0).abs() < 1e-9);
    }
}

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
pub fn boundary_distance(p: &[Pt], q: &[Pt]) -> f64 {
    let mut best = f64::INFINITY;
    for (a, b) in [(p, q), (q, p)] {
        let m = b.len();
        for &v in a {
            for e in 0..m {
                let d = point_segment_distance(v, b[e], b[(e + 1) % m]).0;
                if d < best {
                    best = d;
                }
            }
        }
    }
    best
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
fn clipped_sum(a: &[Pt], b: &[Pt], tol: Tolerance, keep_shared: bool) -> f64 {
    let (na, nb) = (a.len(), b.len());
    let bb = BBox::of(b);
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
        for e in 0..nb {
            let (c, dd) = (b[e], b[(e + 1) % nb]);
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
        ts.sort_by(|x, y| x.partial_cmp(y).unwrap_or(std::cmp::Ordering::Equal));
        for w in ts.windows(2) {
            let (t0, t1) = (w[0], w[1]);
            if (t1 - t0) * len <= tol.dist {
                continue;
            }
            let tm = 0.5 * (t0 + t1);
            let mid = [p0[0] + tm * d[0], p0[1] + tm * d[1]];
            let inside = match locate(mid, b, tol) {
                Location::Inside => true,
                Location::Outside => false,
                Location::Boundary => keep_shared && shared_same_direction(mid, d, b, tol),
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

fn shared_same_direction(mid: Pt, d: Pt, b: &[Pt], tol: Tolerance) -> bool {
    let n = b.len();
    for e in 0..n {
        let (c, dd) = (b[e], b[(e + 1) % n]);
        if point_segment_distance(mid, c, dd).0 <= tol.dist {
            return dot(sub(dd, c), d) > 0.0;
        }
    }
    false
}

#[cfg(test)]
mod area_tests {
    use super::*;

    fn sq(x: f64, y: f64, s: f64) -> Vec<Pt> {
        vec![[x, y], [x + s, y], [x + s, y + s], [x, y + s]]
    }

    #[test]
    fn intersection_areas() {
        let t = Tolerance::for_extent(10.0);
        assert!((intersection_area(&sq(0.0, 0.0, 2.0), &sq(1.0, 1.0, 2.0), t) - 1.0).abs() < 1e-12);
        assert!((intersection_area(&sq(0.0, 0.0, 2.0), &sq(0.0, 0.0, 2.0), t) - 4.0).abs() < 1e-12);
        assert!((intersection_area(&sq(0.0, 0.0, 4.0), &sq(1.0, 1.0, 1.0), t) - 1.0).abs() < 1e-12);
        assert_eq!(intersection_area(&sq(0.0, 0.0, 1.0), &sq(3.0, 3.0, 1.0), t), 0.0);
        // sharing an edge from outside: no area
        assert!(intersection_area(&sq(0.0, 0.0, 1.0), &sq(1.0, 0.0, 1.0), t).abs() < 1e-12);
        // half-overlap sharing two edges
        assert!((intersection_area(&sq(0.0, 0.0, 2.0), &[[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [0.0, 2.0]], t) - 2.0).abs() < 1e-12);
        // clockwise input and an L shape
        let l: Vec<Pt> = vec![[0.0, 0.0], [0.0, 3.0], [1.0, 3.0], [1.0, 1.0], [3.0, 1.0], [3.0, 0.0]];
        assert!((intersection_area(&l, &sq(0.0, 0.0, 2.0), t) - 3.0).abs() < 1e-12);
        let c = centroid(&sq(0.0, 0.0, 2.0));
        assert!((c[0] - 1.0).abs() < 1e-12 && (c[1] - 1.0).abs() < 1e-12);
        assert!((boundary_distance(&sq(0.0, 0.0, 1.0), &sq(3.0, 0.0, 1.0)) - 2.0).abs() < 1e-12);
    }
}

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
                            let d = point_segment_distance([x, y], a, b).0;
                            if d < best {
                                best = d;
                            }
                        }
                    }
                }
                // a segment in no bucket of rings 0..r lies at least r * bsize away
                let covered = ilo == 0 && jlo == 0 && ihi == bx - 1 && jhi == by - 1;
                if covered || best <= r as f64 * bsize {
                    break;
                }
                r += 1;
            }
            out[i * ny + j] = best;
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
mod sdf_tests {
    use super::*;

    #[test]
    fn uneven_grid_matches_brute_force() {
        // a star-shaped polygon and a small far square, on an uneven grid
        let star: Vec<Pt> = (0..40)
            .map(|k| {
                let a = k as f64 * std::f64::consts::TAU / 40.0;
                let r = if k % 2 == 0 { 5.0 } else { 2.5 };
                [r * a.cos(), r * a.sin()]
            })
            .collect();
        let sq: Vec<Pt> = vec![[20.0, 20.0], [20.3, 20.0], [20.3, 20.3], [20.0, 20.3]];
        let mut xs: Vec<f64> = (0..50).map(|i| -7.0 + (i as f64).powf(1.3) * 0.4).collect();
        xs.extend([20.05, 20.1, 20.2]);
        xs.sort_by(f64::total_cmp);
        xs.dedup();
        let ys = xs.clone();
        let g = signed_distance_grid(&[&star, &sq], &xs, &ys);
        for (i, &x) in xs.iter().enumerate() {
            for (j, &y) in ys.iter().enumerate() {
                let mut d = f64::INFINITY;
                let mut inside = false;
                for c in [&star, &sq] {
                    for k in 0..c.len() {
                        let (a, b) = (c[k], c[(k + 1) % c.len()]);
                        d = d.min(point_segment_distance([x, y], a, b).0);
                        if (a[1] > y) != (b[1] > y) && x < a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]) {
                            inside = !inside;
                        }
                    }
                }
                let want = if inside { d } else { -d };
                assert!((g[i * ys.len() + j] - want).abs() < 1e-9, "({x}, {y}): {} vs {want}", g[i * ys.len() + j]);
            }
        }
    }

    #[test]
    fn square_with_hole() {
        let outer: Vec<Pt> = vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let hole: Vec<Pt> = vec![[4.0, 4.0], [4.0, 6.0], [6.0, 6.0], [6.0, 4.0]];
        let axis: Vec<f64> = (0..30).map(|i| -2.25 + i as f64 * 0.5).collect();
        let g = signed_distance_grid(&[&outer, &hole], &axis, &axis);
        let at = |x: f64, y: f64| g[(((x + 2.25) / 0.5).round() as usize) * 30 + ((y + 2.25) / 0.5).round() as usize];
        assert!((at(1.75, 4.75) - 1.75).abs() < 1e-12); // inside, nearest the left edge
        assert!((at(4.75, 4.75) + 0.75).abs() < 1e-12); // in the hole
        assert!((at(-1.25, 4.75) + 1.25).abs() < 1e-12); // outside
        assert!((at(11.75, 11.75) + (2.0f64 * 1.75 * 1.75).sqrt()).abs() < 1e-12);
        // brute force everywhere
        for i in 0..30 {
            for j in 0..30 {
                let p = [-2.25 + i as f64 * 0.5, -2.25 + j as f64 * 0.5];
                let mut d = f64::INFINITY;
                for c in [&outer, &hole] {
                    for k in 0..c.len() {
                        d = d.min(point_segment_distance(p, c[k], c[(k + 1) % c.len()]).0);
                    }
                }
                let inside = p[0] > 0.0 && p[0] < 10.0 && p[1] > 0.0 && p[1] < 10.0 && !(p[0] > 4.0 && p[0] < 6.0 && p[1] > 4.0 && p[1] < 6.0);
                assert!((g[i * 30 + j] - if inside { d } else { -d }).abs() < 1e-12, "{p:?}");
            }
        }
    }
}
