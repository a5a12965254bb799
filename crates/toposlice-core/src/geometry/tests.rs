//! Unit tests of the slice geometry, by topic.

mod slices {
    use super::super::*;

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

mod areas {
    use super::super::*;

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

mod signed_distance {
    use super::super::*;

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

/// The pruned boundary distance and intersection area against the all-pairs ones they
/// replaced (kept here as the oracle): equal to the last bit.
mod pruned_against_all_pairs {
    use super::super::*;
    use proptest::prelude::*;

    pub fn boundary_distance_brute(p: &[Pt], q: &[Pt]) -> f64 {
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

    pub fn intersection_area_brute(p: &[Pt], q: &[Pt], tol: Tolerance) -> f64 {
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

    /// A star-shaped polygon: `radii` around `centre`, snapped to a grid of `step` so that
    /// vertices, edges and crossings coincide often (the tolerance paths).
    fn star(centre: Pt, radii: &[f64], step: f64) -> Vec<Pt> {
        let n = radii.len();
        let snap = |x: f64| if step > 0.0 { (x / step).round() * step } else { x };
        let mut out: Vec<Pt> = Vec::new();
        for (k, r) in radii.iter().enumerate() {
            let t = std::f64::consts::TAU * k as f64 / n as f64;
            let p = [snap(centre[0] + r * t.cos()), snap(centre[1] + r * t.sin())];
            if out.last() != Some(&p) && out.first() != Some(&p) {
                out.push(p);
            }
        }
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]
        #[test]
        fn equal_to_the_all_pairs_tests(
            ra in prop::collection::vec(0.5f64..10.0, 3..90),
            rb in prop::collection::vec(0.5f64..10.0, 3..90),
            cx in -12.0f64..12.0, cy in -12.0f64..12.0, origin in -300.0f64..300.0,
            step in prop::sample::select(vec![0.0, 0.5, 1.0]), reverse in any::<bool>(),
        ) {
            let a = star([origin, origin], &ra, step);
            let mut b = star([origin + cx, origin + cy], &rb, step);
            prop_assume!(a.len() >= 3 && b.len() >= 3);
            if reverse {
                b.reverse();
            }
            let tol = Tolerance::for_contours(&[&a, &b]);
            prop_assert_eq!(boundary_distance(&a, &b).to_bits(), boundary_distance_brute(&a, &b).to_bits());
            prop_assert_eq!(intersection_area(&a, &b, tol).to_bits(), intersection_area_brute(&a, &b, tol).to_bits());
            prop_assert_eq!(intersection_area(&b, &a, tol).to_bits(), intersection_area_brute(&b, &a, tol).to_bits());
            prop_assert_eq!(intersection_area(&a, &a, tol).to_bits(), intersection_area_brute(&a, &a, tol).to_bits());
        }
    }
}
