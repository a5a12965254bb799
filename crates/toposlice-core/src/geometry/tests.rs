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
