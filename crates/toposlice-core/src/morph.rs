//! The morph of one non-trivial component of an interspace (`toposlice.mesh.morph`, whose
//! module notes state the method): the grid, the signed distance fields, the levels, the
//! extraction of the zero set, the checks of its topology and the move of its end loops onto
//! the contours, in one call.
//!
//! Three blends are here: the dome over a vanishing contour or an end region, the straight
//! morph of a junction and its cubic Hermite blend with the neighbouring slices. The variants
//! that move the contours (`align`) or open corridors (`openings`) stay in Python.
//!
//! The arithmetic follows the numpy reference operation for operation (the same sums in the
//! same order, numpy's `arange`, `linspace` and pairwise sums), so that both give the same
//! mesh bit for bit. The contours' signed areas are the caller's (numpy's dot product sums
//! in an order of its own).

use std::cell::RefCell;
use std::rc::Rc;

use crate::geometry::{nearest_on_polygon, signed_distance_grid, Pt};
use crate::marching::{marching_cubes, marching_tetrahedra};
use crate::meshcheck::{boundary_loops, euler_characteristic, UnionFind};

type V3 = [f64; 3];

/// A morph field value within this fraction of the field's largest magnitude is moved off
/// zero (`TOLERANCES.field_zero_rel`).
pub const FIELD_ZERO_REL: f64 = 1e-9;
/// The zero set is kept this fraction of a grid step (and of the thinnest contour's width)
/// off the grid nodes (`TOLERANCES.field_off_node`).
pub const FIELD_OFF_NODE: f64 = 0.02;
/// A dome's field closes this fraction of its inradius below zero at its apex
/// (`TOLERANCES.dome_close_rel`).
pub const DOME_CLOSE_REL: f64 = 1e-6;
/// Two heights (or grid lines) within this fraction of the extent are one
/// (`TOLERANCES.level_rel`).
pub const LEVEL_REL: f64 = 1e-9;
/// How many signed distance fields a thread keeps: the ways of building one part, tried in
/// turn, morph the same contours on the same grid.
pub const FIELDS_KEPT: usize = 8;

/// A contour with its signed area (the caller's).
#[derive(Debug, Clone, Copy)]
pub struct Contour<'a> {
    pub points: &'a [Pt],
    pub signed_area: f64,
}

/// How the two sides' fields are blended.
#[derive(Debug, Clone, Copy)]
pub enum Blend<'a> {
    /// Close the lower contours within the height: `φ = d_A - r t²`.
    Dome,
    /// `φ = (1 - t) d_A + t d_B`.
    Linear,
    /// The cubic Hermite blend with Catmull–Rom slopes from the contours the component
    /// continues into below (`h_before` lower) and above (`h_after` higher); an empty side
    /// gets the chord's slope.
    Hermite { before: &'a [&'a [Pt]], h_before: f64, after: &'a [&'a [Pt]], h_after: f64 },
}

/// Which extraction of the zero set: `Auto` tries marching cubes, then marching tetrahedra.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extractor {
    Auto,
    Cubes,
    Tetrahedra,
}

/// The grid's limits.
#[derive(Debug, Clone, Copy)]
pub struct Grid {
    /// Grid steps across the larger side of the contours' box (the step is at least the
    /// median contour edge).
    pub resolution: usize,
    /// At most this many levels between the slices (at least 3).
    pub max_levels: usize,
    /// No part when the grid has more nodes than this in a plane.
    pub max_nodes: usize,
}

impl Default for Grid {
    fn default() -> Self {
        Grid { resolution: 64, max_levels: 10, max_nodes: 2_000_000 }
    }
}

/// A morph part: its vertices and faces (outward), and its loops (vertex ids, in the faces'
/// edge direction), `lower_loops[k]` next to the lower contour `k`.
#[derive(Debug, Clone, PartialEq)]
pub struct Morphed {
    pub vertices: Vec<V3>,
    pub faces: Vec<[usize; 3]>,
    pub lower_loops: Vec<Vec<usize>>,
    pub upper_loops: Vec<Vec<usize>>,
}

/// numpy's sum of a contiguous float64 array (`np.add.reduce`): pairwise, eight partial sums
/// in blocks of at most 128.
pub fn pairwise_sum(a: &[f64]) -> f64 {
    let n = a.len();
    if n < 8 {
        let mut res = 0.0;
        for &x in a {
            res += x;
        }
        res
    } else if n <= 128 {
        let mut r = [0.0f64; 8];
        r.copy_from_slice(&a[..8]);
        let body = n - n % 8;
        let mut i = 8;
        while i < body {
            for (j, rj) in r.iter_mut().enumerate() {
                *rj += a[i + j];
            }
            i += 8;
        }
        let mut res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for &x in &a[body..] {
            res += x;
        }
        res
    } else {
        let mut n2 = n / 2;
        n2 -= n2 % 8;
        pairwise_sum(&a[..n2]) + pairwise_sum(&a[n2..])
    }
}

/// The lengths of a closed polygon's edges, `p[k + 1] - p[k]` (the closing edge last).
fn edge_lengths(p: &[Pt]) -> impl Iterator<Item = f64> + '_ {
    let n = p.len();
    (0..n).map(move |k| {
        let q = p[(k + 1) % n];
        let (dx, dy) = (q[0] - p[k][0], q[1] - p[k][1]);
        (dx * dx + dy * dy).sqrt()
    })
}

/// `predicates.perimeter`.
fn perimeter(p: &[Pt]) -> f64 {
    let e: Vec<f64> = edge_lengths(p).collect();
    pairwise_sum(&e)
}

/// `predicates.mean_width`: `2 |area| / perimeter`.
fn mean_width(c: &Contour) -> f64 {
    2.0 * c.signed_area.abs() / perimeter(c.points).max(1e-300)
}

/// numpy's `arange(start, stop, step)` (float64).
fn arange(start: f64, stop: f64, step: f64) -> Vec<f64> {
    let len = ((stop - start) / step).ceil();
    if !(len > 0.0) {
        return Vec::new();
    }
    let len = len as usize;
    let mut out = Vec::with_capacity(len);
    out.push(start);
    if len > 1 {
        out.push(start + step);
        let delta = out[1] - out[0];
        for i in 2..len {
            out.push(start + i as f64 * delta);
        }
    }
    out
}

/// numpy's `linspace(start, stop, num)` (num ≥ 2).
fn linspace(start: f64, stop: f64, num: usize) -> Vec<f64> {
    let div = (num - 1) as f64;
    let delta = stop - start;
    let step = delta / div;
    let mut y: Vec<f64> = if step == 0.0 {
        (0..num).map(|i| (i as f64 / div) * delta + start).collect()
    } else {
        (0..num).map(|i| i as f64 * step + start).collect()
    };
    y[num - 1] = stop;
    y
}

thread_local! {
    static FIELDS: RefCell<Vec<(Vec<f64>, Rc<Vec<f64>>)>> = const { RefCell::new(Vec::new()) };
}

/// The signed distance to the region of `cs` on the grid `xs` × `ys` (index `i * ny + j`,
/// positive inside), the same field again for the same contours and grid (the last
/// [`FIELDS_KEPT`] of this thread).
fn field(cs: &[&[Pt]], xs: &[f64], ys: &[f64]) -> Rc<Vec<f64>> {
    let mut key: Vec<f64> = Vec::with_capacity(3 + xs.len() + ys.len() + cs.len() + 2 * cs.iter().map(|c| c.len()).sum::<usize>());
    key.extend([xs.len() as f64, ys.len() as f64, cs.len() as f64]);
    key.extend_from_slice(xs);
    key.extend_from_slice(ys);
    for c in cs {
        key.push(c.len() as f64);
        key.extend(c.iter().flatten());
    }
    let same = |k: &Vec<f64>| k.len() == key.len() && k.iter().zip(&key).all(|(a, b)| a.to_bits() == b.to_bits());
    if let Some(got) = FIELDS.with(|f| {
        let mut f = f.borrow_mut();
        let at = f.iter().position(|(k, _)| same(k))?;
        let e = f.remove(at);
        let got = e.1.clone();
        f.push(e);
        Some(got)
    }) {
        return got;
    }
    let got = Rc::new(signed_distance_grid(cs, xs, ys));
    FIELDS.with(|f| {
        let mut f = f.borrow_mut();
        while f.len() >= FIELDS_KEPT {
            f.remove(0);
        }
        f.push((key, got.clone()));
    });
    got
}

/// The contours' points.
fn points_of<'a>(cs: &[Contour<'a>]) -> Vec<&'a [Pt]> {
    cs.iter().map(|c| c.points).collect()
}

/// The grid axes of `morph_part` (the numpy reference's `axes`) and its step.
fn axes(all: &[Contour], grid: &Grid) -> Option<(Vec<f64>, Vec<f64>, f64, f64)> {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for c in all {
        for p in c.points {
            for d in 0..2 {
                // numpy's min and max propagate NaN
                lo[d] = if p[d].is_nan() || lo[d].is_nan() { f64::NAN } else { lo[d].min(p[d]) };
                hi[d] = if p[d].is_nan() || hi[d].is_nan() { f64::NAN } else { hi[d].max(p[d]) };
            }
        }
    }
    let (ex, ey) = (hi[0] - lo[0], hi[1] - lo[1]);
    let extent = if ex.is_nan() || ey.is_nan() { f64::NAN } else { ex.max(ey) };
    if !extent.is_finite() || extent <= 0.0 {
        return None;
    }
    let mut edges: Vec<f64> = all.iter().flat_map(|c| edge_lengths(c.points)).collect();
    edges.sort_by(|a, b| a.total_cmp(b));
    let m = edges.len();
    let median = if m % 2 == 1 { edges[m / 2] } else { (edges[m / 2 - 1] + edges[m / 2]) / 2.0 };
    let step = {
        let a = extent / grid.resolution as f64;
        if median > a { median } else { a }
    };
    let pad = 3.0 * step;
    let widths: Vec<f64> = all.iter().map(mean_width).collect();
    let mut out = Vec::with_capacity(2);
    for d in 0..2 {
        let mut ax = arange(lo[d] - pad, hi[d] + pad + step, step);
        // a contour too thin for the grid gets its own finer lines across its box, three to
        // its width (at most 48)
        for (c, &width) in all.iter().zip(&widths) {
            if width < 3.0 * step {
                let (mut c_lo, mut c_hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for p in c.points {
                    c_lo = c_lo.min(p[d]);
                    c_hi = c_hi.max(p[d]);
                }
                let fine = {
                    let a = width / 3.0;
                    let b = 1e-12 * extent;
                    if b > a { b } else { a }
                };
                let n_l = ((c_hi - c_lo) / fine).ceil() + 1.0;
                let n_l = if n_l < 48.0 { n_l as usize } else { 48 };
                ax.extend(linspace(c_lo, c_hi, n_l.max(5)));
            }
        }
        ax.sort_by(|a, b| a.total_cmp(b));
        ax.dedup();
        let tol = LEVEL_REL * extent;
        let kept: Vec<f64> = (0..ax.len()).filter(|&k| k == 0 || ax[k] - ax[k - 1] > tol).map(|k| ax[k]).collect();
        out.push(kept);
    }
    let ys = out.pop().unwrap();
    let xs = out.pop().unwrap();
    let thinnest = widths.iter().copied().fold(f64::INFINITY, |m, w| if w < m { w } else { m });
    Some((xs, ys, step, thinnest))
}

/// The surface of one component between heights `z0` (the lower contours) and `z1` (the
/// upper ones; for a dome, the height at which the lower contours close, which may lie below
/// `z0`), as `toposlice.mesh.morph.morph_part` makes it; None when it has not the asked
/// topology (one boundary loop per contour, matched to it, Euler characteristic
/// `2 - loops`, one piece) or the grid would be too large.
///
/// `void`: the part bounds a hole (its faces turned over). `onto`: the loops next to the
/// contours move onto them in x and y, except where a face of the part would turn over.
#[allow(clippy::too_many_arguments)]
pub fn morph_part(lower: &[Contour], upper: &[Contour], z0: f64, z1: f64, blend: Blend, extractor: Extractor, grid: &Grid,
                  void: bool, onto: bool) -> Option<Morphed> {
    let dome = matches!(blend, Blend::Dome);
    let upper = if dome { &[][..] } else { upper };
    if lower.is_empty() || (!dome && upper.is_empty()) || lower.iter().chain(upper).any(|c| c.points.len() < 3) {
        return None;
    }
    let all: Vec<Contour> = lower.iter().chain(upper).copied().collect();
    let (xs, ys, step, thinnest) = axes(&all, grid)?;
    let (nx, ny) = (xs.len(), ys.len());
    if nx.saturating_mul(ny) > grid.max_nodes {
        return None;
    }
    let d_a = field(&points_of(lower), &xs, &ys);
    let h = (z1 - z0).abs();
    let k_levels = {
        let k = (h / step).ceil();
        let (lo, hi) = (3.0, grid.max_levels as f64);
        (if k < lo { lo } else if k > hi { hi } else { k }) as usize
    };
    let kf = k_levels as f64;
    let mid: Vec<f64> = (0..k_levels).map(|k| (k as f64 + 0.5) / kf).collect();
    let nn = nx * ny;
    let mut ts: Vec<f64> = Vec::with_capacity(k_levels + 2);
    let mut levels: Vec<Vec<f64>> = Vec::with_capacity(k_levels + 2);
    let r_min = |cs: &[Contour]| -> f64 {
        cs.iter().map(|c| 0.5 * (c.signed_area.abs() / std::f64::consts::PI).sqrt()).fold(f64::INFINITY, |m, r| if r < m { r } else { m })
    };
    let abs_max = |f: &[f64]| f.iter().fold(f64::NEG_INFINITY, |m, &x| if x.abs() > m { x.abs() } else { m });
    if dome {
        let r = d_a.iter().fold(f64::NEG_INFINITY, |m, &x| if x > m { x } else { m });
        if !(r > 0.0) {
            return None;
        }
        ts.push(0.2 / kf);
        ts.extend(&mid);
        for &t in &ts {
            let c = r * t * t;
            levels.push(d_a.iter().map(|&x| x - c).collect());
        }
        let close = -DOME_CLOSE_REL * r;
        levels.push(d_a.iter().map(|&x| { let y = x - r; if y < close { y } else { close } }).collect());
        ts.push(1.0);
    } else {
        let d_b = field(&points_of(upper), &xs, &ys);
        let e = |own: &[Contour], other: &[f64]| {
            let r = r_min(own);
            let a = 0.2 / kf;
            let b = 0.25 * r / (r + abs_max(other));
            if b < a { b } else { a }
        };
        let (e_lo, e_hi) = (e(lower, &d_b), e(upper, &d_a));
        ts.push(e_lo);
        ts.extend(&mid);
        ts.push(1.0 - e_hi);
        match blend {
            Blend::Linear | Blend::Dome => {
                for &t in &ts {
                    let s = 1.0 - t;
                    levels.push(d_a.iter().zip(d_b.iter()).map(|(&a, &b)| s * a + t * b).collect());
                }
            }
            Blend::Hermite { before, h_before, after, h_after } => {
                let chord: Vec<f64> = d_b.iter().zip(d_a.iter()).map(|(&b, &a)| b - a).collect();
                let slope = |far: Option<&[f64]>, near_is_a: bool, ratio: f64| -> Vec<f64> {
                    match far {
                        None => chord.clone(),
                        Some(g) => (0..nn)
                            .map(|n| {
                                let m = if near_is_a { 0.5 * (chord[n] + (d_a[n] - g[n]) * ratio) } else { 0.5 * (chord[n] + (g[n] - d_b[n]) * ratio) };
                                let dm = m - chord[n];
                                chord[n] + if dm < -h { -h } else if dm > h { h } else { dm }
                            })
                            .collect(),
                    }
                };
                let f_before = (!before.is_empty()).then(|| field(before, &xs, &ys));
                let f_after = (!after.is_empty()).then(|| field(after, &xs, &ys));
                let m_a = slope(f_before.as_deref().map(|v| v.as_slice()), true, h / h_before);
                let m_b = slope(f_after.as_deref().map(|v| v.as_slice()), false, h / h_after);
                for &t in &ts {
                    let (t2, t3) = (t * t, t * t * t);
                    let c0 = 2.0 * t3 - 3.0 * t2 + 1.0;
                    let c1 = t3 - 2.0 * t2 + t;
                    let c2 = 3.0 * t2 - 2.0 * t3;
                    let c3 = t3 - t2;
                    levels.push((0..nn).map(|n| c0 * d_a[n] + c1 * m_a[n] + c2 * d_b[n] + c3 * m_b[n]).collect());
                }
            }
        }
    }
    let nl = levels.len();
    // keep the zero set off the grid nodes: a node very close to it is moved outside
    let delta = FIELD_OFF_NODE * if thinnest < step { thinnest } else { step };
    let mut phi = vec![0.0f64; nn * nl];
    for (k, lv) in levels.iter().enumerate() {
        for (n, &x) in lv.iter().enumerate() {
            phi[n * nl + k] = if x.abs() < delta { -delta } else { x };
        }
    }
    drop(levels);
    if !phi.iter().all(|x| x.is_finite()) {
        return None;
    }
    extracted(&phi, &xs, &ys, &ts, z0, z1, lower, upper, dome, extractor, void, onto)
}

/// The part from levels made elsewhere (`toposlice.mesh.morph`'s aligned and corridor
/// variants, in numpy): `phi` the levels node by node (`(nx, ny, nl)` in C order, the level
/// fastest), sampled at `xs`, `ys` and the heights `ts` (0 at `z0`, 1 at `z1`); nodes within
/// `delta` of the zero set are moved outside, then the part is extracted, checked and placed
/// as [`morph_part`] does (operation for operation the numpy reference `numpy_extract` of
/// `tests/oracle.py`, then the turn and the move onto the contours). None when no extraction
/// has the asked topology.
#[allow(clippy::too_many_arguments)]
pub fn extract_part(mut phi: Vec<f64>, xs: &[f64], ys: &[f64], ts: &[f64], delta: f64, z0: f64, z1: f64, lower: &[Contour],
                    upper: &[Contour], dome: bool, extractor: Extractor, void: bool, onto: bool) -> Option<Morphed> {
    if phi.len() != xs.len() * ys.len() * ts.len() {
        return None;
    }
    for x in phi.iter_mut() {
        if x.abs() < delta {
            *x = -delta;
        }
    }
    let upper = if dome { &[][..] } else { upper };
    extracted(&phi, xs, ys, ts, z0, z1, lower, upper, dome, extractor, void, onto)
}

/// The extraction, check and placing shared by [`morph_part`] and [`extract_part`].
#[allow(clippy::too_many_arguments)]
fn extracted(phi: &[f64], xs: &[f64], ys: &[f64], ts: &[f64], z0: f64, z1: f64, lower: &[Contour], upper: &[Contour], dome: bool,
             extractor: Extractor, void: bool, onto: bool) -> Option<Morphed> {
    let zs: Vec<f64> = ts.iter().map(|&t| z0 + t * (z1 - z0)).collect();
    let ways: &[Extractor] = match extractor {
        Extractor::Auto => &[Extractor::Cubes, Extractor::Tetrahedra],
        Extractor::Cubes => &[Extractor::Cubes],
        Extractor::Tetrahedra => &[Extractor::Tetrahedra],
    };
    for way in ways {
        let (mut v, mut f) = match way {
            Extractor::Tetrahedra => marching_tetrahedra(phi, xs, ys, ts, FIELD_ZERO_REL),
            _ => marching_cubes(phi, xs, ys, ts, FIELD_ZERO_REL),
        };
        if f.is_empty() {
            continue;
        }
        for p in v.iter_mut() {
            p[2] = z0 + p[2] * (z1 - z0); // levels were in t
        }
        if z1 < z0 {
            // levels run downward: the map reversed the orientation
            for t in f.iter_mut() {
                t.swap(0, 2);
            }
        }
        if let Some(mut got) = checked(v, f, &zs, lower, upper, dome) {
            if void {
                for t in got.faces.iter_mut() {
                    t.swap(0, 2);
                }
            }
            if onto {
                let loops: Vec<(&[usize], &[Pt])> = got
                    .lower_loops
                    .iter()
                    .zip(lower)
                    .chain(got.upper_loops.iter().zip(upper))
                    .map(|(lp, c)| (lp.as_slice(), c.points))
                    .collect();
                got.vertices = onto_contours(&got.vertices, &got.faces, &loops);
            }
            return Some(got);
        }
    }
    None
}

/// The part with its loops matched to the contours, or None when its topology is not the one
/// asked (`_checked` of `tests/oracle.py`, its numpy reference).
fn checked(mut v: Vec<V3>, mut f: Vec<[usize; 3]>, zs: &[f64], lower: &[Contour], upper: &[Contour], dome: bool) -> Option<Morphed> {
    // the grid may cut a thin tip off as a separate small piece: keep the largest piece when
    // the others are small
    let n = f.iter().flatten().copied().max().map_or(0, |m| m + 1);
    let mut uf = UnionFind::new(n);
    for t in &f {
        uf.union(t[0], t[1]);
        uf.union(t[1], t[2]);
    }
    let label = uf.labels();
    let mut counts: Vec<(usize, usize)> = Vec::new(); // (label, faces), by label ascending
    {
        let mut per = rustc_hash::FxHashMap::<usize, usize>::default();
        for t in &f {
            *per.entry(label[t[0]]).or_insert(0) += 1;
        }
        counts.extend(per);
        counts.sort_unstable();
    }
    if counts.len() > 1 {
        let (best, most) = counts.iter().fold((usize::MAX, 0usize), |(b, m), &(l, c)| if c > m { (l, c) } else { (b, m) });
        if (most as f64) < 0.9 * f.len() as f64 {
            return None;
        }
        f.retain(|t| label[t[0]] == best);
        let mut remap = vec![usize::MAX; v.len()];
        for t in &f {
            for &x in t {
                remap[x] = 0;
            }
        }
        let mut w = Vec::new();
        for (x, r) in remap.iter_mut().enumerate() {
            if *r == 0 {
                *r = w.len();
                w.push(v[x]);
            }
        }
        for t in f.iter_mut() {
            *t = t.map(|x| remap[x]);
        }
        v = w;
    }
    let loops = boundary_loops(&f)?;
    let (zb, zt) = (zs[0], zs[zs.len() - 1]);
    let tol = LEVEL_REL * 1.0f64.max(zb.abs()).max(zt.abs());
    let bottom: Vec<&Vec<usize>> = loops.iter().filter(|lp| (v[lp[0]][2] - zb).abs() <= tol).collect();
    let top: Vec<&Vec<usize>> = if dome { Vec::new() } else { loops.iter().filter(|lp| (v[lp[0]][2] - zt).abs() <= tol).collect() };
    if bottom.len() + top.len() != loops.len() {
        return None;
    }
    let xy = |lp: &[usize]| -> Vec<Pt> { lp.iter().map(|&x| [v[x][0], v[x][1]]).collect() };
    // one loop per contour (the longest near it); the other loops near a contour are slivers
    // of a thin tip that the grid cut apart, capped (a sliver is small: a loop of a fifth of
    // its contour's length or more refuses the morph)
    let assign = |lps: &[&Vec<usize>], cs: &[Contour]| -> Option<(Vec<Vec<usize>>, Vec<Vec<usize>>)> {
        let mut near: Vec<Vec<&Vec<usize>>> = vec![Vec::new(); cs.len()];
        for lp in lps {
            let pts = xy(lp);
            let stride = (pts.len() / 16).max(1);
            let sample: Vec<Pt> = pts.iter().step_by(stride).copied().collect();
            let mut best = (f64::INFINITY, 0usize);
            for (k, c) in cs.iter().enumerate() {
                let d: Vec<f64> = nearest_on_polygon(&sample, c.points).into_iter().map(|(_, d)| d).collect();
                let mean = pairwise_sum(&d) / d.len() as f64;
                if k == 0 || mean < best.0 {
                    best = (mean, k);
                }
            }
            near[best.1].push(lp);
        }
        if near.iter().any(|g| g.is_empty()) {
            return None;
        }
        let (mut keep, mut extra) = (Vec::new(), Vec::new());
        for (group, c) in near.iter_mut().zip(cs) {
            group.sort_by(|a, b| b.len().cmp(&a.len())); // stable: the first of equal lengths
            keep.push(group[0].clone());
            let limit = 0.2 * perimeter(c.points);
            for lp in &group[1..] {
                if perimeter(&xy(lp)) > limit {
                    return None;
                }
            }
            extra.extend(group[1..].iter().map(|lp| (*lp).clone()));
        }
        Some((keep, extra))
    };
    let (lb, xb) = assign(&bottom, lower)?;
    let (ub, xt) = if upper.is_empty() { (Vec::new(), Vec::new()) } else { assign(&top, upper)? };
    // a fan to the loop's centroid caps each sliver, using the loop's edges the other way round
    for lp in xb.iter().chain(&xt) {
        let c = v.len();
        let mut s = [0.0f64; 3];
        for &x in lp {
            for d in 0..3 {
                s[d] += v[x][d];
            }
        }
        let k = lp.len() as f64;
        v.push([s[0] / k, s[1] / k, s[2] / k]);
        let m = lp.len();
        f.extend((0..m).map(|j| [lp[(j + 1) % m], lp[j], c]));
    }
    let (chi, _) = euler_characteristic(&f);
    if chi != 2 - (lower.len() + upper.len()) as i64 {
        return None;
    }
    Some(Morphed { vertices: v, faces: f, lower_loops: lb, upper_loops: ub })
}

/// Each loop's vertices (`(vertex ids, contour)`) moved to their nearest contour points in x
/// and y, except where that would turn a face of the part over (a loop vertex next to a
/// nearly flat face at the slice): those vertices stay (`parts._onto_contours`).
pub fn onto_contours(v: &[V3], f: &[[usize; 3]], loops: &[(&[usize], &[Pt])]) -> Vec<V3> {
    let mut out = v.to_vec();
    let mut is_moved = vec![false; v.len()];
    let mut any = false;
    for (lp, c) in loops {
        let pts: Vec<Pt> = lp.iter().map(|&x| [v[x][0], v[x][1]]).collect();
        for (&x, (q, _)) in lp.iter().zip(nearest_on_polygon(&pts, c)) {
            out[x][0] = q[0];
            out[x][1] = q[1];
            is_moved[x] = true;
            any = true;
        }
    }
    if !any {
        return out;
    }
    let inc: Vec<[usize; 3]> = f.iter().filter(|t| t.iter().any(|&x| is_moved[x])).copied().collect();
    let normal = |p: &[V3], t: &[usize; 3]| -> V3 {
        let (a, b, c) = (p[t[0]], p[t[1]], p[t[2]]);
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]]
    };
    let sum3 = |a: V3| ((0.0 + a[0]) + a[1]) + a[2];
    let n0: Vec<V3> = inc.iter().map(|t| normal(v, t)).collect();
    let len0: Vec<f64> = n0.iter().map(|n| sum3([n[0] * n[0], n[1] * n[1], n[2] * n[2]]).sqrt()).collect();
    for _ in 0..8 {
        let mut back: Vec<usize> = Vec::new();
        let mut turned_any = false;
        for ((t, a), &la) in inc.iter().zip(&n0).zip(&len0) {
            let b = normal(&out, t);
            let dot = sum3([a[0] * b[0], a[1] * b[1], a[2] * b[2]]);
            let lb = sum3([b[0] * b[0], b[1] * b[1], b[2] * b[2]]).sqrt();
            if dot <= 0.2 * la * lb {
                turned_any = true;
                back.extend(t.iter().copied().filter(|&x| is_moved[x]));
            }
        }
        if !turned_any || back.is_empty() {
            break;
        }
        for x in back {
            out[x] = v[x];
            is_moved[x] = false;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(n: usize, r: f64, cx: f64, cy: f64) -> Vec<Pt> {
        (0..n)
            .map(|k| {
                let t = k as f64 / n as f64 * std::f64::consts::TAU;
                [cx + r * t.cos(), cy + r * t.sin()]
            })
            .collect()
    }

    fn contour(p: &[Pt]) -> Contour<'_> {
        Contour { points: p, signed_area: crate::geometry::signed_area(p) }
    }

    #[test]
    fn pairwise_sum_is_numpys_order() {
        // eight partial sums: 1e16 meets -1e16 in its own lane, the ones are kept (numpy's
        // np.sum gives 7.0 here; a running sum loses every one of them against 1e16)
        let mut a = vec![1e16, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, -1e16];
        a.extend([0.0; 7]);
        assert_eq!(pairwise_sum(&a), 7.0);
        assert_eq!(a.iter().fold(0.0, |s, x| s + x), 0.0);
        // fewer than eight: in order
        assert_eq!(pairwise_sum(&[1e16, 1.0, -1e16]), 0.0);
        assert_eq!(pairwise_sum(&[]), 0.0);
        // past 128: split in two at a multiple of eight, each half summed alone
        let b: Vec<f64> = (0..300).map(|k| (k as f64).sin() * 1e3).collect();
        let (h, _) = b.split_at(144);
        assert_eq!(pairwise_sum(&b), pairwise_sum(h) + pairwise_sum(&b[144..]));
    }

    #[test]
    fn arange_and_linspace_as_numpy() {
        assert_eq!(arange(0.0, 1.0, 0.25), vec![0.0, 0.25, 0.5, 0.75]);
        assert!(arange(1.0, 0.0, 0.25).is_empty());
        assert_eq!(linspace(0.0, 1.0, 5), vec![0.0, 0.25, 0.5, 0.75, 1.0]);
        assert_eq!(linspace(2.0, 2.0, 5), vec![2.0; 5]);
    }

    #[test]
    fn a_dome_is_a_disc_closing_over_its_contour() {
        let c = circle(40, 5.0, 1.0, -2.0);
        let got = morph_part(&[contour(&c)], &[], 0.0, 3.0, Blend::Dome, Extractor::Auto, &Grid::default(), false, true).unwrap();
        assert_eq!(got.lower_loops.len(), 1);
        assert!(got.upper_loops.is_empty());
        assert_eq!(euler_characteristic(&got.faces).0, 1);
        let zmax = got.vertices.iter().map(|p| p[2]).fold(f64::NEG_INFINITY, f64::max);
        assert!(zmax > 2.0 && zmax <= 3.0 + 1e-9, "apex at {zmax}");
        // the loop lies on the contour (moved onto it) at the first level, near z0
        for &x in &got.lower_loops[0] {
            let p = got.vertices[x];
            let r = ((p[0] - 1.0).powi(2) + (p[1] + 2.0).powi(2)).sqrt();
            assert!(r <= 5.0 + 1e-9 && r > 4.9, "loop vertex at radius {r}");
            assert!(p[2] > 0.0 && p[2] < 0.2);
        }
        // downward: the same closed surface below, still outward
        let down = morph_part(&[contour(&c)], &[], 0.0, -3.0, Blend::Dome, Extractor::Cubes, &Grid::default(), false, false).unwrap();
        assert!(down.vertices.iter().all(|p| p[2] <= 0.0));
    }

    #[test]
    fn a_junction_joins_two_contours_into_one() {
        let a = circle(30, 2.0, -3.0, 0.0);
        let b = circle(30, 2.0, 3.0, 0.0);
        let u = circle(48, 5.0, 0.0, 0.0);
        let lower = [contour(&a), contour(&b)];
        let upper = [contour(&u)];
        for blend in [Blend::Linear, Blend::Hermite { before: &[], h_before: 1.0, after: &[], h_after: 1.0 }] {
            let got = morph_part(&lower, &upper, 0.0, 4.0, blend, Extractor::Auto, &Grid::default(), false, true).unwrap();
            assert_eq!((got.lower_loops.len(), got.upper_loops.len()), (2, 1));
            assert_eq!(euler_characteristic(&got.faces).0, 2 - 3);
            // each lower loop next to its own contour
            for (lp, cx) in got.lower_loops.iter().zip([-3.0, 3.0]) {
                let mx = lp.iter().map(|&x| got.vertices[x][0]).sum::<f64>() / lp.len() as f64;
                assert!((mx - cx).abs() < 0.5);
            }
        }
        // the Hermite blend with the chord's slopes is the straight morph
        let lin = morph_part(&lower, &upper, 0.0, 4.0, Blend::Linear, Extractor::Cubes, &Grid::default(), false, false).unwrap();
        let her = morph_part(&lower, &upper, 0.0, 4.0, Blend::Hermite { before: &[], h_before: 1.0, after: &[], h_after: 1.0 },
                             Extractor::Cubes, &Grid::default(), false, false).unwrap();
        assert_eq!(lin.faces.len(), her.faces.len());
    }

    #[test]
    fn degenerate_input_gives_no_part() {
        let line: Vec<Pt> = vec![[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]];
        assert!(morph_part(&[contour(&line)], &[], 0.0, 1.0, Blend::Dome, Extractor::Auto, &Grid::default(), false, false).is_none());
        let nan: Vec<Pt> = vec![[0.0, 0.0], [f64::NAN, 0.0], [0.0, 1.0]];
        assert!(morph_part(&[contour(&nan)], &[], 0.0, 1.0, Blend::Dome, Extractor::Auto, &Grid::default(), false, false).is_none());
        let tiny = Grid { resolution: 64, max_levels: 10, max_nodes: 10 };
        let c = circle(20, 1.0, 0.0, 0.0);
        assert!(morph_part(&[contour(&c)], &[], 0.0, 1.0, Blend::Dome, Extractor::Auto, &tiny, false, false).is_none());
    }
}
