//! The usual path of a slice's validation (`toposlice.stack._build_slice`) in one call: when
//! every contour of the slice is valid as it stands, the cleaned slice, the same values as the
//! interpreter's path gives; otherwise None, and that path runs (it names what is wrong, or
//! mends it).

use super::{containment_parents, find_defects, split_self_touching, Pt, Tolerance, MIN_TOL};

/// A slice whose contours all passed (see [`clean_slice`]).
#[derive(Debug, Clone, PartialEq)]
pub struct CleanSlice {
    /// The contours, counter-clockwise, in order.
    pub contours: Vec<Vec<Pt>>,
    /// The input contour each one comes from.
    pub origin: Vec<usize>,
    /// The parent of each by containment (-1: none).
    pub parents: Vec<i64>,
}

/// `points` holds the input contours one after another, `cols` (2 or 3) values a point; contour
/// `k` is points `offsets[k] .. offsets[k + 1]`. As `_clean_contour` and `_build_slice` in
/// `toposlice/stack.py`, step for step: each contour's points finite and (with a third column)
/// within `plane_tol` (default 1e-6 max(1, |z|)) of `z`; consecutive points within its
/// tolerance merged (cyclically); at least 3 left; its area beyond the tolerance times its
/// extent, and counter-clockwise (reversed otherwise); with `split_keyholes`, split where it
/// touches itself and each ring counter-clockwise; then no defect among the slice's contours,
/// no point that two of them share (on the grid of the slice's tolerance, as
/// `separate_touching` keys them) and no two that coincide. None where any of that fails, or
/// where an area is too near zero for its sign to be that of the interpreter's sum (which
/// adds in another order).
pub fn clean_slice(points: &[f64], cols: usize, offsets: &[usize], z: f64, plane_tol: Option<f64>, split_keyholes: bool) -> Option<CleanSlice> {
    if !(cols == 2 || cols == 3) || offsets.is_empty() || offsets[offsets.len() - 1] * cols != points.len() {
        return None;
    }
    let mut contours: Vec<Vec<Pt>> = Vec::new();
    let mut origin = Vec::new();
    for j in 0..offsets.len() - 1 {
        let (s, e) = (offsets[j], offsets[j + 1]);
        if s > e {
            return None;
        }
        let rows = &points[s * cols..e * cols];
        if !rows.iter().all(|v| v.is_finite()) {
            return None;
        }
        if cols == 3 {
            let tol = plane_tol.unwrap_or(1e-6 * 1f64.max(z.abs()));
            if rows.chunks_exact(3).any(|p| (p[2] - z).abs() > tol) {
                return None;
            }
        }
        let a: Vec<Pt> = rows.chunks_exact(cols).map(|p| [p[0], p[1]]).collect();
        let a = clean_contour(a)?;
        if split_keyholes {
            let pieces = split_self_touching(&a, Tolerance::for_contours(&[&a]));
            if pieces.is_empty() {
                return None;
            }
            for p in pieces {
                contours.push(counter_clockwise(p)?);
                origin.push(j);
            }
        } else {
            contours.push(a);
            origin.push(j);
        }
    }
    let refs: Vec<&[Pt]> = contours.iter().map(|c| c.as_slice()).collect();
    let tol = Tolerance::for_contours(&refs);
    if !refs.is_empty() && !find_defects(&refs, tol).is_empty() {
        return None;
    }
    if refs.len() >= 2 && shares_a_point(&refs, tol.dist) {
        return None;
    }
    let parents = if refs.is_empty() { Vec::new() } else { containment_parents(&refs, tol).ok()? };
    Some(CleanSlice { contours, origin, parents })
}

/// `_clean_contour`'s merging, count, area and orientation (None where it would refuse the
/// contour, or where its area is too near the threshold or zero to be sure of the test).
fn clean_contour(mut a: Vec<Pt>) -> Option<Vec<Pt>> {
    let tol = Tolerance::for_contours(&[&a]).dist;
    let n = a.len();
    if n > 1 {
        // each edge's length, as numpy computes it: sqrt(dx * dx + dy * dy)
        let keep: Vec<bool> = (0..n)
            .map(|k| {
                let (p, q) = (a[k], a[(k + 1) % n]);
                let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
                (dx * dx + dy * dy).sqrt() > tol
            })
            .collect();
        if !keep.iter().all(|&k| k) {
            a = a.into_iter().zip(&keep).filter(|(_, &k)| k).map(|(p, _)| p).collect();
        }
    }
    if a.len() < 3 {
        return None;
    }
    let (area, err) = area_and_error(&a);
    let extent = (0..2)
        .map(|d| {
            let (lo, hi) = a.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p[d]), hi.max(p[d])));
            hi - lo
        })
        .fold(f64::NEG_INFINITY, f64::max);
    // the interpreter refuses |area| <= tol max(extent, 1); its area is within `err` of this one
    if area.abs() - err <= tol * extent.max(1.0) {
        return None;
    }
    if area < 0.0 {
        a.reverse();
    }
    Some(a)
}

/// A ring counter-clockwise (reversed unless its area is positive), None where the area is
/// within rounding of zero.
fn counter_clockwise(mut p: Vec<Pt>) -> Option<Vec<Pt>> {
    let (area, err) = area_and_error(&p);
    if area.abs() <= err {
        return None;
    }
    if area < 0.0 {
        p.reverse();
    }
    Some(p)
}

/// The shoelace area of a ring (about its first point, as `signed_area` in
/// `toposlice/geometry/predicates.py` takes it) and a bound on how far any order of adding its
/// terms can put it from the exact value (n units of rounding of the sum of their sizes, four
/// times over).
fn area_and_error(p: &[Pt]) -> (f64, f64) {
    let n = p.len();
    let (ox, oy) = (p[0][0], p[0][1]);
    let (mut s, mut size) = (0.0, 0.0);
    for k in 0..n {
        let (a, b) = (p[k], p[(k + 1) % n]);
        let (x0, y0, x1, y1) = (a[0] - ox, a[1] - oy, b[0] - ox, b[1] - oy);
        s += x0 * y1 - x1 * y0;
        size += (x0 * y1).abs() + (x1 * y0).abs();
    }
    (0.5 * s, 4.0 * (n as f64 + 2.0) * f64::EPSILON * size)
}

/// Whether two points of the contours (any two) fall on one node of the grid of spacing
/// `max(tol, MIN_TOL)`, rounded half to even (numpy's `round`): where `separate_touching` would
/// move one.
fn shares_a_point(contours: &[&[Pt]], tol: f64) -> bool {
    let step = tol.max(MIN_TOL);
    let mut keys: Vec<(i64, i64)> = contours
        .iter()
        .flat_map(|c| c.iter().map(|p| ((p[0] / step).round_ties_even() as i64, (p[1] / step).round_ties_even() as i64)))
        .collect();
    keys.sort_unstable();
    keys.windows(2).any(|w| w[0] == w[1])
}

/// [`clean_slice`] for every slice of a stack at once (on rayon's threads where the calling
/// thread may use them): slice `s` holds the contours `slice_offsets[s] .. slice_offsets[s +
/// 1]`, at height `zs[s]`. None for the whole call where the offsets do not fit the points.
pub fn clean_slices(points: &[f64], cols: usize, contour_offsets: &[usize], slice_offsets: &[usize], zs: &[f64],
                    plane_tol: Option<f64>, split_keyholes: bool) -> Option<Vec<Option<CleanSlice>>> {
    let n_points = points.len().checked_div(cols).unwrap_or(0);
    let fits = cols > 0
        && points.len() % cols == 0
        && slice_offsets.len() == zs.len() + 1
        && slice_offsets.windows(2).all(|w| w[0] <= w[1])
        && !contour_offsets.is_empty()
        && slice_offsets.last().is_some_and(|&e| e < contour_offsets.len())
        && contour_offsets.windows(2).all(|w| w[0] <= w[1])
        && contour_offsets.last().is_none_or(|&e| e <= n_points);
    if !fits {
        return None;
    }
    let one = |s: usize| -> Option<CleanSlice> {
        let (c0, c1) = (slice_offsets[s], slice_offsets[s + 1]);
        let (p0, p1) = (contour_offsets[c0], contour_offsets[c1]);
        let offsets: Vec<usize> = contour_offsets[c0..=c1].iter().map(|&o| o - p0).collect();
        clean_slice(&points[p0 * cols..p1 * cols], cols, &offsets, zs[s], plane_tol, split_keyholes)
    };
    Some(if crate::threads::parallel_here() {
        use rayon::prelude::*;
        (0..zs.len()).into_par_iter().map(one).collect()
    } else {
        (0..zs.len()).map(one).collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flat(contours: &[Vec<[f64; 2]>]) -> (Vec<f64>, Vec<usize>) {
        let mut pts = Vec::new();
        let mut off = vec![0];
        for c in contours {
            pts.extend(c.iter().flatten());
            off.push(off.last().unwrap() + c.len());
        }
        (pts, off)
    }

    #[test]
    fn a_valid_slice_comes_back_counter_clockwise_without_repeats() {
        let cw = vec![[0.0, 0.0], [0.0, 4.0], [0.0, 4.0], [4.0, 4.0], [4.0, 0.0], [0.0, 0.0]];
        let hole = vec![[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]];
        let (pts, off) = flat(&[cw, hole]);
        let got = clean_slice(&pts, 2, &off, 0.0, None, true).unwrap();
        assert_eq!(got.contours[0], vec![[4.0, 0.0], [4.0, 4.0], [0.0, 4.0], [0.0, 0.0]]);
        assert_eq!(got.origin, vec![0, 1]);
        assert_eq!(got.parents, vec![-1, 0]);
    }

    #[test]
    fn anything_to_name_or_mend_is_left_to_the_interpreter() {
        let sq = |x: f64, y: f64, s: f64| vec![[x, y], [x + s, y], [x + s, y + s], [x, y + s]];
        let bow = vec![[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 2.0]];
        let flat_one = vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        for bad in [vec![bow], vec![flat_one], vec![sq(0.0, 0.0, 2.0), sq(2.0, 2.0, 2.0)], vec![sq(0.0, 0.0, 2.0), sq(0.0, 0.0, 2.0)],
                    vec![vec![[0.0, 0.0], [f64::NAN, 1.0], [1.0, 1.0]]]] {
            let (pts, off) = flat(&bad);
            assert!(clean_slice(&pts, 2, &off, 0.0, None, false).is_none());
        }
        // off its plane, in the third column
        let pts = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.01];
        assert!(clean_slice(&pts, 3, &[0, 3], 0.0, None, false).is_none());
        assert!(clean_slice(&pts, 3, &[0, 3], 0.0, Some(0.1), false).is_some());
        // offsets that do not fit the points
        assert!(clean_slice(&pts, 3, &[0, 4], 0.0, None, false).is_none());
        assert!(clean_slices(&pts, 3, &[0, 3], &[0, 2], &[0.0], None, false).is_none());
        assert_eq!(clean_slices(&pts, 3, &[0, 3], &[0, 1, 1], &[0.0, 1.0], Some(0.1), false).unwrap().len(), 2);
    }
}
