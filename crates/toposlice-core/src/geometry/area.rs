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
