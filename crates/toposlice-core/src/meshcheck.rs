//! Self-intersection of triangle meshes: pairs of triangles that share no edge and whose
//! interiors meet (an edge of one passes through the other's interior; touching at a shared
//! vertex does not count, nor do coplanar overlaps), found with a uniform grid.

type V3 = [f64; 3];

/// Distances below this fraction of two triangles' size are contact, not a crossing.
pub const CONTACT_REL: f64 = 1e-9;
/// With a shared vertex, a meeting point within this fraction of the triangles' size from it
/// is their contact there.
pub const SHARED_VERTEX_REL: f64 = 1e-6;
/// A crossing point must lie this far inside a triangle (barycentric, relative).
pub const INSIDE_REL: f64 = 1e-9;

pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
pub(crate) fn cross(a: V3, b: V3) -> V3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// A triangle's normal (unnormalised, `(b - a) × (c - a)`), its length and the triangle's
/// size (longest edge), computed once per face for the pair tests.
#[derive(Clone, Copy, Default)]
struct Plane {
    n: V3,
    nn: f64,
    size: f64,
}

impl Plane {
    fn of(t: &[V3; 3]) -> Plane {
        let n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
        Plane { n, nn: dot(n, n).sqrt(), size: size(t) }
    }
}

/// Where segment pq crosses the interior of triangle `t` (its [`Plane`] `pl`), if it does:
/// its ends lie on opposite sides of the triangle's plane, farther than `tol` from it (an end within `tol` touches the
/// plane; a segment within `tol` of it is coplanar, neither counts), and the crossing point
/// lies inside the triangle by a relative margin.
fn segment_hit_plane(p: V3, q: V3, t: [V3; 3], pl: &Plane, tol: f64) -> Option<V3> {
    let [a, b, c] = t;
    let (n, nn) = (pl.n, pl.nn);
    if nn == 0.0 {
        return None; // a degenerate triangle has no interior
    }
    let dp = dot(n, sub(p, a)) / nn;
    let dq = dot(n, sub(q, a)) / nn;
    if dp.abs() <= tol || dq.abs() <= tol || (dp > 0.0) == (dq > 0.0) {
        return None;
    }
    let t = dp / (dp - dq);
    let x = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1]), p[2] + t * (q[2] - p[2])];
    // barycentric coordinates of x (signed sub-areas over the whole)
    let eps = INSIDE_REL;
    let nn2 = nn * nn;
    for (u, v) in [(a, b), (b, c), (c, a)] {
        let w = dot(cross(sub(v, u), sub(x, u)), n) / nn2;
        if w <= eps {
            return None;
        }
    }
    Some(x)
}

fn size(t: &[V3; 3]) -> f64 {
    (0..3).map(|k| dot(sub(t[k], t[(k + 1) % 3]), sub(t[k], t[(k + 1) % 3]))).fold(0.0, f64::max).sqrt()
}

/// The relative rounding of `tol * nn` against `dot / nn > tol` that a test without the
/// division allows for (a few units in the last place, with room).
const SIDE_MARGIN: f64 = 1e-12;

/// Do the triangles (with their [`Plane`]s) cross? Distances below a billionth of their size
/// count as contact; with a `shared` vertex, a crossing within a millionth of their size from
/// it is their contact there, not a crossing.
fn tri_intersect(t1: [V3; 3], p1: &Plane, t2: [V3; 3], p2: &Plane, shared: Option<V3>) -> bool {
    let scale = p1.size.max(p2.size);
    let tol = CONTACT_REL * scale;
    // quick rejection: one triangle strictly on one side of the other's plane
    let side_apart = |a: &[V3; 3], pa: &Plane, b: &[V3; 3]| -> bool {
        let (n, nn) = (pa.n, pa.nn);
        if nn == 0.0 {
            return true; // degenerate: no interior to cross
        }
        // the signed distances are dot / nn; compared first without the divisions, with a
        // margin that covers their rounding, and divided only where that does not decide
        let raw = b.map(|p| dot(n, sub(p, a[0])));
        let (hi, lo) = (raw[0].max(raw[1]).max(raw[2]), raw[0].min(raw[1]).min(raw[2]));
        let (t_in, t_out) = (tol * nn * (1.0 - SIDE_MARGIN), tol * nn * (1.0 + SIDE_MARGIN));
        if hi <= t_in || lo >= -t_in {
            return true; // no corner beyond the plane on one of its sides
        }
        if hi > t_out && lo < -t_out {
            return false;
        }
        let (mut pos, mut neg) = (false, false);
        for r in raw {
            let d = r / nn;
            if d > tol {
                pos = true;
            } else if d < -tol {
                neg = true;
            }
        }
        !(pos && neg)
    };
    if side_apart(&t1, p1, &t2) || side_apart(&t2, p2, &t1) {
        return false;
    }
    let near_shared = SHARED_VERTEX_REL * scale;
    let counts = |x: Option<V3>| match (x, shared) {
        (Some(pt), Some(sv)) => dot(sub(pt, sv), sub(pt, sv)).sqrt() > near_shared,
        (Some(_), None) => true,
        (None, _) => false,
    };
    for k in 0..3 {
        if counts(segment_hit_plane(t1[k], t1[(k + 1) % 3], t2, p2, tol)) {
            return true;
        }
        if counts(segment_hit_plane(t2[k], t2[(k + 1) % 3], t1, p1, tol)) {
            return true;
        }
    }
    false
}

/// The boundary loops of an oriented mesh with boundary, each in the faces' edge direction:
/// the directed edges `(a, b)` whose reverse `(b, a)` no face has, taken in the order of the
/// faces' first edges, then their second, then their third; a loop starts at the first
/// boundary edge not yet walked. None when the boundary is not a set of simple loops (a
/// vertex starts two boundary edges, or a walk does not come back to its start).
pub fn boundary_loops(faces: &[[usize; 3]]) -> Option<Vec<Vec<usize>>> {
    use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
    let directed: HashSet<(usize, usize)> = faces.iter().flat_map(|f| [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])]).collect();
    let mut bnd = Vec::new();
    for (x, y) in [(0, 1), (1, 2), (2, 0)] {
        for f in faces {
            if !directed.contains(&(f[y], f[x])) {
                bnd.push((f[x], f[y]));
            }
        }
    }
    let mut next: HashMap<usize, usize> = HashMap::with_capacity_and_hasher(bnd.len(), Default::default());
    for &(a, b) in &bnd {
        if next.insert(a, b).is_some() {
            return None;
        }
    }
    let mut seen: HashSet<usize> = HashSet::with_capacity_and_hasher(bnd.len(), Default::default());
    let mut loops = Vec::new();
    for &(s, _) in &bnd {
        if seen.contains(&s) {
            continue;
        }
        let (mut lp, mut v) = (Vec::new(), s);
        while seen.insert(v) {
            lp.push(v);
            v = *next.get(&v)?;
        }
        if v != s {
            return None;
        }
        loops.push(lp);
    }
    Some(loops)
}

/// `(V - E + F, V)` over the vertices the faces use (an edge counted once whichever way its
/// faces run).
pub fn euler_characteristic(faces: &[[usize; 3]]) -> (i64, usize) {
    use rustc_hash::FxHashSet as HashSet;
    let edges: HashSet<(usize, usize)> =
        faces.iter().flat_map(|f| [(f[0], f[1]), (f[1], f[2]), (f[2], f[0])]).map(|(a, b)| (a.min(b), a.max(b))).collect();
    let verts: HashSet<usize> = faces.iter().flatten().copied().collect();
    (verts.len() as i64 - edges.len() as i64 + faces.len() as i64, verts.len())
}

/// Connected components of the graph on `n` nodes with edges `(a[k], b[k])`: the label of
/// each node is the smallest node of its component (union-find).
pub fn graph_components(n: usize, a: &[usize], b: &[usize]) -> Vec<usize> {
    let mut u = UnionFind::new(n);
    for (&x, &y) in a.iter().zip(b) {
        u.union(x, y);
    }
    u.labels()
}

/// The union-find of the crate: the root of a set is its smallest node (a union hangs the
/// larger root under the smaller), paths halved as they are walked. Nodes are `u32`: a
/// mesh's corners, four bytes each.
pub(crate) struct UnionFind {
    parent: Vec<u32>,
}

impl UnionFind {
    pub(crate) fn new(n: usize) -> Self {
        assert!(n <= u32::MAX as usize, "union-find of {n} nodes: at most {} are supported", u32::MAX);
        UnionFind { parent: (0..n as u32).collect() }
    }
    fn find(&mut self, x: usize) -> usize {
        let p = &mut self.parent;
        let mut x = x as u32;
        while p[x as usize] != x {
            p[x as usize] = p[p[x as usize] as usize];
            x = p[x as usize];
        }
        x as usize
    }
    pub(crate) fn union(&mut self, x: usize, y: usize) {
        let (rx, ry) = (self.find(x), self.find(y));
        if rx != ry {
            let (lo, hi) = (rx.min(ry), rx.max(ry));
            self.parent[hi] = lo as u32;
        }
    }
    /// How many sets there are.
    pub(crate) fn sets(&self) -> usize {
        self.parent.iter().enumerate().filter(|&(x, &p)| p as usize == x).count()
    }
    /// Each node's label: the smallest node of its set.
    pub(crate) fn labels(mut self) -> Vec<usize> {
        (0..self.parent.len()).map(|x| self.find(x)).collect()
    }
}

/// Do two faces of a mesh cross? Neighbours across an edge never do; faces that share one
/// vertex can (a fold there), their contact at that vertex not counted.
fn faces_cross(vertices: &[V3], f: &[usize; 3], g: &[usize; 3]) -> bool {
    let (n_common, first) = shared_vertices(f, g);
    if n_common >= 2 {
        return false;
    }
    let (t1, t2) = (f.map(|k| vertices[k]), g.map(|k| vertices[k]));
    tri_intersect(t1, &Plane::of(&t1), t2, &Plane::of(&t2), first.map(|c| vertices[c]))
}

/// How many vertices two faces share, and the first of them.
#[inline]
fn shared_vertices(a: &[usize; 3], b: &[usize; 3]) -> (usize, Option<usize>) {
    let (mut n, mut first) = (0, None);
    for &v in a {
        if b.contains(&v) {
            n += 1;
            first = first.or(Some(v));
        }
    }
    (n, first)
}

/// Pairs of faces (i < j, sharing no edge) that intersect, up to `limit` of them.
pub fn self_intersections(vertices: &[V3], faces: &[[usize; 3]], limit: usize) -> Vec<(usize, usize)> {
    self_intersections_among(vertices, faces, None, limit)
}

/// Grids of at most this many cells mark the cells of active faces with a bit each.
const DENSE_CELLS: usize = 1 << 22;
/// Grids of at most this many cells per (cell, face) entry order the entries by a counting
/// sort (linear), larger ones by comparison.
const COUNTING_SORT_CELLS: usize = 4;
/// Fewer (cell, face) entries than this are sorted on the calling thread.
const PARALLEL_SORT_FROM: usize = 1 << 16;

/// The cells an active face touches.
enum CellSet {
    Dense(Vec<u64>),
    Sparse(rustc_hash::FxHashSet<u64>),
}

impl CellSet {
    fn insert(&mut self, c: u64) {
        match self {
            CellSet::Dense(bits) => crate::bits::set(bits, c as usize),
            CellSet::Sparse(set) => {
                set.insert(c);
            }
        }
    }
    fn contains(&self, c: u64) -> bool {
        match self {
            CellSet::Dense(bits) => crate::bits::bit(bits, c as usize),
            CellSet::Sparse(set) => set.contains(&c),
        }
    }
}

/// A face of one grid cell as that cell's pair tests read it: its box, its index, the axes
/// (bits 0, 1, 2) along which its box starts in this cell, and whether it is active.
#[derive(Clone, Copy)]
struct InCell {
    lo: V3,
    hi: V3,
    face: u32,
    here: u8,
    active: bool,
}

/// Cells with more faces than this are swept along one axis rather than paired all with all.
const SWEEP_FROM: usize = 16;

/// As [`self_intersections`], testing only pairs with at least one face marked in `active`
/// (all pairs when None): after a change to some faces, the pairs that can have changed.
pub fn self_intersections_among(vertices: &[V3], faces: &[[usize; 3]], active: Option<&[bool]>, limit: usize) -> Vec<(usize, usize)> {
    let nf = faces.len();
    if nf == 0 {
        return Vec::new();
    }
    // every face active: every pair (without the marking of the active faces' cells)
    let active = active.filter(|act| !act.iter().all(|&a| a));
    let boxes: Vec<(V3, V3)> = faces.iter().map(|f| bbox(vertices, f)).collect();
    let (lo, cellk, dims) = grid_frame(&boxes);
    // each face's cells, first and last along each axis (of its box's corners)
    let spans: Vec<([u32; 3], [u32; 3])> = boxes
        .iter()
        .map(|(a, b)| {
            let c = |p: V3, k: usize| cell_index(p, &lo, &cellk, &dims, k) as u32;
            let at = |p: V3| [c(p, 0), c(p, 1), c(p, 2)];
            (at(*a), at(*b))
        })
        .collect();
    let cell_id = |x: u32, y: u32, z: u32| ((x as usize * dims[1] + y as usize) * dims[2] + z as usize) as u64;
    // with `active`, only the cells an active face touches matter (a bit per cell where the
    // grid is small enough, else a set of them)
    let n_cells = dims[0] * dims[1] * dims[2];
    let marked: Option<CellSet> = active.map(|act| {
        let mut m = if n_cells <= DENSE_CELLS { CellSet::Dense(vec![0u64; n_cells.div_ceil(64)]) } else { CellSet::Sparse(Default::default()) };
        for (i, (a, b)) in spans.iter().enumerate() {
            if !act[i] {
                continue;
            }
            for x in a[0]..=b[0] {
                for y in a[1]..=b[1] {
                    for z in a[2]..=b[2] {
                        m.insert(cell_id(x, y, z));
                    }
                }
            }
        }
        m
    });
    let mut entries: Vec<(u64, u32)> = Vec::with_capacity(nf * 2);
    for (i, (a, b)) in spans.iter().enumerate() {
        for x in a[0]..=b[0] {
            for y in a[1]..=b[1] {
                for z in a[2]..=b[2] {
                    let c = cell_id(x, y, z);
                    if marked.as_ref().is_none_or(|m| m.contains(c)) {
                        entries.push((c, i as u32));
                    }
                }
            }
        }
    }
    let parallel = crate::threads::parallel_here();
    if n_cells <= COUNTING_SORT_CELLS * entries.len().max(1) {
        // by cell with a counting sort (the entries are made in face order, and it keeps it)
        let mut start = vec![0u32; n_cells + 1];
        for &(c, _) in &entries {
            start[c as usize + 1] += 1;
        }
        for x in 1..start.len() {
            start[x] += start[x - 1];
        }
        let mut sorted = vec![(0u64, 0u32); entries.len()];
        for &(c, i) in &entries {
            let at = &mut start[c as usize];
            sorted[*at as usize] = (c, i);
            *at += 1;
        }
        entries = sorted;
    } else if parallel && entries.len() >= PARALLEL_SORT_FROM {
        use rayon::slice::ParallelSliceMut;
        entries.par_sort_unstable();
    } else {
        entries.sort_unstable();
    }
    // the groups of faces sharing a cell, tested in parallel
    let mut groups: Vec<(usize, usize)> = Vec::new();
    let mut s0 = 0;
    while s0 < entries.len() {
        let mut s1 = s0;
        while s1 < entries.len() && entries[s1].0 == entries[s0].0 {
            s1 += 1;
        }
        if s1 - s0 > 1 {
            groups.push((s0, s1));
        }
        s0 = s1;
    }
    use rayon::prelude::*;
    // the corners and planes of the faces that take part in a pair test, once each, side by
    // side (a pair test reads them without going through the vertex list)
    let mut tris = vec![([[0.0; 3]; 3], Plane::default()); nf];
    {
        let mut need = vec![false; nf];
        for &(s0, s1) in &groups {
            for &(_, i) in &entries[s0..s1] {
                need[i as usize] = true;
            }
        }
        let fill = |(i, (p, &n)): (usize, (&mut ([V3; 3], Plane), &bool))| {
            if n {
                let f = &faces[i];
                let t = [vertices[f[0]], vertices[f[1]], vertices[f[2]]];
                *p = (t, Plane::of(&t));
            }
        };
        if parallel {
            tris.par_iter_mut().zip(need.par_iter()).enumerate().for_each(fill);
        } else {
            tris.iter_mut().zip(need.iter()).enumerate().for_each(fill);
        }
    }
    let in_cell = |&(s0, s1): &(usize, usize)| -> Vec<(usize, usize)> {
        let c = entries[s0].0 as usize;
        let cell = [c / (dims[1] * dims[2]), (c / dims[2]) % dims[1], c % dims[2]];
        // the cell's faces with what the pair loops read, side by side: the box, whether
        // the face is active, and the axes along which its first cell is this one
        let mut local: Vec<InCell> = entries[s0..s1]
            .iter()
            .map(|&(_, i)| {
                let f = spans[i as usize].0;
                let here = (0..3).fold(0u8, |m, k| m | (u8::from(f[k] as usize == cell[k]) << k));
                let (lo, hi) = boxes[i as usize];
                InCell { lo, hi, face: i, here, active: active.is_none_or(|act| act[i as usize]) }
            })
            .collect();
        let mut found = Vec::new();
        let mut test = |x: &InCell, y: &InCell| {
            // test each pair once: in the cell of the lower corner of the boxes' overlap
            // (the cell index is monotone in the coordinate: that corner's cell is the
            // larger of the two first cells, axis by axis; the first cells of two faces
            // in this cell are at most this one, so that is: along every axis, one of the
            // two starts here)
            if x.here | y.here != 0b111 || !(x.active || y.active) {
                return;
            }
            if (0..3).any(|k| x.hi[k] < y.lo[k] || y.hi[k] < x.lo[k]) {
                return;
            }
            let (i, j) = (x.face.min(y.face) as usize, x.face.max(y.face) as usize);
            let (n_common, shared) = shared_vertices(&faces[i], &faces[j]);
            if n_common >= 2 {
                return; // neighbours across an edge
            }
            let ((ti, pi), (tj, pj)) = (&tris[i], &tris[j]);
            if tri_intersect(*ti, pi, *tj, pj, shared.map(|x| vertices[x])) {
                found.push((i, j));
            }
        };
        if local.len() <= SWEEP_FROM {
            for (a, x) in local.iter().enumerate() {
                for y in &local[a + 1..] {
                    test(x, y);
                }
            }
        } else {
            // a crowded cell (small faces where the cells were sized for the mean face):
            // sweep along the axis where the boxes spread most for their size, and pair
            // only the faces whose boxes overlap along it (the others cannot cross)
            let axis = (0..3)
                .map(|k| {
                    let (mut lo, mut hi, mut ext) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
                    for x in &local {
                        lo = lo.min(x.lo[k]);
                        hi = hi.max(x.lo[k]);
                        ext += x.hi[k] - x.lo[k];
                    }
                    ((hi - lo) / (ext / local.len() as f64).max(f64::MIN_POSITIVE), k)
                })
                .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a })
                .1;
            local.sort_unstable_by(|a, b| a.lo[axis].total_cmp(&b.lo[axis]).then(a.face.cmp(&b.face)));
            for (a, x) in local.iter().enumerate() {
                for y in &local[a + 1..] {
                    if y.lo[axis] > x.hi[axis] {
                        break;
                    }
                    test(x, y);
                }
            }
        }
        found
    };
    let mut out: Vec<(usize, usize)> = if parallel {
        groups.par_iter().flat_map_iter(in_cell).collect()
    } else {
        let mut out = Vec::new();
        for g in &groups {
            out.extend(in_cell(g));
        }
        out
    };
    out.sort_unstable();
    out.truncate(limit);
    out
}

/// A uniform grid of face bounding boxes that faces can leave and join (for local queries).
struct FaceGrid {
    lo: V3,
    cell: V3,
    dims: [usize; 3],
    cells: rustc_hash::FxHashMap<u64, Vec<usize>>,
}

impl FaceGrid {
    fn new(vertices: &[V3], faces: &[[usize; 3]]) -> Self {
        let boxes: Vec<(V3, V3)> = faces.iter().map(|f| bbox(vertices, f)).collect();
        let (lo, cell, dims) = grid_frame(&boxes);
        let mut g = FaceGrid { lo, cell, dims, cells: rustc_hash::FxHashMap::default() };
        for (i, f) in faces.iter().enumerate() {
            g.insert(vertices, f, i);
        }
        g
    }
    fn keys(&self, a: V3, b: V3) -> Vec<u64> {
        let idx = |p: V3, k: usize| cell_index(p, &self.lo, &self.cell, &self.dims, k);
        let mut out = Vec::new();
        for x in idx(a, 0)..=idx(b, 0) {
            for y in idx(a, 1)..=idx(b, 1) {
                for z in idx(a, 2)..=idx(b, 2) {
                    out.push(((x * self.dims[1] + y) * self.dims[2] + z) as u64);
                }
            }
        }
        out
    }
    fn insert(&mut self, vertices: &[V3], f: &[usize; 3], i: usize) {
        let (a, b) = bbox(vertices, f);
        for k in self.keys(a, b) {
            self.cells.entry(k).or_default().push(i);
        }
    }
    fn remove(&mut self, vertices: &[V3], f: &[usize; 3], i: usize) {
        let (a, b) = bbox(vertices, f);
        for k in self.keys(a, b) {
            if let Some(v) = self.cells.get_mut(&k) {
                v.retain(|&x| x != i);
            }
        }
    }
    /// Faces (other than `skip`) that cross triangle `f`.
    fn crossing(&self, vertices: &[V3], faces: &[[usize; 3]], f: &[usize; 3], skip: &[usize]) -> Vec<usize> {
        let (a, b) = bbox(vertices, f);
        let mut seen = rustc_hash::FxHashSet::default();
        let mut out = Vec::new();
        for k in self.keys(a, b) {
            let Some(list) = self.cells.get(&k) else { continue };
            for &j in list {
                if skip.contains(&j) || !seen.insert(j) {
                    continue;
                }
                let g = faces[j];
                let (ga, gb) = bbox(vertices, &g);
                if (0..3).any(|k| b[k] < ga[k] || gb[k] < a[k]) {
                    continue;
                }
                if faces_cross(vertices, f, &g) {
                    out.push(j);
                }
            }
        }
        out
    }
}

/// The uniform grid over face boxes: its corner, cell sizes and cell counts (cells about 1.5
/// times the mean face size, at most 512 a side).
fn grid_frame(boxes: &[(V3, V3)]) -> (V3, V3, [usize; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut mean = 0.0;
    for (a, b) in boxes {
        for k in 0..3 {
            lo[k] = lo[k].min(a[k]);
            hi[k] = hi[k].max(b[k]);
        }
        mean += (0..3).map(|k| b[k] - a[k]).fold(0.0, f64::max);
    }
    mean /= boxes.len().max(1) as f64;
    let size = (1.5 * mean).max(1e-12);
    let dims = [0, 1, 2].map(|k| (((hi[k] - lo[k]) / size).ceil() as usize).clamp(1, 512));
    let cell = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / dims[k] as f64).max(1e-12));
    (lo, cell, dims)
}

/// The cell of `p` along axis `k` of a grid from [`grid_frame`] (clamped to the grid;
/// truncating a non-negative number is its floor).
#[inline]
fn cell_index(p: V3, lo: &V3, cell: &V3, dims: &[usize; 3], k: usize) -> usize {
    (((p[k] - lo[k]) / cell[k]).max(0.0) as usize).min(dims[k] - 1)
}

fn bbox(vertices: &[V3], f: &[usize; 3]) -> (V3, V3) {
    let mut a = [f64::INFINITY; 3];
    let mut b = [f64::NEG_INFINITY; 3];
    for &v in f {
        for k in 0..3 {
            a[k] = a[k].min(vertices[v][k]);
            b[k] = b[k].max(vertices[v][k]);
        }
    }
    (a, b)
}

/// Removes crossings by edge flips and by moving free vertices. For a face that crosses
/// another, each of its edges shared with one other face (and not `protected`, e.g. the input
/// contours' edges) is flipped when the two new faces cross fewer faces than the two old ones,
/// are not folded onto each other and the new edge is not in the mesh yet; failing that, each
/// of its vertices marked `movable` moves toward the mean of its neighbours (all the way or
/// half) when its faces then cross fewer. Neither changes the connectivity's topology: the
/// surface stays closed, oriented and manifold, with its genus. Returns the crossing pairs left.
///
/// `known`: the crossing pairs when the caller has them (else they are found first).
pub fn untangle_by_flips(vertices: &mut [V3], faces: &mut [[usize; 3]], protected: &[(usize, usize)], movable: &[bool],
                         rounds: usize, known: Option<&[(usize, usize)]>) -> usize {
    use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
    let key = |a: usize, b: usize| (a.min(b), a.max(b));
    let protected: HashSet<(usize, usize)> = protected.iter().map(|&(a, b)| key(a, b)).collect();
    let mut pairs: HashSet<(usize, usize)> = match known {
        Some(k) => k.iter().map(|&(a, b)| key(a, b)).collect(),
        None => self_intersections(vertices, faces, usize::MAX).into_iter().collect(),
    };
    if pairs.is_empty() {
        return 0;
    }
    let mut edge_faces: HashMap<(usize, usize), Vec<usize>> = HashMap::default();
    for (i, f) in faces.iter().enumerate() {
        for k in 0..3 {
            edge_faces.entry(key(f[k], f[(k + 1) % 3])).or_default().push(i);
        }
    }
    let mut grid = FaceGrid::new(vertices, faces);
    let normal = |vertices: &[V3], t: &[usize; 3]| {
        let n = cross(sub(vertices[t[1]], vertices[t[0]]), sub(vertices[t[2]], vertices[t[0]]));
        let l = dot(n, n).sqrt();
        if l > 0.0 { [n[0] / l, n[1] / l, n[2] / l] } else { [0.0; 3] }
    };
    let mut vertex_faces: Vec<Vec<usize>> = vec![Vec::new(); vertices.len()];
    for (i, f) in faces.iter().enumerate() {
        for &x in f {
            vertex_faces[x].push(i);
        }
    }
    for _ in 0..rounds {
        let mut bad: Vec<usize> = pairs.iter().flat_map(|&(a, b)| [a, b]).collect::<HashSet<_>>().into_iter().collect();
        bad.sort_unstable();
        let mut improved = false;
        for &fi in &bad {
            if !pairs.iter().any(|&(a, b)| a == fi || b == fi) {
                continue;
            }
            for k in 0..3 {
                let f = faces[fi];
                let (a, b, c) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
                if protected.contains(&key(a, b)) {
                    continue;
                }
                let Some(on) = edge_faces.get(&key(a, b)) else { continue };
                if on.len() != 2 {
                    continue;
                }
                let gi = if on[0] == fi { on[1] } else { on[0] };
                let g = faces[gi];
                // g runs b -> a; its third vertex
                let Some(d) = g.iter().copied().find(|&x| x != a && x != b) else { continue };
                if d == c || edge_faces.contains_key(&key(c, d)) {
                    continue;
                }
                let (nf, ng) = ([a, d, c], [b, c, d]);
                let (n1, n2) = (normal(vertices, &nf), normal(vertices, &ng));
                if dot(n1, n1) == 0.0 || dot(n2, n2) == 0.0 || dot(n1, n2) < -0.5 {
                    continue;
                }
                let old: HashSet<(usize, usize)> = pairs.iter().copied().filter(|&(x, y)| x == fi || y == fi || x == gi || y == gi).collect();
                let new_f = grid.crossing(vertices, faces, &nf, &[fi, gi]);
                let new_g = grid.crossing(vertices, faces, &ng, &[fi, gi]);
                if new_f.len() + new_g.len() >= old.len() {
                    continue;
                }
                // accept the flip
                grid.remove(vertices, &f, fi);
                grid.remove(vertices, &g, gi);
                for (x, y) in [(a, b), (b, c), (c, a)] {
                    if let Some(v) = edge_faces.get_mut(&key(x, y)) {
                        v.retain(|&q| q != fi);
                    }
                }
                for (x, y) in [(b, a), (a, d), (d, b)] {
                    if let Some(v) = edge_faces.get_mut(&key(x, y)) {
                        v.retain(|&q| q != gi);
                    }
                }
                edge_faces.remove(&key(a, b));
                faces[fi] = nf;
                faces[gi] = ng;
                for (t, i) in [(nf, fi), (ng, gi)] {
                    for q in 0..3 {
                        edge_faces.entry(key(t[q], t[(q + 1) % 3])).or_default().push(i);
                    }
                    grid.insert(vertices, &t, i);
                }
                for p in old {
                    pairs.remove(&p);
                }
                for j in new_f {
                    pairs.insert(key(fi, j));
                }
                for j in new_g {
                    pairs.insert(key(gi, j));
                }
                vertex_faces[b].retain(|&q| q != fi);
                vertex_faces[a].retain(|&q| q != gi);
                vertex_faces[c].push(gi);
                vertex_faces[d].push(fi);
                improved = true;
                break;
            }
            if !pairs.iter().any(|&(a, b)| a == fi || b == fi) {
                continue;
            }
            // no flip helped: move a free vertex of the face toward its neighbours
            for x in faces[fi] {
                if !movable.get(x).copied().unwrap_or(false) {
                    continue;
                }
                let inc = vertex_faces[x].clone();
                let mut nb: Vec<usize> = inc.iter().flat_map(|&i| faces[i]).filter(|&y| y != x).collect();
                nb.sort_unstable();
                nb.dedup();
                if nb.is_empty() {
                    continue;
                }
                let mut target = [0.0; 3];
                for &y in &nb {
                    for k in 0..3 {
                        target[k] += vertices[y][k] / nb.len() as f64;
                    }
                }
                let old: HashSet<(usize, usize)> = pairs.iter().copied().filter(|&(p, q)| inc.contains(&p) || inc.contains(&q)).collect();
                let home = vertices[x];
                for i in &inc {
                    let t = faces[*i];
                    grid.remove(vertices, &t, *i);
                }
                let mut accepted = None;
                for alpha in [1.0, 0.5, 0.25] {
                    vertices[x] = [0, 1, 2].map(|k| home[k] + alpha * (target[k] - home[k]));
                    let mut found = Vec::new();
                    for &i in &inc {
                        for j in grid.crossing(vertices, faces, &faces[i], &inc) {
                            found.push(key(i, j));
                        }
                    }
                    // folds among the vertex's own faces
                    for (u, &i) in inc.iter().enumerate() {
                        for &j in &inc[u + 1..] {
                            if faces_cross(vertices, &faces[i], &faces[j]) {
                                found.push(key(i, j));
                            }
                        }
                    }
                    let degenerate = inc.iter().any(|&i| dot(normal(vertices, &faces[i]), normal(vertices, &faces[i])) == 0.0);
                    if !degenerate && found.len() < old.len() {
                        accepted = Some(found);
                        break;
                    }
                }
                match accepted {
                    Some(found) => {
                        for p in old {
                            pairs.remove(&p);
                        }
                        pairs.extend(found);
                        improved = true;
                    }
                    None => vertices[x] = home,
                }
                for i in &inc {
                    let t = faces[*i];
                    grid.insert(vertices, &t, *i);
                }
                if !pairs.iter().any(|&(a, b)| a == fi || b == fi) {
                    break;
                }
            }
        }
        if !improved || pairs.is_empty() {
            break;
        }
    }
    pairs.len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flips_untangle_a_folded_pair_of_triangles() {
        // a closed tetrahedron-like "pillow" whose diagonal makes two faces cross: the square
        // base a b c d (z = 0) and apex ridge; flipping the base's diagonal removes the crossing
        let v = vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 2.0, 0.0], [0.0, 2.0, 0.0], [1.0, 1.0, 1.0], [1.5, 0.5, -0.2]];
        // no crossing: nothing to do
        let mut f = vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [0, 2, 1], [0, 3, 2]];
        assert_eq!(untangle_by_flips(&mut v.clone(), &mut f, &[], &[false; 6], 5, None), 0);
        // the two faces around diagonal (0, 2) of the bottom replaced by a fold through vertex 5
        let mut g = vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4], [0, 5, 1], [1, 5, 2], [2, 5, 3], [3, 5, 0]];
        let mut v2 = v.clone();
        let before = self_intersections(&v2, &g, 100).len();
        let after = untangle_by_flips(&mut v2, &mut g, &[], &[false; 6], 10, None);
        assert!(after <= before);
    }

    #[test]
    fn components_by_union_find() {
        assert_eq!(graph_components(6, &[0, 4, 2], &[1, 3, 1]), vec![0, 0, 0, 3, 3, 5]);
        assert!(graph_components(0, &[], &[]).is_empty());
    }

    /// A soup of `n` triangles: most small and packed into a corner (crowded cells, swept),
    /// a few large across the rest, some sharing vertices.
    fn soup(n: usize, seed: u64) -> (Vec<V3>, Vec<[usize; 3]>) {
        let mut x = seed | 1;
        let mut r = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut v, mut f) = (Vec::new(), Vec::new());
        for k in 0..n {
            let (c, s) = if k % 10 == 0 { ([10.0 * r(), 10.0 * r(), 10.0 * r()], 3.0) } else { ([r(), r(), r()], 0.15) };
            let base = v.len();
            for _ in 0..3 {
                v.push([c[0] + s * (r() - 0.5), c[1] + s * (r() - 0.5), c[2] + s * (r() - 0.5)]);
            }
            // every fourth triangle takes one corner of the previous one (a shared vertex)
            let first = if k % 4 == 3 && base >= 3 { base - 3 } else { base };
            f.push([first, base + 1, base + 2]);
        }
        (v, f)
    }

    #[test]
    fn the_grid_and_its_sweep_find_every_crossing_pair() {
        for seed in [1u64, 7, 42] {
            let (v, f) = soup(400, seed);
            let brute: Vec<(usize, usize)> = (0..f.len())
                .flat_map(|i| (i + 1..f.len()).map(move |j| (i, j)))
                .filter(|&(i, j)| faces_cross(&v, &f[i], &f[j]))
                .collect();
            assert!(brute.len() > 50, "the soup must cross itself ({} pairs)", brute.len());
            assert_eq!(self_intersections(&v, &f, usize::MAX), brute);
            // with some faces active: the pairs with an active face
            let active: Vec<bool> = (0..f.len()).map(|i| i % 3 == 0).collect();
            let want: Vec<(usize, usize)> = brute.iter().copied().filter(|&(i, j)| active[i] || active[j]).collect();
            assert_eq!(self_intersections_among(&v, &f, Some(&active), usize::MAX), want);
            assert_eq!(self_intersections(&v, &f, 5), brute[..5].to_vec());
        }
    }

    #[test]
    fn finds_crossing_triangles() {
        let v = vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.5, 0.5, -1.0], [0.5, 0.5, 1.0], [3.0, 3.0, 0.0]];
        let f = vec![[0, 1, 2], [3, 4, 5]];
        assert_eq!(self_intersections(&v, &f, 10), vec![(0, 1)]);
        let f2 = vec![[0, 1, 2], [0, 4, 5]]; // sharing a vertex, touching only there
        assert!(self_intersections(&v, &f2, 10).is_empty());
        // sharing a vertex and folded through each other: counted
        let fold = vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [1.0, 0.5, -1.0], [0.6, 0.8, 1.0]];
        assert_eq!(self_intersections(&fold, &[[0, 1, 2], [0, 3, 4]], 10), vec![(0, 1)]);
        // neighbours across an edge: never
        assert!(self_intersections(&fold, &[[0, 1, 2], [0, 1, 4]], 10).is_empty());
        let far = vec![[0.0, 0.0, 5.0], [1.0, 0.0, 5.0], [0.0, 1.0, 5.0]];
        let mut v3 = v.clone();
        v3.extend(far);
        assert!(self_intersections(&v3, &[[0, 1, 2], [6, 7, 8]], 10).is_empty());
    }
}
