//! Optimal tiling of the band between two contours (Fuchs, Kedem and Uselton 1977).
//!
//! A tiling of contours `P` (m vertices, at height `zp`) and `Q` (n vertices, at `zq`) is a
//! closed strip of m + n triangles, each made of one contour edge and two *spans* (segments
//! joining a vertex of P to a vertex of Q), every contour edge used once. It is a monotone
//! path in the toroidal grid of spans: from span (P_i, Q_t) either P advances (triangle
//! P_i P_{i+1} Q_t) or Q advances (triangle P_i Q_t Q_{t+1}). The cost of a tiling is the sum
//! of the areas of its triangles in 3D (a minimal-area band); the optimum is found exactly:
//! every tiling uses a span from P_0, optimal paths from different starts on Q never cross, so
//! a divide and conquer over the start restricts each shortest-path search to the strip
//! between two computed paths, in O(m n log n). A range of starts is dropped when the
//! cheapest path of its strip with free ends (a lower bound for all of them) is no better
//! than the best tiling found, and the strip of least bound is split first: in practice a
//! few strips are searched, not log n levels.

use crate::geometry::Pt;

use std::cell::RefCell;

thread_local! {
    /// Buffers of earlier tilings on this thread, reused: a band of two contours of a few
    /// hundred points each needs a few megabytes, and fresh pages cost a fault each.
    static SPARE_F64: RefCell<Vec<Vec<f64>>> = const { RefCell::new(Vec::new()) };
}

/// How many buffers a thread keeps.
const SPARE_BUFFERS: usize = 4;

/// How many rows of a search are computed together (see `Grid::rows_together`).
const ROWS_AT_ONCE: usize = 4;

/// A buffer of `len` values from the spare ones (their capacity kept), its contents whatever
/// they were: every entry read is written first.
fn take_stale(spare: &'static std::thread::LocalKey<RefCell<Vec<Vec<f64>>>>, len: usize) -> Vec<f64> {
    match spare.with(|s| s.borrow_mut().pop()) {
        Some(mut v) => {
            v.resize(len, 0.0);
            v
        }
        None => vec![0.0; len],
    }
}

fn give<T>(spare: &'static std::thread::LocalKey<RefCell<Vec<Vec<T>>>>, v: Vec<T>) {
    if v.capacity() > 0 {
        spare.with(|s| {
            let mut s = s.borrow_mut();
            if s.len() < SPARE_BUFFERS {
                s.push(v);
            }
        });
    }
}

/// The smaller of two costs (finite, never -0: sums of areas), without `f64::min`'s handling of
/// NaN, which lengthens the row scan's chain of dependent steps.
#[inline(always)]
fn least(x: f64, y: f64) -> f64 {
    if y < x { y } else { x }
}

fn tri_area(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> f64 {
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let w = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    0.5 * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt()
}

struct Grid<'a> {
    p: &'a [[f64; 3]],
    q: &'a [[f64; 3]],
    /// The two step costs of every span `(i, t)` the paths use (`i <= m`, `t <= 2 n`), at
    /// `i * stride + t`, computed once (the divide and conquer visits each span about log n
    /// times) and laid out unrolled (row m is row 0, column n + t is column t), so that no
    /// index wraps; empty for very large pairs.
    cost_p: Vec<f64>,
    cost_q: Vec<f64>,
    stride: usize,
}

/// One row of the step costs: P's edge `a b` against Q's points `q0[.][t]` and, shifted by
/// one, `q1[.][t]` (by coordinate).
struct CostRow<'r> {
    a: [f64; 3],
    b: [f64; 3],
    q0: [&'r [f64]; 3],
    q1: [&'r [f64]; 3],
}

impl CostRow<'_> {
    /// `rp[t] = tri_area(a, b, q[t])`, `rq[t] = tri_area(a, q[t], q[t + 1])`, [`tri_area`]'s
    /// arithmetic operation for operation (straight loops over arrays, which the compiler runs
    /// several spans at a time).
    #[inline(always)]
    fn fill(&self, rp: &mut [f64], rq: &mut [f64]) {
        let (a, b) = (self.a, self.b);
        let n = rp.len();
        let ([x0, y0, z0], [x1, y1, z1]) = (self.q0.map(|c| &c[..n]), self.q1.map(|c| &c[..n]));
        let rq = &mut rq[..n];
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        for t in 0..n {
            let v = [x0[t] - a[0], y0[t] - a[1], z0[t] - a[2]];
            let w = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
            rp[t] = 0.5 * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
            let v2 = [x1[t] - a[0], y1[t] - a[1], z1[t] - a[2]];
            let w2 = [v[1] * v2[2] - v[2] * v2[1], v[2] * v2[0] - v[0] * v2[2], v[0] * v2[1] - v[1] * v2[0]];
            rq[t] = 0.5 * (w2[0] * w2[0] + w2[1] * w2[1] + w2[2] * w2[2]).sqrt();
        }
    }

    /// [`CostRow::fill`] compiled for AVX2 (four spans at once; the same IEEE operations, so
    /// the same values: no fused multiply-add is enabled).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn fill_avx2(&self, rp: &mut [f64], rq: &mut [f64]) {
        self.fill(rp, rq)
    }
}

impl<'a> Grid<'a> {
    fn new(p: &'a [[f64; 3]], q: &'a [[f64; 3]]) -> Self {
        let (m, n) = (p.len(), q.len());
        let stride = 2 * n + 1;
        let mut g = Grid { p, q, cost_p: Vec::new(), cost_q: Vec::new(), stride };
        if m * n <= 4_000_000 {
            // (every entry is written: the buffers are filled row by row, not cleared first)
            let mut cp = take_stale(&SPARE_F64, 0);
            let mut cq = take_stale(&SPARE_F64, 0);
            cp.reserve((m + 1) * stride);
            cq.reserve((m + 1) * stride);
            let (mut rp, mut rq) = (vec![0.0f64; n], vec![0.0f64; n]);
            // Q by coordinate, closed (q[n] = q[0]): the rows below are straight loops over
            // arrays, which the compiler runs several spans at a time ([`tri_area`]'s
            // arithmetic, operation for operation)
            let coord = |k: usize| -> Vec<f64> { (0..=n).map(|t| q[t % n][k]).collect() };
            let (qx, qy, qz) = (coord(0), coord(1), coord(2));
            let (x0, y0, z0) = (&qx[..n], &qy[..n], &qz[..n]);
            let (x1, y1, z1) = (&qx[1..=n], &qy[1..=n], &qz[1..=n]);
            #[cfg(target_arch = "x86_64")]
            let avx2 = std::arch::is_x86_feature_detected!("avx2");
            for i in 0..m {
                let (a, b) = (p[i], p[(i + 1) % m]);
                let row = CostRow { a, b, q0: [x0, y0, z0], q1: [x1, y1, z1] };
                #[cfg(target_arch = "x86_64")]
                if avx2 {
                    // SAFETY: the CPU has AVX2 (checked above)
                    unsafe { row.fill_avx2(&mut rp, &mut rq) }
                } else {
                    row.fill(&mut rp, &mut rq)
                }
                #[cfg(not(target_arch = "x86_64"))]
                row.fill(&mut rp, &mut rq);
                for (c, r) in [(&mut cp, &rp), (&mut cq, &rq)] {
                    c.extend_from_slice(r);
                    c.extend_from_slice(r);
                    c.push(r[0]);
                }
            }
            cp.extend_from_within(0..stride);
            cq.extend_from_within(0..stride);
            g.cost_p = cp;
            g.cost_q = cq;
        }
        g
    }
    fn pp(&self, i: usize) -> [f64; 3] {
        self.p[i % self.p.len()]
    }
    fn qq(&self, t: usize) -> [f64; 3] {
        self.q[t % self.q.len()]
    }
    /// Cost of advancing on P from span (i, t).
    #[inline]
    fn step_p(&self, i: usize, t: usize) -> f64 {
        if self.cost_p.is_empty() {
            return tri_area(self.pp(i), self.pp(i + 1), self.qq(t));
        }
        self.cost_p[self.at(i, t)]
    }
    /// The index of span `(i, t)` in the step costs (`i <= m` and `t <= 2 n` directly, others
    /// reduced modulo m and n).
    #[inline]
    fn at(&self, i: usize, t: usize) -> usize {
        let (m, n) = (self.p.len(), self.q.len());
        if i <= m && t <= 2 * n {
            return i * self.stride + t;
        }
        (i % m) * self.stride + t % n
    }
    /// Cost of advancing on Q from span (i, t).
    #[inline]
    fn step_q(&self, i: usize, t: usize) -> f64 {
        if self.cost_q.is_empty() {
            return tri_area(self.pp(i), self.qq(t), self.qq(t + 1));
        }
        self.cost_q[self.at(i, t)]
    }

    /// Rows `i0 ..` (`i0 > 0`, at most [`ROWS_AT_ONCE`] of them) of a search whose cells are
    /// kept in `buf` as `cells` says, each cell the cheaper of a Q step from the left (none at
    /// a row's first cell) and a P step from the row below, the left on a tie, as a one-row
    /// scan computes it, operation for operation. The rows go column by column together:
    /// each row's chain of dependent steps runs beside the others' instead of after them.
    fn rows_together(&self, i0: usize, count: usize, cells: &Cells, buf: &mut [f64]) {
        if self.cost_p.is_empty() {
            let (fp, fq) = (|i: usize, t: usize| self.step_p(i, t), |i: usize, t: usize| self.step_q(i, t));
            return rows_k_any(i0, count, cells, buf, fp, fq, None);
        }
        let (cp, cq, w) = (&self.cost_p[..], &self.cost_q[..], self.stride);
        // (spans stay within columns 0 ..= 2 n, where the tables need no reduction)
        let (fp, fq) = (|i: usize, t: usize| cp[i * w + t], |i: usize, t: usize| cq[i * w + t]);
        rows_k_any(i0, count, cells, buf, fp, fq, Some((cp, cq, w)))
    }

    /// Shortest path from (0, j) to (m, j + n), within per-row column bounds [lo_i, hi_i]
    /// (absolute columns). Returns (cost, per-row column intervals of the path, moves).
    fn path(&self, j: usize, lo: &[usize], hi: &[usize]) -> (f64, Vec<(usize, usize)>, Vec<bool>) {
        let (m, n) = (self.p.len(), self.q.len());

        let inf = f64::INFINITY;
        if j < lo[0] || j > hi[0] {
            return (inf, Vec::new(), Vec::new());
        }
        // the columns each row searches (row 0 from the start on)
        let cells = Cells::new((0..=m).map(|i| (lo[i].max(if i == 0 { j } else { 0 }), hi[i].min(j + n))));
        let mut dist = take_stale(&SPARE_F64, cells.len());
        {
            // row 0: Q steps from the start
            let row = &mut dist[cells.off[0]..cells.off[1]];
            let mut left = 0.0;
            row[0] = left;
            for (x, t) in row[1..].iter_mut().zip(j..) {
                left += self.step_q(0, t);
                *x = left;
            }
        }
        for i0 in (1..=m).step_by(ROWS_AT_ONCE) {
            self.rows_together(i0, (m + 1 - i0).min(ROWS_AT_ONCE), &cells, &mut dist);
        }
        let end = j + n;
        let at = |i: usize, t: usize| cells.get(&dist, i, t);
        let cost = at(m, end);
        if !cost.is_finite() {
            give(&SPARE_F64, dist);
            return (inf, Vec::new(), Vec::new());
        }
        // trace back: a cell was reached from below where that costs strictly less than from
        // the left (as the scan chose)
        let mut rows = vec![(usize::MAX, 0usize); m + 1];
        let mut moves = Vec::with_capacity(m + n);
        let (mut i, mut t) = (m, end);
        loop {
            let r = &mut rows[i];
            r.0 = r.0.min(t);
            r.1 = r.1.max(t);
            if i == 0 && t == j {
                break;
            }
            let from_left = if t > cells.a[i] { at(i, t - 1) + self.step_q(i, t - 1) } else { inf };
            let from_below = if i > 0 && cells.has(i - 1, t) { at(i - 1, t) + self.step_p(i - 1, t) } else { inf };
            if from_below < from_left {
                moves.push(true);
                i -= 1;
            } else {
                moves.push(false);
                t -= 1;
            }
        }
        give(&SPARE_F64, dist);
        moves.reverse();
        (cost, rows, moves)
    }

    /// The cheapest path within the strip (per-row columns `lo..=hi`) from any (0, s) to any
    /// (m, s' + n) with s, s' in `s_lo..=s_hi`: a lower bound on the closed paths (s' = s)
    /// of those starts.
    fn open_bound(&self, s_lo: usize, s_hi: usize, lo: &[usize], hi: &[usize]) -> f64 {
        let (m, n) = (self.p.len(), self.q.len());

        let inf = f64::INFINITY;
        if (0..=m).any(|i| lo[i] > hi[i]) {
            return inf;
        }
        let cells = Cells::new((0..=m).map(|i| (lo[i], hi[i])));
        let mut dist = take_stale(&SPARE_F64, cells.len());
        {
            // row 0: free starts, then Q steps
            let row = &mut dist[cells.off[0]..cells.off[1]];
            let mut left = inf;
            for (x, t) in row.iter_mut().zip(lo[0]..) {
                let start = if t >= s_lo && t <= s_hi { 0.0 } else { inf };
                left = if t == lo[0] { start } else { least(left + self.step_q(0, t - 1), start) };
                *x = left;
            }
        }
        for i0 in (1..=m).step_by(ROWS_AT_ONCE) {
            self.rows_together(i0, (m + 1 - i0).min(ROWS_AT_ONCE), &cells, &mut dist);
        }
        let out = (s_lo + n..=s_hi + n).map(|t| cells.get(&dist, m, t)).fold(inf, f64::min);
        give(&SPARE_F64, dist);
        out
    }
}

/// Where the cells of a search are kept: row `i`'s columns `a[i] ..= b[i]` (none when
/// `a[i] > b[i]`) at `off[i] ..` of one flat buffer; a cell outside them is not reached.
struct Cells {
    a: Vec<usize>,
    b: Vec<usize>,
    off: Vec<usize>,
}

impl Cells {
    fn new(spans: impl Iterator<Item = (usize, usize)>) -> Self {
        let (mut a, mut b, mut off) = (Vec::new(), Vec::new(), vec![0usize]);
        for (x, y) in spans {
            a.push(x);
            b.push(y);
            off.push(off[off.len() - 1] + (y + 1).saturating_sub(x));
        }
        Cells { a, b, off }
    }
    fn len(&self) -> usize {
        self.off[self.off.len() - 1]
    }
    #[inline]
    fn has(&self, i: usize, t: usize) -> bool {
        t >= self.a[i] && t <= self.b[i]
    }
    /// The cost of reaching cell `(i, t)` (infinite when it is not a cell).
    #[inline]
    fn get(&self, buf: &[f64], i: usize, t: usize) -> f64 {
        if self.has(i, t) { buf[self.off[i] + t - self.a[i]] } else { f64::INFINITY }
    }
}

/// [`Grid::rows_together`] for `count` rows, with the step costs `fp(i, t)` (a P step from
/// cell `(i, t)`) and `fq(i, t)` (a Q step).
#[inline(always)]
fn rows_k_any(i0: usize, count: usize, cells: &Cells, buf: &mut [f64], fp: impl Fn(usize, usize) -> f64,
              fq: impl Fn(usize, usize) -> f64, tables: Option<(&[f64], &[f64], usize)>) {
    match count {
        0 => {}
        1 => rows_k::<1>(i0, cells, buf, &fp, &fq, tables),
        2 => rows_k::<2>(i0, cells, buf, &fp, &fq, tables),
        3 => rows_k::<3>(i0, cells, buf, &fp, &fq, tables),
        _ => rows_k::<ROWS_AT_ONCE>(i0, cells, buf, &fp, &fq, tables),
    }
}

#[inline(always)]
fn rows_k<const K: usize>(i0: usize, cells: &Cells, buf: &mut [f64], fp: &impl Fn(usize, usize) -> f64,
                          fq: &impl Fn(usize, usize) -> f64, tables: Option<(&[f64], &[f64], usize)>) {
    let inf = f64::INFINITY;
    let (head, tail) = buf.split_at_mut(cells.off[i0]);
    let below = &head[cells.off[i0 - 1]..];
    let (pa, pb) = (cells.a[i0 - 1], cells.b[i0 - 1]);
    let base = cells.off[i0];
    // per row: its cells a ..= b, and where column t is kept in `tail` (wrapping: t >= a)
    let (mut a, mut b, mut store) = ([0usize; K], [0usize; K], [0usize; K]);
    let (mut first, mut last) = (usize::MAX, 0usize);
    for k in 0..K {
        let i = i0 + k;
        (a[k], b[k]) = (cells.a[i], cells.b[i]);
        store[k] = (cells.off[i] - base).wrapping_sub(a[k]);
        if a[k] <= b[k] {
            first = first.min(a[k]);
            last = last.max(b[k]);
        }
    }
    if first > last {
        return;
    }
    let mut x = [inf; K];
    // the columns where every row has a cell (after each row's first), without the checks
    let (mid_lo, mid_hi) = ((0..K).map(|k| a[k] + 1).max().unwrap_or(0), (0..K).map(|k| b[k]).min().unwrap_or(0));
    let mut t = first;
    while t <= last {
        if t == mid_lo && mid_lo <= mid_hi && K == ROWS_AT_ONCE {
            if let Some((cp, cq, w)) = tables {
                let len = mid_hi + 1 - mid_lo;
                let und: Vec<f64>;
                let und: &[f64] = if mid_lo >= pa && mid_hi <= pb {
                    &below[mid_lo - pa..=mid_hi - pa]
                } else {
                    und = (mid_lo..=mid_hi).map(|u| if u >= pa && u <= pb { below[u - pa] } else { inf }).collect();
                    &und
                };
                let ps: [&[f64]; K] = std::array::from_fn(|k| &cp[(i0 + k - 1) * w + mid_lo..][..len]);
                let qs: [&[f64]; K] = std::array::from_fn(|k| &cq[(i0 + k) * w + mid_lo - 1..][..len]);
                // the rows' cells in `tail`, in order
                let rs: [&mut [f64]; K] = {
                    let mut rest: &mut [f64] = &mut tail[store[0].wrapping_add(mid_lo)..];
                    let mut out: [&mut [f64]; K] = std::array::from_fn(|_| &mut [][..]);
                    for k in 0..K {
                        let gap = if k + 1 < K { store[k + 1].wrapping_add(mid_lo) - store[k].wrapping_add(mid_lo) } else { len };
                        let (row, more) = std::mem::take(&mut rest).split_at_mut(gap);
                        out[k] = &mut row[..len];
                        rest = more;
                    }
                    out
                };
                let und = &und[..len];
                let mut xs = x;
                for u in 0..len {
                    let mut under = und[u];
                    for k in 0..K {
                        let v = least(xs[k] + qs[k][u], under + ps[k][u]);
                        rs[k][u] = v;
                        xs[k] = v;
                        under = v;
                    }
                }
                x = xs;
                t += len;
                continue;
            }
        }
        // the cost of the cell below this row's (the row under the first is kept already)
        let mut under = if t >= pa && t <= pb { below[t - pa] } else { inf };
        for k in 0..K {
            if t < a[k] || t > b[k] {
                x[k] = inf;
                under = inf;
                continue;
            }
            let i = i0 + k;
            let up = under + fp(i - 1, t);
            let left = if t == a[k] { inf } else { x[k] + fq(i, t - 1) };
            let v = least(left, up);
            tail[store[k].wrapping_add(t)] = v;
            x[k] = v;
            under = v;
        }
        t += 1;
    }
}

impl Drop for Grid<'_> {
    fn drop(&mut self) {
        give(&SPARE_F64, std::mem::take(&mut self.cost_p));
        give(&SPARE_F64, std::mem::take(&mut self.cost_q));
    }
}

/// A path is a valid tiling unless all its Q steps lie in one row or all its P steps in one
/// column: those paths use a span twice (a fan of one vertex around the whole other contour),
/// which makes an edge of the surface shared by four triangles.
pub fn is_valid_path(moves: &[bool]) -> bool {
    let (mut rows_q, mut cols_p) = (std::collections::BTreeSet::new(), std::collections::BTreeSet::new());
    let (mut i, mut t) = (0usize, 0usize);
    for &p in moves {
        if p {
            cols_p.insert(t);
            i += 1;
        } else {
            rows_q.insert(i);
            t += 1;
        }
    }
    rows_q.len() >= 2 && cols_p.len() >= 2
}

/// The best valid path from (0, j): a dynamic programme whose state also records in how many
/// rows Q steps and in how many columns P steps have been taken (none, only the current one,
/// only one earlier one, several), so that the degenerate fans are excluded exactly.
fn best_valid_from(g: &Grid, j: usize) -> (f64, Vec<bool>) {
    let (m, n) = (g.p.len(), g.q.len());
    // state index: i, k (column offset 0..=n), q in 0..4, p in 0..4
    const NONE: u8 = 0;
    const CUR: u8 = 1;
    const EARLIER: u8 = 2;
    const MANY: u8 = 3;
    let idx = |i: usize, k: usize, q: u8, p: u8| ((i * (n + 1) + k) * 4 + q as usize) * 4 + p as usize;
    let size = (m + 1) * (n + 1) * 16;
    let mut dist = vec![f64::INFINITY; size];
    let mut back: Vec<u32> = vec![u32::MAX; size];
    dist[idx(0, 0, NONE, NONE)] = 0.0;
    for i in 0..=m {
        for k in 0..=n {
            for q in 0..4u8 {
                for p in 0..4u8 {
                    let here = idx(i, k, q, p);
                    let d = dist[here];
                    if !d.is_finite() {
                        continue;
                    }
                    // P step: a P step in the current column; Q steps of this row become "earlier"
                    if i < m {
                        let nq = match q { CUR => EARLIER, x => x };
                        let np = match p { NONE => CUR, CUR => CUR, EARLIER => MANY, x => x };
                        let to = idx(i + 1, k, nq, np);
                        let c = d + g.step_p(i, j + k);
                        if c < dist[to] {
                            dist[to] = c;
                            back[to] = here as u32;
                        }
                    }
                    // Q step: a Q step in the current row; P steps of this column become "earlier"
                    if k < n {
                        let nq = match q { NONE => CUR, CUR => CUR, EARLIER => MANY, x => x };
                        let np = match p { CUR => EARLIER, x => x };
                        let to = idx(i, k + 1, nq, np);
                        let c = d + g.step_q(i, j + k);
                        if c < dist[to] {
                            dist[to] = c;
                            back[to] = here as u32;
                        }
                    }
                }
            }
        }
    }
    // valid end states: Q steps in two or more rows and P steps in two or more columns
    let mut best = (f64::INFINITY, usize::MAX);
    let e = idx(m, n, MANY, MANY);
    if dist[e] < best.0 {
        best = (dist[e], e);
    }
    if best.1 == usize::MAX {
        return (f64::INFINITY, Vec::new());
    }
    let mut moves = Vec::with_capacity(m + n);
    let mut cur = best.1;
    while back[cur] != u32::MAX {
        let prev = back[cur] as usize;
        // a P step changes i (the slowest index), a Q step changes k
        let (ci, pi) = (cur / ((n + 1) * 16), prev / ((n + 1) * 16));
        moves.push(ci != pi);
        cur = prev;
    }
    moves.reverse();
    (best.0, moves)
}

/// The optimal tiling: returns (cost, start column j on Q, moves) where `moves[k]` is true for
/// a step on P. Both contours need at least 3 vertices.
pub fn optimal_tiling(p: &[Pt], zp: f64, q: &[Pt], zq: f64) -> (f64, usize, Vec<bool>) {
    let p3: Vec<[f64; 3]> = p.iter().map(|v| [v[0], v[1], zp]).collect();
    let q3: Vec<[f64; 3]> = q.iter().map(|v| [v[0], v[1], zq]).collect();
    optimal_tiling_3d(&p3, &q3)
}

/// As [`optimal_tiling`] for two closed polylines in 3D (composite contours whose bridge
/// points lie above their slice).
pub fn optimal_tiling_3d(p: &[[f64; 3]], q: &[[f64; 3]]) -> (f64, usize, Vec<bool>) {
    let fast = optimal_tiling_unchecked(p, q);
    if is_valid_path(&fast.2) {
        return fast;
    }
    // The unconstrained optimum is a degenerate fan: the exact valid optimum over every start
    // (O(m n^2)); for very large pairs only the starts near the fan's are searched.
    let g = Grid::new(p, q);
    let (m, n) = (p.len(), q.len());
    let starts: Vec<usize> = if (m * n * n) as f64 <= 2.5e7 {
        (0..n).collect()
    } else {
        (0..17).map(|d| (fast.1 + n + d - 8) % n).collect()
    };
    let mut best = (f64::INFINITY, 0usize, Vec::new());
    for j in starts {
        let (c, mv) = best_valid_from(&g, j);
        if c < best.0 {
            best = (c, j, mv);
        }
    }
    best
}

/// A strip of the divide and conquer: the starts strictly between `ja` and `jb`, bounded by
/// their paths' rows `ra` and `rb`, with the per-row column bounds `lo`, `hi` they give.
type Strip = (usize, Vec<(usize, usize)>, usize, Vec<(usize, usize)>, Vec<usize>, Vec<usize>);

/// The minimal-area path over every start, degenerate fans included (see [`is_valid_path`]).
fn optimal_tiling_unchecked(p: &[[f64; 3]], q: &[[f64; 3]]) -> (f64, usize, Vec<bool>) {
    let (m, n) = (p.len(), q.len());
    let g = Grid::new(p, q);
    let full_lo = vec![0usize; m + 1];
    let full_hi = vec![2 * n; m + 1];
    let (c0, r0, mv0) = g.path(0, &full_lo, &full_hi);
    // path for start n is path 0 shifted by n columns
    let rn: Vec<(usize, usize)> = r0.iter().map(|&(a, b)| (a + n, b + n)).collect();
    let mut best = (c0, 0usize, mv0);
    // Best first: the strip of least bound is split next, and the search ends when the least
    // bound left is no better than the best tiling (every path from a start strictly between
    // ja and jb lies in the strip and costs at least the cheapest path of the strip from any
    // of those starts to any of their ends). Each start is either tried or in a strip so
    // dropped, so the result is the optimum.
    let bound_of = |ja: usize, ra: &[(usize, usize)], jb: usize, rb: &[(usize, usize)]| {
        let lo: Vec<usize> = ra.iter().map(|&(a, _)| a).collect();
        let hi: Vec<usize> = rb.iter().map(|&(_, b)| b).collect();
        (g.open_bound(ja + 1, jb - 1, &lo, &hi), lo, hi)
    };
    let mut heap = std::collections::BinaryHeap::new();
    let mut strips: Vec<Strip> = Vec::new();
    let push = |heap: &mut std::collections::BinaryHeap<(std::cmp::Reverse<u64>, usize)>,
                    strips: &mut Vec<_>, best: f64, ja: usize, ra: Vec<(usize, usize)>, jb: usize,
                    rb: Vec<(usize, usize)>, root: bool| {
        if jb - ja < 2 {
            return;
        }
        let (b, lo, hi) = if root {
            // the whole torus: its bound is not worth a search of every cell (it drops the strip
            // only where the first path is the optimum already, which the splits find too: an
            // equal cost never replaces the best), so 0 (no cost is negative)
            let lo: Vec<usize> = ra.iter().map(|&(a, _)| a).collect();
            let hi: Vec<usize> = rb.iter().map(|&(_, b)| b).collect();
            (0.0, lo, hi)
        } else {
            bound_of(ja, &ra, jb, &rb)
        };
        if b < best {
            // (costs are non-negative: their bits order as the numbers do)
            heap.push((std::cmp::Reverse(b.to_bits()), strips.len()));
            strips.push((ja, ra, jb, rb, lo, hi));
        }
    };
    push(&mut heap, &mut strips, best.0, 0, r0, n, rn, true);
    while let Some((std::cmp::Reverse(b), k)) = heap.pop() {
        if f64::from_bits(b) >= best.0 {
            break;
        }
        let (ja, ra, jb, rb, lo, hi) = std::mem::take(&mut strips[k]);
        let jm = (ja + jb) / 2;
        let (c, rows, mv) = g.path(jm, &lo, &hi);
        if rows.is_empty() {
            continue;
        }
        if c < best.0 {
            best = (c, jm, mv);
        }
        push(&mut heap, &mut strips, best.0, ja, ra, jm, rows.clone(), false);
        push(&mut heap, &mut strips, best.0, jm, rows, jb, rb, false);
    }
    best
}

/// A fast tiling for two loops that run close to each other (a stitch between a contour and a
/// level set traced next to it): start at the point of Q closest to P[0], then advance on the
/// side whose next point comes first by arc length (each loop's length normalised to 1).
/// O(m + n); returns `(j, moves)` as [`optimal_tiling_3d`] does.
pub fn parametric_tiling_3d(p: &[[f64; 3]], q: &[[f64; 3]]) -> (usize, Vec<bool>) {
    let (m, n) = (p.len(), q.len());
    let d = |a: [f64; 3], b: [f64; 3]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
    let mut j = 0;
    let mut best = f64::INFINITY;
    for (t, &x) in q.iter().enumerate() {
        let e = d(p[0], x);
        if e < best {
            best = e;
            j = t;
        }
    }
    let cum = |v: &[[f64; 3]], start: usize| -> Vec<f64> {
        let k = v.len();
        let mut c = Vec::with_capacity(k + 1);
        c.push(0.0);
        for s in 0..k {
            let a = v[(start + s) % k];
            let b = v[(start + s + 1) % k];
            c.push(c[s] + d(a, b));
        }
        let total = c[k].max(f64::MIN_POSITIVE);
        c.iter().map(|x| x / total).collect()
    };
    let (cp, cq) = (cum(p, 0), cum(q, j));
    let (mut i, mut t) = (0usize, 0usize);
    let mut moves = Vec::with_capacity(m + n);
    while i < m || t < n {
        let step_p = if i == m {
            false
        } else if t == n {
            true
        } else {
            cp[i + 1] <= cq[t + 1]
        };
        moves.push(step_p);
        if step_p {
            i += 1;
        } else {
            t += 1;
        }
    }
    (j, moves)
}

/// Triangles of a tiling as index triples into the vertices `[P..., Q...]` (P first), each
/// oriented so that, with P counter-clockwise below Q counter-clockwise, normals point
/// outward of the solid between them.
pub fn tiling_faces(m: usize, n: usize, j: usize, moves: &[bool]) -> Vec<[usize; 3]> {
    let (mut i, mut t) = (0usize, j);
    let mut out = Vec::with_capacity(m + n);
    for &step_p in moves {
        let (pi, qt) = (i % m, m + t % n);
        if step_p {
            out.push([pi, (i + 1) % m, qt]);
            i += 1;
        } else {
            out.push([pi, m + (t + 1) % n, qt]);
            t += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parametric_tiling_is_a_valid_band() {
        let circle = |n: usize, r: f64, z: f64, ph: f64| -> Vec<[f64; 3]> {
            (0..n).map(|k| { let a = ph + k as f64 * std::f64::consts::TAU / n as f64; [r * a.cos(), r * a.sin(), z] }).collect()
        };
        let (p, q) = (circle(37, 1.0, 0.0, 0.0), circle(211, 1.01, 0.01, 0.3));
        let (j, moves) = parametric_tiling_3d(&p, &q);
        assert!(is_valid_path(&moves));
        assert_eq!(moves.iter().filter(|&&x| x).count(), 37);
        let faces = tiling_faces(p.len(), q.len(), j, &moves);
        assert_eq!(faces.len(), 37 + 211);
    }

    /// Every valid path of every start (all monotone paths enumerated), for small sizes.
    fn brute_valid(p: &[Pt], zp: f64, q: &[Pt], zq: f64) -> f64 {
        let (m, n) = (p.len(), q.len());
        let p3: Vec<[f64; 3]> = p.iter().map(|v| [v[0], v[1], zp]).collect();
        let q3: Vec<[f64; 3]> = q.iter().map(|v| [v[0], v[1], zq]).collect();
        let g = Grid::new(&p3, &q3);
        let mut best = f64::INFINITY;
        for j in 0..n {
            // all subsets of m positions among m + n steps
            let total = m + n;
            let mut stack = vec![(0usize, 0usize, 0.0f64, Vec::new())];
            while let Some((i, k, c, mv)) = stack.pop() {
                if i == m && k == n {
                    if is_valid_path(&mv) && c < best {
                        best = c;
                    }
                    continue;
                }
                let _ = total;
                if i < m {
                    let mut v2 = mv.clone();
                    v2.push(true);
                    stack.push((i + 1, k, c + g.step_p(i, j + k), v2));
                }
                if k < n {
                    let mut v2 = mv.clone();
                    v2.push(false);
                    stack.push((i, k + 1, c + g.step_q(i, j + k), v2));
                }
            }
        }
        best
    }

    #[test]
    fn fans_are_excluded_exactly() {
        // a tiny contour far to the side of a large one invites a fan
        for seed in 1..25u64 {
            let (m, n) = (3 + (seed as usize % 4), 3 + (seed as usize * 5 % 4));
            let p = poly(seed, m, 5.0, 0.0);
            let q = poly(seed * 17, n, 0.3, 9.0 + (seed % 3) as f64);
            let (c, _, moves) = optimal_tiling(&p, 0.0, &q, 0.5);
            assert!(is_valid_path(&moves), "seed {seed}");
            assert!((c - brute_valid(&p, 0.0, &q, 0.5)).abs() < 1e-9, "seed {seed}: {c}");
        }
    }

    fn brute(p: &[Pt], zp: f64, q: &[Pt], zq: f64) -> f64 {
        let (m, n) = (p.len(), q.len());
        let p3: Vec<[f64; 3]> = p.iter().map(|v| [v[0], v[1], zp]).collect();
        let q3: Vec<[f64; 3]> = q.iter().map(|v| [v[0], v[1], zq]).collect();
        let g = Grid::new(&p3, &q3);
        let lo = vec![0usize; m + 1];
        let hi = vec![2 * n; m + 1];
        (0..n).map(|j| g.path(j, &lo, &hi).0).fold(f64::INFINITY, f64::min)
    }

    fn poly(seed: u64, k: usize, r0: f64, shift: f64) -> Vec<Pt> {
        let mut s = seed | 1;
        (0..k).map(|a| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let r = r0 * (0.7 + 0.6 * ((s >> 11) as f64 / (1u64 << 53) as f64));
            let t = a as f64 / k as f64 * std::f64::consts::TAU;
            [shift + r * t.cos(), r * t.sin()]
        }).collect()
    }

    #[test]
    fn the_optimum_equals_every_path_enumerated() {
        // the dynamic programme against every monotone path from every start (an oracle that
        // shares nothing with it but the triangle areas), and the cost is its moves' own
        for seed in 1..80u64 {
            let (m, n) = (3 + (seed as usize % 5), 3 + (seed as usize * 3 % 5));
            let p = poly(seed, m, 5.0, 0.0);
            let q = poly(seed * 13, n, 3.0 + (seed % 4) as f64, 0.7 * (seed % 3) as f64);
            let (c, j, moves) = optimal_tiling(&p, 0.0, &q, 1.5);
            assert!((c - brute_valid(&p, 0.0, &q, 1.5)).abs() < 1e-9, "seed {seed}");
            let p3: Vec<[f64; 3]> = p.iter().map(|v| [v[0], v[1], 0.0]).collect();
            let q3: Vec<[f64; 3]> = q.iter().map(|v| [v[0], v[1], 1.5]).collect();
            let (mut i, mut t, mut own) = (0usize, j, 0.0);
            for &step_p in &moves {
                if step_p {
                    own += tri_area(p3[i % m], p3[(i + 1) % m], q3[t % n]);
                    i += 1;
                } else {
                    own += tri_area(p3[i % m], q3[t % n], q3[(t + 1) % n]);
                    t += 1;
                }
            }
            assert!((own - c).abs() < 1e-9, "seed {seed}: {own} against {c}");
        }
    }

    /// The searches one row at a time, as written before the rows went together: every cell
    /// the cheaper of the left and below, the left on a tie.
    fn one_row_at_a_time(g: &Grid, start: &dyn Fn(usize) -> Option<f64>, spans: &[(usize, usize)]) -> Vec<Vec<f64>> {
        let inf = f64::INFINITY;
        let width = spans.iter().map(|s| s.1 + 2).max().unwrap_or(0);
        let mut d = vec![vec![inf; width]; spans.len()];
        for (i, &(a, b)) in spans.iter().enumerate() {
            for t in a..=b.min(width.saturating_sub(1)) {
                if a > b {
                    break;
                }
                let left = if t == a { inf } else { d[i][t - 1] + g.step_q(i, t - 1) };
                let below = if i == 0 { start(t).unwrap_or(inf) } else { d[i - 1][t] + g.step_p(i - 1, t) };
                d[i][t] = least(left, below);
            }
        }
        d
    }

    #[test]
    fn rows_together_equal_one_row_at_a_time_bit_for_bit() {
        // random contours of up to 120 points, with and without the step-cost tables, random
        // strips (empty rows, rows ending before others, starts off the strip): every path
        // (its cost, rows and moves) and every bound as the one-row search's
        let mut g = crate::testing::XorShift(0x9e37_79b9_7f4a_7c15);
        let mut rnd = move |k: usize| (g.next_u64() >> 11) as usize % k.max(1);
        for case in 0..120 {
            let (m, n) = (3 + rnd(120), 3 + rnd(120));
            let p3: Vec<[f64; 3]> = poly(case + 1, m, 5.0, 0.0).iter().map(|v| [v[0], v[1], 0.0]).collect();
            let q3: Vec<[f64; 3]> = poly(case + 77, n, 4.0, 0.5 * rnd(3) as f64).iter().map(|v| [v[0], v[1], 1.5]).collect();
            let mut g = Grid::new(&p3, &q3);
            if case % 4 == 3 {
                g.cost_p = Vec::new();
                g.cost_q = Vec::new();
            }
            for _ in 0..6 {
                let (lo, hi): (Vec<usize>, Vec<usize>) = if rnd(3) == 0 {
                    (vec![0; m + 1], vec![2 * n; m + 1])
                } else {
                    (0..=m).map(|_| {
                        let a = rnd(2 * n);
                        let b = if rnd(10) == 0 { a.saturating_sub(1 + rnd(3)) } else { (a + rnd(n + 2)).min(2 * n) };
                        (a, b)
                    }).unzip()
                };
                // a path
                let j = rnd(n);
                let (cost, rows, moves) = g.path(j, &lo, &hi);
                let spans: Vec<(usize, usize)> = (0..=m).map(|i| (lo[i].max(if i == 0 { j } else { 0 }), hi[i].min(j + n))).collect();
                let want = if j < lo[0] || j > hi[0] { None } else { Some(one_row_at_a_time(&g, &|t| (t == j).then_some(0.0), &spans)) };
                let want_cost = want.as_ref().map_or(f64::INFINITY, |d| d[m].get(j + n).copied().unwrap_or(f64::INFINITY));
                assert_eq!(cost.to_bits(), want_cost.to_bits(), "case {case}: path from {j}");
                if let Some(d) = want.filter(|_| want_cost.is_finite()) {
                    // the same trace back over the reference's cells
                    let (mut i, mut t, mut mv, mut rw) = (m, j + n, Vec::new(), vec![(usize::MAX, 0usize); m + 1]);
                    loop {
                        rw[i] = (rw[i].0.min(t), rw[i].1.max(t));
                        if i == 0 && t == j {
                            break;
                        }
                        let from_left = if t > spans[i].0 { d[i][t - 1] + g.step_q(i, t - 1) } else { f64::INFINITY };
                        let from_below = if i > 0 && t >= spans[i - 1].0 && t <= spans[i - 1].1 { d[i - 1][t] + g.step_p(i - 1, t) } else { f64::INFINITY };
                        if from_below < from_left {
                            mv.push(true);
                            i -= 1;
                        } else {
                            mv.push(false);
                            t -= 1;
                        }
                    }
                    mv.reverse();
                    assert_eq!((rows, moves), (rw, mv), "case {case}: path from {j}");
                }
                // a bound
                let (s_lo, s_hi) = { let a = rnd(n); (a, (a + rnd(n)).min(n)) };
                let got = g.open_bound(s_lo, s_hi, &lo, &hi);
                let spans: Vec<(usize, usize)> = (0..=m).map(|i| (lo[i], hi[i])).collect();
                let want = if spans.iter().any(|s| s.0 > s.1) {
                    f64::INFINITY
                } else {
                    let d = one_row_at_a_time(&g, &|t| (t >= s_lo && t <= s_hi).then_some(0.0), &spans);
                    (s_lo + n..=s_hi + n).map(|t| d[m].get(t).copied().unwrap_or(f64::INFINITY)).fold(f64::INFINITY, f64::min)
                };
                assert_eq!(got.to_bits(), want.to_bits(), "case {case}: bound of {s_lo}..={s_hi}");
            }
        }
    }

    #[test]
    fn divide_and_conquer_equals_trying_every_start() {
        for seed in 1..60u64 {
            let (m, n) = (3 + (seed as usize % 9), 3 + (seed as usize * 7 % 13));
            let p = poly(seed, m, 5.0, 0.0);
            let q = poly(seed * 31, n, 4.0, 1.5);
            let (c, j, moves) = optimal_tiling(&p, 0.0, &q, 2.0);
            assert!(is_valid_path(&moves));
            assert!(c >= brute(&p, 0.0, &q, 2.0) - 1e-9, "seed {seed}");
            assert_eq!(moves.len(), m + n);
            assert_eq!(moves.iter().filter(|&&x| x).count(), m);
            let faces = tiling_faces(m, n, j, &moves);
            // every contour edge used exactly once
            let mut pe = vec![0; m];
            let mut qe = vec![0; n];
            for f in &faces {
                if f[1] < m {
                    pe[f[0]] += 1;
                } else {
                    qe[f[2] - m] += 1;
                }
            }
            assert!(pe.iter().all(|&x| x == 1) && qe.iter().all(|&x| x == 1));
        }
    }
}
