//! The topology of a triangle mesh as a file reader sees it: vertices merged by their float32
//! position (STL keeps no vertex identity), then edges, boundary, orientation, vertex
//! manifoldness, connected components, Euler characteristic and genus, and optionally the
//! crossing face pairs, in one pass.

use crate::meshcheck::{cross, dot, self_intersections_among, sub, UnionFind};

type V3 = [f64; 3];

/// What [`mesh_topology`] finds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MeshTopology {
    /// Every edge has exactly two faces (and there is at least one edge).
    pub closed: bool,
    /// No directed edge appears twice (neighbouring faces agree on orientation).
    pub oriented: bool,
    /// The faces around every used vertex form a single fan.
    pub vertex_manifold: bool,
    /// Components connected through shared edges.
    pub components: usize,
    /// Components of a closed, oriented mesh whose signed volume is negative: shells that face
    /// inward, the walls of cavities in a mesh whose outer surfaces face outward (0 otherwise).
    pub cavities: usize,
    /// V − E + F over the used vertices and the faces that are not collapsed.
    pub euler: i64,
    /// Genus, for a closed, oriented, vertex-manifold mesh.
    pub genus: Option<i64>,
    /// Edges with a single face.
    pub boundary_edges: usize,
    /// Crossing face pairs (at most the limit), when asked for.
    pub crossings: Option<usize>,
    /// Vertices merged into another one by their float32 position.
    pub merged_vertices: usize,
    /// Faces with a repeated vertex after merging, or of zero area in float32.
    pub degenerate_faces: usize,
}

/// The float32 key of a position (−0 is +0).
fn key(p: &V3) -> [u32; 3] {
    let k = |x: f64| {
        let f = x as f32;
        if f == 0.0 { 0u32 } else { f.to_bits() }
    };
    [k(p[0]), k(p[1]), k(p[2])]
}

/// A position as a file holding float32 coordinates has it.
pub fn written_position(p: &V3) -> V3 {
    [p[0] as f32 as f64, p[1] as f32 as f64, p[2] as f32 as f64]
}

/// The vertex ids `faces` use (ascending, every id below `n`) and the faces renumbered to
/// index them: `np.unique(faces)` and `np.searchsorted(ids, faces)`.
pub fn used_ids(faces: &[[usize; 3]], n: usize) -> (Vec<usize>, Vec<[usize; 3]>) {
    let mut used = vec![false; n];
    for t in faces {
        for &v in t {
            used[v] = true;
        }
    }
    let ids: Vec<usize> = (0..n).filter(|&v| used[v]).collect();
    let mut at = vec![0u32; n];
    for (k, &v) in ids.iter().enumerate() {
        at[v] = k as u32;
    }
    (ids, faces.iter().map(|t| t.map(|v| at[v] as usize)).collect())
}

/// What a block's checks find (`toposlice.mesh.pipeline._finish`): whether two of the
/// `vertices` share a float32 position ([`coincident_vertices`]; then nothing else is
/// checked, the caller moves them apart first), else the crossing face pairs as a file holding
/// float32 coordinates has them (at most `limit`) and the faces such a file makes degenerate.
pub fn block_checks(vertices: &[V3], faces: &[[usize; 3]], limit: usize) -> (bool, Vec<(usize, usize)>, Vec<usize>) {
    if !coincident_vertices(vertices).is_empty() {
        return (true, Vec::new(), Vec::new());
    }
    let written: Vec<V3> = vertices.iter().map(written_position).collect();
    let pairs = crate::meshcheck::self_intersections_among(&written, faces, None, limit);
    (false, pairs, written_degenerate(vertices, faces, None))
}

/// Merges vertices of equal float32 position: the merged positions (float32 values, in order
/// of first appearance) and the new index of each vertex.
pub fn weld_float32(vertices: &[V3]) -> (Vec<V3>, Vec<usize>) {
    let (out, map) = weld_keys(vertices);
    (out, map.into_iter().map(|x| x as usize).collect())
}

/// The groups of vertices that [`weld_float32`] merges (two or more each): each group's
/// vertex indices ascending, the groups in the order of their merged vertex (first
/// appearance). Empty when every vertex keeps its own float32 position.
pub fn coincident_vertices(vertices: &[V3]) -> Vec<Vec<usize>> {
    let (out, map) = weld_keys(vertices);
    if out.len() == vertices.len() {
        return Vec::new();
    }
    let mut count = vec![0u32; out.len()];
    for &m in &map {
        count[m as usize] += 1;
    }
    // the merged vertices with company, numbered in order
    let mut slot = vec![u32::MAX; out.len()];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (m, &c) in count.iter().enumerate() {
        if c > 1 {
            slot[m] = groups.len() as u32;
            groups.push(Vec::with_capacity(c as usize));
        }
    }
    for (i, &m) in map.iter().enumerate() {
        if slot[m as usize] != u32::MAX {
            groups[slot[m as usize] as usize].push(i);
        }
    }
    groups
}

/// [`weld_float32`] with 32-bit indices: an open-addressing table of merged indices (4 bytes a
/// slot, at most half full, so that it stays in cache where a map of keys would not), probed
/// by a multiplicative hash of the key.
fn weld_keys(vertices: &[V3]) -> (Vec<V3>, Vec<u32>) {
    let n = vertices.len();
    assert!(n < u32::MAX as usize, "too many vertices: {n}");
    let bits = (2 * n).max(16).next_power_of_two().trailing_zeros();
    let mask = (1usize << bits) - 1;
    let mut slots = vec![u32::MAX; 1 << bits];
    let mut keys: Vec<[u32; 3]> = Vec::with_capacity(n);
    let mut out: Vec<V3> = Vec::with_capacity(n);
    let mut map: Vec<u32> = Vec::with_capacity(n);
    for p in vertices {
        let k = key(p);
        let x = (u64::from(k[0]) | u64::from(k[1]) << 32) ^ u64::from(k[2]).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        let mut h = (x.wrapping_mul(0xff51_afd7_ed55_8ccd) >> (64 - bits)) as usize;
        loop {
            let s = slots[h];
            if s == u32::MAX {
                slots[h] = keys.len() as u32;
                map.push(keys.len() as u32);
                keys.push(k);
                out.push(written_position(p));
                break;
            }
            if keys[s as usize] == k {
                map.push(s);
                break;
            }
            h = (h + 1) & mask;
        }
    }
    (out, map)
}

/// The faces (indices, ascending; only the `active` ones when given) that a file holding
/// float32 coordinates makes degenerate: two corners at one position, or zero area.
pub fn written_degenerate(vertices: &[V3], faces: &[[usize; 3]], active: Option<&[bool]>) -> Vec<usize> {
    let mut out = Vec::new();
    for (k, t) in faces.iter().enumerate() {
        if active.is_some_and(|a| !a[k]) {
            continue;
        }
        let q = [written_position(&vertices[t[0]]), written_position(&vertices[t[1]]), written_position(&vertices[t[2]])];
        if q[0] == q[1] || q[1] == q[2] || q[0] == q[2] || flat(&q, &[0, 1, 2]) {
            out.push(k);
        }
    }
    out
}

fn flat(v: &[V3], f: &[usize; 3]) -> bool {
    let (a, b, c) = (v[f[0]], v[f[1]], v[f[2]]);
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]];
    n[0] == 0.0 && n[1] == 0.0 && n[2] == 0.0
}

/// The topology of the mesh after merging vertices by float32 position; `crossing_limit`:
/// also count the crossing face pairs, up to that many. Face indices must be valid.
pub fn mesh_topology(vertices: &[V3], faces: &[[usize; 3]], crossing_limit: Option<usize>) -> MeshTopology {
    let (wv, map) = weld_keys(vertices);
    let merged_vertices = vertices.len() - wv.len();
    let mut degenerate_faces = 0;
    let mut f: Vec<[usize; 3]> = Vec::with_capacity(faces.len());
    for t in faces {
        let g = [map[t[0]] as usize, map[t[1]] as usize, map[t[2]] as usize];
        let collapsed = g[0] == g[1] || g[1] == g[2] || g[0] == g[2];
        if collapsed || flat(&wv, &g) {
            degenerate_faces += 1;
        }
        if !collapsed {
            f.push(g);
        }
    }
    let nf = f.len();
    // half-edges grouped by their smaller vertex (a counting sort, linear), then sorted within
    // each small group; each is one u64: (larger vertex, direction) above its corner 3 t + k
    // (face t, position k), so that the half-edges of one edge are consecutive, sorted by
    // direction, then face
    let mut count = vec![0usize; wv.len() + 1];
    for g in &f {
        for k in 0..3 {
            count[g[k].min(g[(k + 1) % 3]) + 1] += 1;
        }
    }
    for x in 1..count.len() {
        count[x] += count[x - 1];
    }
    assert!(3 * nf <= u32::MAX as usize && 2 * wv.len() <= u32::MAX as usize, "mesh too large: {nf} faces");
    let mut half: Vec<u64> = vec![0; 3 * nf];
    {
        let mut next = count.clone();
        for (t, g) in f.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (g[k], g[(k + 1) % 3]);
                let (lo, hi) = (a.min(b), a.max(b));
                half[next[lo]] = ((2 * hi + usize::from(a > b)) as u64) << 32 | (3 * t + k) as u64;
                next[lo] += 1;
            }
        }
    }
    let edge_of = |h: u64| (h >> 33) as usize; // the larger vertex
    let direction = |h: u64| (h >> 32) & 1;
    let corner = |h: u64| (h & 0xffff_ffff) as usize;
    // oriented: no directed edge twice; the consecutive half-edges of each edge, as (corner,
    // corner, same direction), join faces across it and corners at equal vertices across it
    // (the fans around each vertex), in two union-finds below
    let mut oriented = true;
    let (mut edges, mut boundary_edges, mut all_two) = (0usize, 0usize, true);
    let mut links: Vec<(u32, u32, bool)> = Vec::with_capacity(3 * nf / 2);
    for x in 0..wv.len() {
        let group = &mut half[count[x]..count[x + 1]];
        if group.len() > 1 {
            group.sort_unstable();
        }
        let group = &half[count[x]..count[x + 1]];
        let mut i = 0;
        while i < group.len() {
            let mut j = i + 1;
            while j < group.len() && edge_of(group[j]) == edge_of(group[i]) {
                j += 1;
            }
            edges += 1;
            if group[i..j].windows(2).any(|w| direction(w[0]) == direction(w[1])) {
                oriented = false;
            }
            match j - i {
                1 => {
                    boundary_edges += 1;
                    all_two = false;
                }
                2 => {}
                _ => all_two = false,
            }
            for w in i..j - 1 {
                let same_direction = direction(group[w + 1]) == direction(group[w]);
                links.push((corner(group[w + 1]) as u32, corner(group[w]) as u32, same_direction));
            }
            i = j;
        }
    }
    let closed = edges > 0 && all_two;
    let mut used = vec![false; wv.len()];
    for g in &f {
        for &x in g {
            used[x] = true;
        }
    }
    let used = used.iter().filter(|&&u| u).count();
    let euler = used as i64 - edges as i64 + nf as i64;
    // the components (and the cavities among them) on one thread, the fans on another
    let components_of = || {
            let mut faces_uf = UnionFind::new(nf);
            for &(cx, cy, _) in &links {
                faces_uf.union(cx as usize / 3, cy as usize / 3);
            }
            let components = faces_uf.sets();
            let cavities = if closed && oriented { inward_components(&wv, &f, &faces_uf.labels()) } else { 0 };
            (components, cavities)
        };
    let fans_of = || {
            let mut fans_uf = UnionFind::new(3 * nf);
            let ends = |c: usize| (c, 3 * (c / 3) + (c % 3 + 1) % 3);
            for &(cx, cy, same_direction) in &links {
                let (ex, ey) = (ends(cx as usize), ends(cy as usize));
                fans_uf.union(ex.0, if same_direction { ey.0 } else { ey.1 });
                fans_uf.union(ex.1, if same_direction { ey.1 } else { ey.0 });
            }
            fans_uf.sets()
        };
    let ((components, cavities), fans) =
        if crate::threads::parallel_here() { rayon::join(components_of, fans_of) } else { (components_of(), fans_of()) };
    let vertex_manifold = fans == used;
    let genus = if closed && oriented && vertex_manifold && (2 * components as i64 - euler) % 2 == 0 {
        Some(components as i64 - euler / 2)
    } else {
        None
    };
    let crossings = crossing_limit.map(|limit| if nf == 0 { 0 } else { self_intersections_among(&wv, &f, None, limit).len() });
    MeshTopology { closed, oriented, vertex_manifold, components, cavities, euler, genus, boundary_edges, crossings, merged_vertices,
                   degenerate_faces }
}

/// The components (faces labelled by `label`, each component by one of its faces) whose signed
/// volume (the divergence theorem over their faces, about the mesh's first vertex) is
/// negative.
fn inward_components(v: &[V3], f: &[[usize; 3]], label: &[usize]) -> usize {
    let Some(o) = v.first().copied() else { return 0 };
    let mut vol = vec![0.0f64; f.len()];
    for (g, &l) in f.iter().zip(label) {
        let [a, b, c] = g.map(|x| sub(v[x], o));
        vol[l] += dot(a, cross(b, c));
    }
    (0..f.len()).filter(|&x| label[x] == x && vol[x] < 0.0).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetra() -> (Vec<V3>, Vec<[usize; 3]>) {
        (vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
         vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    }

    #[test]
    fn tetrahedron_is_a_closed_sphere() {
        let (v, f) = tetra();
        let t = mesh_topology(&v, &f, Some(10));
        assert!(t.closed && t.oriented && t.vertex_manifold);
        assert_eq!((t.components, t.euler, t.genus, t.crossings), (1, 2, Some(0), Some(0)));
        assert_eq!(t.cavities, 0);
    }

    #[test]
    fn an_inward_shell_inside_another_is_a_cavity() {
        // a tetrahedron with a smaller one inside it, facing inward (a hollow solid); and the
        // outer one alone turned inside out
        let (v, f) = tetra();
        let mut w = v.clone();
        w.extend(v.iter().map(|p| [0.1 + 0.2 * p[0], 0.1 + 0.2 * p[1], 0.1 + 0.2 * p[2]]));
        let mut g = f.clone();
        g.extend(f.iter().map(|t| [t[0] + 4, t[2] + 4, t[1] + 4]));
        let t = mesh_topology(&w, &g, None);
        assert!(t.closed && t.oriented && t.vertex_manifold);
        assert_eq!((t.components, t.cavities, t.genus), (2, 1, Some(0)));
        let inside_out: Vec<[usize; 3]> = f.iter().map(|t| [t[0], t[2], t[1]]).collect();
        assert_eq!(mesh_topology(&v, &inside_out, None).cavities, 1);
        // not closed: no cavity counted
        assert_eq!(mesh_topology(&v, &f[..3], None).cavities, 0);
    }

    #[test]
    fn open_flipped_and_pinched_meshes() {
        let (v, mut f) = tetra();
        f.pop();
        let t = mesh_topology(&v, &f, None);
        assert!(!t.closed && t.boundary_edges == 3 && t.genus.is_none());
        let (v, mut f) = tetra();
        f[0] = [0, 1, 2];
        assert!(!mesh_topology(&v, &f, None).oriented);
        // two tetrahedra sharing one vertex (a pinch): closed, oriented, not vertex-manifold
        let (mut v, f) = tetra();
        v.extend([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]);
        let mut g = f.clone();
        g.extend([[0, 4, 5], [0, 6, 4], [4, 6, 5], [0, 5, 6]]);
        let t = mesh_topology(&v, &g, None);
        assert!(t.closed && !t.vertex_manifold && t.components == 2);
    }

    #[test]
    fn coincident_groups_in_order_of_first_appearance() {
        let v = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0 + 1e-12, 0.0, 0.0], [0.0, 0.0, 1e-50], [2.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
        assert_eq!(coincident_vertices(&v), vec![vec![0, 3], vec![1, 2, 5]]);
        assert!(coincident_vertices(&v[..2]).is_empty());
        let (w, map) = weld_float32(&v);
        assert_eq!((w.len(), map), (3, vec![0, 1, 1, 0, 2, 1]));
    }

    #[test]
    fn duplicate_positions_are_merged() {
        let (mut v, mut f) = tetra();
        v.push([1.0 + 1e-12, 0.0, 0.0]); // the same float32 point as vertex 1
        f[2] = [4, 2, 3];
        let t = mesh_topology(&v, &f, None);
        assert_eq!(t.merged_vertices, 1);
        assert!(t.closed && t.vertex_manifold && t.genus == Some(0));
        v[4] = [0.5, 0.5, 0.0]; // on the edge 1-2 plane: a separate vertex, the mesh is open
        assert!(!mesh_topology(&v, &f, None).closed);
    }
}
