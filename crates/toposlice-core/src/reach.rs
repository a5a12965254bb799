//! The cover term within a reach: how much of a contour lies within a given distance of a
//! block of the other slice (see [`crate::rank::Objective::cover_reach`]).
//!
//! Between two slices a surface may lean: a thin limb cut at a coarse spacing moves sideways
//! from one slice to the next by more than its own width, so its contours need not overlap
//! what they join. With a reach ρ > 0 a point of a contour counts as covered by a block of the
//! other slice when it lies within ρ h of the block's region (h the slice spacing), not only
//! inside it.
//!
//! Each contour is sampled by the centres of a regular grid of cells inside it (at most
//! [`MAX_SAMPLES`]); for each contour of the other slice two bit sets are kept: the samples
//! inside it and the samples within ρ h of its boundary. A block's coverage of the contour is
//! then a few word operations (the search costs many parts).

use crate::geometry::{box_distance, signed_area, BBox, Pt, Slabs, Tolerance};
use crate::bits::{bit, count, or, set};

/// Most samples of one contour (the coverage is then known to within 1 / 64 of the cells).
pub const MAX_SAMPLES: usize = 128;
const WORDS: usize = MAX_SAMPLES / 64;
/// Samples the grid aims at inside a contour.
const TARGET_SAMPLES: f64 = 100.0;
/// Fewer samples than this inside a contour: the grid is refined (at most four times).
const MIN_SAMPLES: usize = 24;

type Bits = [u64; WORDS];

/// Whether `p` lies in the polygon `poly` (its boundary within `tol` included, as
/// [`crate::geometry::locate`] has it), and whether it lies within `reach` of its boundary:
/// one pass over the edges, squared distances (the reference of [`inside_and_near_row`]).
#[cfg(test)]
fn inside_and_near(p: Pt, poly: &[Pt], tol: f64, reach: f64) -> (bool, bool) {
    let n = poly.len();
    let mut crossings = false;
    let mut least = f64::INFINITY;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let (px, py) = (p[0] - a[0], p[1] - a[1]);
        let l2 = ex * ex + ey * ey;
        let t = if l2 > 0.0 { ((px * ex + py * ey) / l2).clamp(0.0, 1.0) } else { 0.0 };
        let (dx, dy) = (px - t * ex, py - t * ey);
        least = least.min(dx * dx + dy * dy);
        crossings ^= (a[1] > p[1]) != (b[1] > p[1]) && a[0] + (p[1] - a[1]) * ex / ey > p[0];
    }
    (crossings || least <= tol * tol, least <= reach * reach)
}

/// [`inside_and_near`] for points of one row (`y` and each of `xs`), the same answers: the
/// edges that span `y` give the crossings once for the row (the crossing rule depends on `p`'s
/// height only, then on comparing with its `x`), and only the edges within `max(tol, reach)`
/// of the row (and of each point, by their boxes, with a margin far above rounding) can be
/// within the tolerance or the reach of a point of it. `slabs`: `poly`'s, with at least that
/// slack (the edges of the row's slab are the only ones looked at).
fn inside_and_near_row(y: f64, xs: &[f64], poly: &[Pt], slabs: &Slabs, tol: f64, reach: f64, out: &mut Vec<(bool, bool)>) {
    let n = poly.len();
    out.clear();
    let band = slabs.slack();
    debug_assert!(band >= tol.max(reach));
    let mut xc: Vec<f64> = Vec::new();
    let mut near: Vec<(usize, f64, f64)> = Vec::new(); // (edge, x lo, x hi)
    for &i in slabs.near(y) {
        let i = i as usize;
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if (a[1] > y) != (b[1] > y) {
            xc.push(a[0] + (y - a[1]) * (b[0] - a[0]) / (b[1] - a[1]));
        }
        if a[1].min(b[1]) - band <= y && y <= a[1].max(b[1]) + band {
            near.push((i, a[0].min(b[0]) - band, a[0].max(b[0]) + band));
        }
    }
    for &x in xs {
        let crossings = xc.iter().filter(|&&c| c > x).count() % 2 == 1;
        let mut least = f64::INFINITY;
        for &(i, lo, hi) in &near {
            if x < lo || x > hi {
                continue;
            }
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let (px, py) = (x - a[0], y - a[1]);
            let l2 = ex * ex + ey * ey;
            let t = if l2 > 0.0 { ((px * ex + py * ey) / l2).clamp(0.0, 1.0) } else { 0.0 };
            let (dx, dy) = (px - t * ex, py - t * ey);
            least = least.min(dx * dx + dy * dy);
        }
        out.push((crossings || least <= tol * tol, least <= reach * reach));
    }
}

/// [`Slabs`] of `poly` for [`inside_and_near_row`] within `r` (the slack `r` plus a margin far
/// above the rounding of its coordinates).
fn slabs_within(poly: &[Pt], r: f64) -> Slabs {
    let scale = poly.iter().fold(1.0f64, |m, p| m.max(p[0].abs()).max(p[1].abs()));
    Slabs::of(poly, r + 1e-9 * scale)
}

/// The sample points of a contour: the centres of the cells of a square grid over its bounding
/// box that lie inside it (boundary included), between [`MIN_SAMPLES`] and [`MAX_SAMPLES`]
/// where the contour allows; its vertices (at most [`MAX_SAMPLES`], evenly taken) where no cell
/// centre lies inside (a contour of no area).
pub fn samples(c: &[Pt], tol: Tolerance) -> Vec<Pt> {
    let bb = BBox::of(c);
    let area = signed_area(c).abs();
    let (w, hgt) = (bb.max[0] - bb.min[0], bb.max[1] - bb.min[1]);
    let mut out = Vec::new();
    let mut row = Vec::new();
    let slabs = slabs_within(c, tol.dist);
    if area > 0.0 && w > 0.0 && hgt > 0.0 {
        let mut cell = (area / TARGET_SAMPLES).sqrt();
        for _ in 0..8 {
            out.clear();
            let (nx, ny) = ((w / cell).ceil().max(1.0) as usize, (hgt / cell).ceil().max(1.0) as usize);
            if nx.saturating_mul(ny) > 1 << 20 {
                break;
            }
            // the grid centred on the box
            let (x0, y0) = (bb.min[0] + 0.5 * (w - (nx as f64 - 1.0) * cell), bb.min[1] + 0.5 * (hgt - (ny as f64 - 1.0) * cell));
            let xs: Vec<f64> = (0..nx).map(|ix| x0 + ix as f64 * cell).collect();
            for iy in 0..ny {
                let y = y0 + iy as f64 * cell;
                inside_and_near_row(y, &xs, c, &slabs, tol.dist, 0.0, &mut row);
                out.extend(xs.iter().zip(&row).filter(|(_, r)| r.0).map(|(&x, _)| [x, y]));
            }
            if out.len() > MAX_SAMPLES {
                cell *= (out.len() as f64 / (0.9 * MAX_SAMPLES as f64)).sqrt();
            } else if out.len() < MIN_SAMPLES {
                cell *= 0.5;
            } else {
                return out;
            }
        }
        if (1..=MAX_SAMPLES).contains(&out.len()) {
            return out;
        }
        if out.len() > MAX_SAMPLES {
            let step = out.len() as f64 / MAX_SAMPLES as f64;
            return (0..MAX_SAMPLES).map(|k| out[(k as f64 * step) as usize]).collect();
        }
    }
    let step = (c.len() as f64 / MAX_SAMPLES as f64).max(1.0);
    let k = c.len().min(MAX_SAMPLES);
    (0..k).map(|i| c[((i as f64 * step) as usize).min(c.len() - 1)]).collect()
}

/// Coverage within a reach of every contour of an interspace by the contours of the other
/// slice, as bit sets over each contour's samples.
#[derive(Debug, Clone)]
pub struct ReachCover {
    /// The reach ρ, in slice spacings.
    pub reach: f64,
    /// Samples of each contour of each side.
    nsamp: [Vec<u32>; 2],
    /// `inside[s][x * len(other) + y]`: the samples of contour x of side s inside contour y of
    /// the other side (boundary included).
    inside: [Vec<Bits>; 2],
    /// `near[s][x * len(other) + y]`: the samples within ρ h of y's boundary.
    near: [Vec<Bits>; 2],
    /// `possible[s][x]`: the most any block of the other side can cover of x (a fraction):
    /// the samples inside a contour of its depth parity or near any contour.
    possible: [Vec<f64>; 2],
}

impl ReachCover {
    /// `depth[s][x]` the depths of the contours in their slices' trees; `h` the spacing.
    pub fn new(contours: [&[Vec<Pt>]; 2], depth: [&[usize]; 2], h: f64, reach: f64) -> Self {
        let all: Vec<&[Pt]> = contours[0].iter().chain(contours[1]).map(|c| c.as_slice()).collect();
        let tol = Tolerance::for_contours(&all);
        let d = reach * h;
        let boxes = |cs: &[Vec<Pt>]| cs.iter().map(|c| BBox::of(c)).collect::<Vec<_>>();
        let bb = [boxes(contours[0]), boxes(contours[1])];
        let mut nsamp: [Vec<u32>; 2] = [Vec::new(), Vec::new()];
        let mut inside: [Vec<Bits>; 2] = [Vec::new(), Vec::new()];
        let mut near: [Vec<Bits>; 2] = [Vec::new(), Vec::new()];
        let mut possible: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
        let (mut xs, mut row) = (Vec::new(), Vec::new());
        let r = tol.dist.max(d);
        let slabs: [Vec<Slabs>; 2] = [contours[0].iter().map(|c| slabs_within(c, r)).collect(), contours[1].iter().map(|c| slabs_within(c, r)).collect()];
        for s in 0..2 {
            let (own, other) = (contours[s], contours[1 - s]);
            for (x, c) in own.iter().enumerate() {
                let pts = samples(c, tol);
                let sb = BBox::of(&pts);
                nsamp[s].push(pts.len() as u32);
                let mut reach_all = [0u64; WORDS];
                for (y, o) in other.iter().enumerate() {
                    let (mut bi, mut bn) = ([0u64; WORDS], [0u64; WORDS]);
                    if box_distance(&sb, &bb[1 - s][y]) <= d {
                        // the samples by rows of one height (a grid's rows, in order)
                        let mut k = 0;
                        while k < pts.len() {
                            let mut e = k + 1;
                            while e < pts.len() && pts[e][1] == pts[k][1] {
                                e += 1;
                            }
                            xs.clear();
                            xs.extend(pts[k..e].iter().map(|p| p[0]));
                            inside_and_near_row(pts[k][1], &xs, o, &slabs[1 - s][y], tol.dist, d, &mut row);
                            for (j, &(inside, near)) in row.iter().enumerate() {
                                if near {
                                    set(&mut bn, k + j);
                                }
                                if inside {
                                    set(&mut bi, k + j);
                                }
                            }
                            k = e;
                        }
                    }
                    if depth[s][x] % 2 == depth[1 - s][y] % 2 {
                        or(&mut reach_all, &bi);
                    }
                    or(&mut reach_all, &bn);
                    inside[s].push(bi);
                    near[s].push(bn);
                }
                possible[s].push(if pts.is_empty() { 0.0 } else { count(&reach_all) as f64 / pts.len() as f64 });
            }
        }
        ReachCover { reach, nsamp, inside, near, possible }
    }

    /// The fraction of contour `x` of side `side` covered by the block `members` of the other
    /// side, `sign(y)` = ±1 the sign with which member y's region counts for x (+1 where it is
    /// of x's kind): the samples inside the block's region of x's kind (Σ sign · inside > 0),
    /// or within the reach of a member's boundary.
    pub fn covered(&self, side: usize, x: usize, members: &[usize], sign: impl Fn(usize) -> f64) -> f64 {
        let ns = self.nsamp[side][x] as usize;
        if ns == 0 {
            return 0.0;
        }
        let k = self.nsamp[1 - side].len();
        let row = x * k;
        let mut cov = [0u64; WORDS];
        if members.iter().all(|&y| sign(y) > 0.0) {
            for &y in members {
                or(&mut cov, &self.inside[side][row + y]);
                or(&mut cov, &self.near[side][row + y]);
            }
        } else {
            for &y in members {
                or(&mut cov, &self.near[side][row + y]);
            }
            for p in 0..ns {
                let c: f64 = members.iter().filter(|&&y| bit(&self.inside[side][row + y], p)).map(|&y| sign(y)).sum();
                if c > 0.0 {
                    set(&mut cov, p);
                }
            }
        }
        count(&cov) as f64 / ns as f64
    }

    /// The most any block of the other side can cover of contour `x` of side `side` (a
    /// fraction, see [`ReachCover::covered`]).
    pub fn possible(&self, side: usize, x: usize) -> f64 {
        self.possible[side][x]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(x: f64, y: f64, s: f64) -> Vec<Pt> {
        vec![[x, y], [x + s, y], [x + s, y + s], [x, y + s]]
    }

    #[test]
    fn samples_fill_the_contour() {
        let c = square(0.0, 0.0, 10.0);
        let tol = Tolerance::for_contours(&[c.as_slice()]);
        let s = samples(&c, tol);
        assert!((MIN_SAMPLES..=MAX_SAMPLES).contains(&s.len()), "{}", s.len());
        assert!(s.iter().all(|p| crate::geometry::locate(*p, &c, tol) != crate::geometry::Location::Outside));
        // a thin sliver still gets samples, a segment its vertices
        let thin = vec![[0.0, 0.0], [100.0, 0.0], [100.0, 0.01], [0.0, 0.01]];
        assert!(!samples(&thin, tol).is_empty());
        let flat = vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        assert_eq!(samples(&flat, tol).len(), 3);
    }

    #[test]
    fn the_one_pass_test_agrees_with_locate_and_the_nearest_point() {
        use crate::geometry::{locate, nearest_on_polygon, Location};
        // a star-shaped polygon, points on a grid over and around it
        let poly: Vec<Pt> = (0..17).map(|k| {
            let a = k as f64 / 17.0 * std::f64::consts::TAU;
            let r = if k % 2 == 0 { 5.0 } else { 2.0 };
            [r * a.cos(), r * a.sin()]
        }).collect();
        let tol = Tolerance::for_contours(&[poly.as_slice()]);
        for iy in 0..60 {
            for ix in 0..60 {
                let p = [-7.0 + ix as f64 * 0.237, -7.0 + iy as f64 * 0.241];
                let (inside, near) = inside_and_near(p, &poly, tol.dist, 1.3);
                assert_eq!(inside, locate(p, &poly, tol) != Location::Outside, "{p:?}");
                let d = nearest_on_polygon(&[p], &poly)[0].1;
                if (d - 1.3).abs() > 1e-9 {
                    assert_eq!(near, d <= 1.3, "{p:?}: {d}");
                }
            }
        }
    }

    #[test]
    fn the_row_test_is_the_one_pass_test() {
        // jagged polygons (horizontal and vertical edges, points on edges and vertices, rows at
        // vertex heights), reaches from 0 up
        let star: Vec<Pt> = (0..23).map(|k| {
            let a = k as f64 / 23.0 * std::f64::consts::TAU;
            let r = if k % 2 == 0 { 5.0 } else { 2.0 + 0.1 * k as f64 };
            [(r * a.cos() * 4.0).round() / 4.0, (r * a.sin() * 4.0).round() / 4.0]
        }).collect();
        let stairs: Vec<Pt> = vec![[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0], [1.0, 2.0], [0.0, 2.0]];
        for poly in [&star, &stairs] {
            let tol = Tolerance::for_contours(&[poly.as_slice()]);
            for reach in [0.0, 0.3, 1.0, 2.5] {
                let mut row = Vec::new();
                for iy in 0..57 {
                    let y = -6.0 + iy as f64 * 0.25;
                    let xs: Vec<f64> = (0..61).map(|ix| -6.5 + ix as f64 * 0.25).collect();
                    inside_and_near_row(y, &xs, poly, &slabs_within(poly, tol.dist.max(reach)), tol.dist, reach, &mut row);
                    for (&x, &got) in xs.iter().zip(&row) {
                        assert_eq!(got, inside_and_near([x, y], poly, tol.dist, reach), "({x}, {y}), reach {reach}");
                    }
                }
            }
        }
    }

    #[test]
    fn a_contour_beside_a_block_is_covered_within_the_reach() {
        // lower: a square of side 2 at x = 0; upper: one of side 2 at x = 3 (a gap of 1)
        let lower = vec![square(0.0, 0.0, 2.0)];
        let upper = vec![square(3.0, 0.0, 2.0)];
        let depth: [&[usize]; 2] = [&[1], &[1]];
        let plus = |_: usize| 1.0;
        // reach 0.5 h with h = 2: within 1 of the upper square, only the lower square's right edge
        let r = ReachCover::new([&lower, &upper], depth, 2.0, 0.5);
        let c = r.covered(0, 0, &[0], plus);
        assert!(c < 0.2, "{c}");
        // reach 2 h: every point of it within 4 of the other
        let r = ReachCover::new([&lower, &upper], depth, 2.0, 2.0);
        assert_eq!(r.covered(0, 0, &[0], plus), 1.0);
        assert_eq!(r.possible(0, 0), 1.0);
        // reach 1 h: the points within 2 of x = 3, i.e. x >= 1: about half
        let r = ReachCover::new([&lower, &upper], depth, 2.0, 1.0);
        let c = r.covered(0, 0, &[0], plus);
        assert!((c - 0.5).abs() < 0.1, "{c}");
        assert!(r.covered(0, 0, &[], plus) == 0.0);
    }

    #[test]
    fn a_hole_of_the_block_takes_coverage_away() {
        // lower: a square of side 4; upper: the same square with a hole of side 2 in the middle
        let lower = vec![square(0.0, 0.0, 4.0)];
        let upper = vec![square(0.0, 0.0, 4.0), square(1.05, 1.05, 2.0)];
        let depth: [&[usize]; 2] = [&[1], &[1, 2]];
        let r = ReachCover::new([&lower, &upper], depth, 10.0, 1e-9);
        let sign = |y: usize| if y == 0 { 1.0 } else { -1.0 };
        let c = r.covered(0, 0, &[0, 1], sign);
        assert!((c - 0.75).abs() < 0.08, "{c}");
        // the bound: inside the outer contour (its parity) or near either
        assert_eq!(r.possible(0, 0), 1.0);
        assert_eq!(r.covered(0, 0, &[0], sign), 1.0);
    }
}
