//! The priced whole-stack programme (`toposlice.topology.stack_topology.best_priced`): the
//! cheapest path over each interspace's ranked list, where a path pays its candidates' costs,
//! a price per handle (one price for a handle whose hole shows on one slice only, another for
//! the others) and a price per piece beyond the first: one for a significant piece, a smaller
//! one for a speck (a piece whose outer contours are all small against the spacing).
//!
//! A dynamic programme over slices. Its state after slice `k` is what the prices still depend
//! on: the connectivity label of each contour of slice `k` through the surface below, what
//! each label's piece holds (a significant contour, only specks, or neither: a cavity), whether
//! a significant piece and whether a speck has closed below, and the group of each contour just
//! below the slice (its component in the interspace
//! below, or its end region on the first slice). Genus is the cycle count of the Reeb graph
//! (components as nodes, contours as edges), so it only grows along the sweep: a component's
//! edge to a lower contour already connected to it closes a cycle, and the cycle is short when
//! the two are already connected through this interspace and the groups just below alone.

use rustc_hash::FxHashMap as HashMap;

use crate::error::{CoreError, Result};

/// One candidate of a list: its cost and its components (lower contours, upper contours).
pub type Listed = (f64, Vec<(Vec<usize>, Vec<usize>)>);

/// The prices (each finite and ≥ 0).
#[derive(Debug, Clone, Copy)]
pub struct Prices {
    /// per handle whose hole shows on two slices or more
    pub handle: f64,
    /// per handle whose hole shows on one slice only
    pub short_handle: f64,
    /// per significant piece beyond the first
    pub component: f64,
    /// per speck beyond the first piece (a piece with outer contours, all of them specks)
    pub speck: f64,
}

/// What a contour makes of its piece (see [`StackShape::levels`]).
pub const CAVITY: u8 = 0;
pub const SPECK: u8 = 1;
pub const SIGNIFICANT: u8 = 2;

/// The stack the lists belong to.
#[derive(Debug, Clone)]
pub struct StackShape {
    /// contours of each slice, lowest first
    pub sizes: Vec<usize>,
    /// the first slice's contours' labels (their end region, numbered in order of first use)
    pub start: Vec<usize>,
    /// the last slice's end region of each contour (None: each contour capped alone)
    pub last_group: Option<Vec<usize>>,
    /// per slice, what each contour makes of its piece: [`SIGNIFICANT`], [`SPECK`] or
    /// [`CAVITY`] (None: every contour significant); a piece is what its most telling contour is
    pub levels: Vec<Option<Vec<u8>>>,
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
struct State {
    labels: Vec<u32>,
    levels: Vec<u8>,
    closed_significant: bool,
    closed_speck: bool,
    groups: Vec<u32>,
}

fn find(p: &mut [usize], mut x: usize) -> usize {
    while p[x] != x {
        p[x] = p[p[x]];
        x = p[x];
    }
    x
}

/// Joins a contour to a component (or a cap): `edge` in the connectivity `parent`, `near_edge`
/// (the contour's group just below, the component) in `near`. Returns (the edge closes a
/// cycle, the cycle is short: its ends were already joined through the groups just below).
fn link(parent: &mut [usize], near: &mut [usize], edge: (usize, usize), near_edge: (usize, usize)) -> (bool, bool) {
    let (a, b) = (find(parent, edge.0), find(parent, edge.1));
    let (na, nb) = (find(near, near_edge.0), find(near, near_edge.1));
    if a != b {
        parent[a] = b;
    }
    if na != nb {
        near[na] = nb;
    }
    (a == b, a == b && na == nb)
}

/// What one interspace does: the pieces it closes (significant, specks), the handles it makes
/// and how many of them are short.
struct Step {
    closed: (usize, usize),
    handles: usize,
    short: usize,
}

/// The working arrays of [`step`], kept from one call to the next (a programme makes a step
/// per state and candidate).
#[derive(Default)]
struct Scratch {
    parent: Vec<usize>,
    near: Vec<usize>,
    up_group: Vec<usize>,
    level: Vec<u8>,
    up_roots: Vec<usize>,
    is_up: Vec<bool>,
    seen: Vec<bool>,
    relabel: Vec<u32>,
    regroup: Vec<u32>,
}

/// `v` as `0..n` (an identity map, the nodes of a union-find).
fn identity(v: &mut Vec<usize>, n: usize) {
    v.clear();
    v.extend(0..n);
}

/// `v` as `n` copies of `x`.
fn filled<T: Copy>(v: &mut Vec<T>, n: usize, x: T) {
    v.clear();
    v.resize(n, x);
}

/// One interspace: the state after it, and what it did.
fn step(st: &State, comps: &[(Vec<usize>, Vec<usize>)], n_upper: usize, lv_upper: Option<&[u8]>,
        sc: &mut Scratch) -> Result<(State, Step)> {
    let r = st.labels.iter().map(|&x| x as usize + 1).max().unwrap_or(0);
    let nc = comps.len();
    let g = st.groups.iter().map(|&x| x as usize + 1).max().unwrap_or(0);
    let nodes = r + nc + n_upper;
    let Scratch { parent, near, up_group, level, up_roots, is_up, seen, relabel, regroup } = sc;
    identity(parent, nodes);
    identity(near, g + nc);
    let (mut handles, mut short) = (0, 0);
    let base = r + nc;
    filled(up_group, n_upper, usize::MAX);
    for (c, (lower, upper)) in comps.iter().enumerate() {
        let node = r + c;
        for &j in lower {
            if j >= st.labels.len() {
                return Err(CoreError::Internal(format!("lower contour {j} of a candidate is out of range")));
            }
            let (h, sh) = link(parent, near, (st.labels[j] as usize, node), (st.groups[j] as usize, g + c));
            handles += h as usize;
            short += sh as usize;
        }
        let rn = find(parent, node);
        for &j in upper {
            if j >= n_upper {
                return Err(CoreError::Internal(format!("upper contour {j} of a candidate is out of range")));
            }
            parent[base + j] = rn;
            up_group[j] = c;
        }
    }
    if up_group.contains(&usize::MAX) {
        return Err(CoreError::Internal("a candidate leaves an upper contour out".into()));
    }
    filled(level, nodes, CAVITY);
    for x in 0..r {
        let root = find(parent, x);
        level[root] = level[root].max(st.levels[x]);
    }
    up_roots.clear();
    for j in 0..n_upper {
        let root = find(parent, base + j);
        up_roots.push(root);
        level[root] = level[root].max(lv_upper.map_or(SIGNIFICANT, |l| l[j]));
    }
    filled(is_up, nodes, false);
    for &root in up_roots.iter() {
        is_up[root] = true;
    }
    filled(seen, nodes, false);
    let mut closed = (0, 0);
    for x in 0..r {
        let root = find(parent, x);
        if !seen[root] {
            seen[root] = true;
            if !is_up[root] {
                match level[root] {
                    SIGNIFICANT => closed.0 += 1,
                    SPECK => closed.1 += 1,
                    _ => {}
                }
            }
        }
    }
    // the upper contours' roots and components numbered in order of first appearance
    filled(relabel, nodes, u32::MAX);
    let mut levels = Vec::new();
    let labels: Vec<u32> = up_roots.iter().map(|&root| {
        if relabel[root] == u32::MAX {
            relabel[root] = levels.len() as u32;
            levels.push(level[root]);
        }
        relabel[root]
    }).collect();
    filled(regroup, nc, u32::MAX);
    let mut n_groups = 0u32;
    let groups: Vec<u32> = up_group.iter().map(|&c| {
        if regroup[c] == u32::MAX {
            regroup[c] = n_groups;
            n_groups += 1;
        }
        regroup[c]
    }).collect();
    let state = State { labels, levels, closed_significant: st.closed_significant || closed.0 > 0,
                        closed_speck: st.closed_speck || closed.1 > 0, groups };
    Ok((state, Step { closed, handles, short }))
}

/// What the top adds: the pieces open there once capped (significant, specks), the handles the
/// caps close and how many of them are short.
fn top_caps(st: &State, last_group: Option<&[usize]>) -> Step {
    let r = st.labels.iter().map(|&x| x as usize + 1).max().unwrap_or(0);
    let caps = last_group.map(|l| l.iter().map(|&x| x + 1).max().unwrap_or(0)).unwrap_or(0);
    let g = st.groups.iter().map(|&x| x as usize + 1).max().unwrap_or(0);
    let mut uf: Vec<usize> = (0..r + caps).collect();
    let mut near: Vec<usize> = (0..g + caps).collect();
    let (mut handles, mut short) = (0, 0);
    if let Some(last) = last_group {
        for ((&lab, &grp), &cap) in st.labels.iter().zip(&st.groups).zip(last) {
            let (h, sh) = link(&mut uf, &mut near, (lab as usize, r + cap), (grp as usize, g + cap));
            handles += h as usize;
            short += sh as usize;
        }
    }
    let mut open = vec![None; r + caps];
    for x in 0..r {
        let root = find(&mut uf, x);
        open[root] = Some(open[root].unwrap_or(CAVITY).max(st.levels[x]));
    }
    let count = |l: u8| open.iter().filter(|&&o| o == Some(l)).count();
    Step { closed: (count(SIGNIFICANT), count(SPECK)), handles, short }
}

/// The checked inputs' start: the state below the first slice (each contour labelled by its
/// end region).
fn start_state(shape: &StackShape, lists: &[Vec<Listed>]) -> Result<State> {
    let n_its = lists.len();
    if shape.sizes.len() != n_its + 1 || shape.levels.len() != shape.sizes.len()
        || shape.levels.iter().zip(&shape.sizes).any(|(l, &n)| l.as_ref().is_some_and(|l| l.len() != n || l.iter().any(|&x| x > SIGNIFICANT)))
    {
        return Err(CoreError::Internal("the priced programme's lists do not fit the stack".into()));
    }
    if lists.iter().any(|l| l.is_empty()) {
        return Err(CoreError::Internal("an interspace's list is empty".into()));
    }
    if shape.start.len() != shape.sizes[0] || shape.last_group.as_ref().is_some_and(|l| l.len() != shape.sizes[n_its]) {
        return Err(CoreError::Internal("the end regions do not fit the stack".into()));
    }
    let labels: Vec<u32> = shape.start.iter().map(|&x| x as u32).collect();
    let nl = shape.start.iter().map(|&x| x + 1).max().unwrap_or(0);
    let mut levels = vec![CAVITY; nl];
    for (j, &lab) in shape.start.iter().enumerate() {
        levels[lab] = levels[lab].max(shape.levels[0].as_ref().map_or(SIGNIFICANT, |l| l[j]));
    }
    Ok(State { groups: labels.clone(), labels, levels, closed_significant: false, closed_speck: false })
}

/// What a step's handles and closed pieces cost.
fn step_price(s: &Step, prices: Prices) -> f64 {
    prices.handle * (s.handles - s.short) as f64 + prices.short_handle * s.short as f64
        + prices.component * s.closed.0 as f64 + prices.speck * s.closed.1 as f64
}

/// What a path that ends in state `st` pays at the top: the caps' handles and pieces, less the
/// first piece of the surface, which is free (a significant one if there is one, else a speck).
fn top_price(st: &State, shape: &StackShape, prices: Prices) -> f64 {
    let top = top_caps(st, shape.last_group.as_deref());
    let first = if top.closed.0 >= 1 || st.closed_significant {
        prices.component
    } else if top.closed.1 >= 1 || st.closed_speck {
        prices.speck
    } else {
        0.0
    };
    step_price(&top, prices) - first
}

/// The max-marginals of the priced programme: `out[i][j]` is the least priced cost of a path
/// over `lists` whose candidate at interspace `i` is `lists[i][j]` (what the whole-stack choice
/// would cost if that interspace took that candidate). The least entry of every row is the
/// programme's optimum ([`priced_programme`]'s cost), reached at its path's candidate.
///
/// The forward pass of [`priced_programme`] that keeps each layer's states and transitions,
/// then a backward pass of the least cost from each state to the top: a transition from state
/// `s` by candidate `j` to `t` lies on paths costing at best `forward(s) + its cost +
/// backward(t)`.
pub fn priced_marginals(shape: &StackShape, lists: &[Vec<Listed>], prices: Prices,
                        deadline: Option<std::time::Instant>) -> Result<Vec<Vec<f64>>> {
    let start = start_state(shape, lists)?;
    let mut sc = Scratch::default();
    let mut states: Vec<State> = vec![start];
    let mut forward: Vec<f64> = vec![0.0];
    // per interspace: (from, candidate, to, cost of the step) and the layer's forward costs
    let mut layers: Vec<(Vec<(u32, u32, u32, f64)>, Vec<f64>)> = Vec::with_capacity(lists.len());
    for (i, list) in lists.iter().enumerate() {
        let n_up = shape.sizes[i + 1];
        let lv = shape.levels[i + 1].as_deref();
        let mut index: HashMap<State, u32> = HashMap::default();
        let mut next: Vec<State> = Vec::new();
        let mut next_cost: Vec<f64> = Vec::new();
        let mut edges = Vec::with_capacity(states.len() * list.len());
        for (s, st) in states.iter().enumerate() {
            if s % 64 == 0 && deadline.is_some_and(|d| std::time::Instant::now() >= d) {
                return Err(CoreError::TooLarge(format!("the priced programme ran out of time at interspace {i}")));
            }
            for (j, (c, comps)) in list.iter().enumerate() {
                let (new, did) = step(st, comps, n_up, lv, &mut sc)?;
                let w = c + step_price(&did, prices);
                let t = match index.get(&new) {
                    Some(&t) => t,
                    None => {
                        let t = next.len() as u32;
                        index.insert(new.clone(), t);
                        next.push(new);
                        next_cost.push(f64::INFINITY);
                        t
                    }
                };
                let v = forward[s] + w;
                if v < next_cost[t as usize] {
                    next_cost[t as usize] = v;
                }
                edges.push((s as u32, j as u32, t, w));
            }
        }
        layers.push((edges, std::mem::replace(&mut forward, next_cost)));
        states = next;
    }
    let mut backward: Vec<f64> = states.iter().map(|st| top_price(st, shape, prices)).collect();
    let mut out: Vec<Vec<f64>> = lists.iter().map(|l| vec![f64::INFINITY; l.len()]).collect();
    for (i, (edges, fwd)) in layers.iter().enumerate().rev() {
        let mut back = vec![f64::INFINITY; fwd.len()];
        for &(s, j, t, w) in edges {
            let rest = w + backward[t as usize];
            if rest < back[s as usize] {
                back[s as usize] = rest;
            }
            let through = fwd[s as usize] + rest;
            if through < out[i][j as usize] {
                out[i][j as usize] = through;
            }
        }
        backward = back;
    }
    Ok(out)
}

/// The outcome of [`priced_programme`].
#[derive(Debug, Clone)]
pub struct PricedPath {
    /// the least priced cost
    pub cost: f64,
    /// the index in its list of each interspace's candidate
    pub path: Vec<usize>,
    /// `prefix[i]`: the least priced cost of any path over interspaces `0 .. i-1`, less
    /// what the top gives back for the pieces closed on it ([`credit`]): every path through
    /// interspace `i` costs at least `prefix[i]` plus what its candidates from `i` on cost
    pub prefix: Vec<f64>,
}

/// What the top gives back to a path in state `st` for the pieces already closed (the first
/// piece is free): the significant price if a significant piece has closed, else the speck
/// price if a speck has. Whatever the path does later, it pays at least its final refund
/// less this: if the refund is bigger (a significant piece after specks, or the first piece
/// closing later), the piece it is for is charged later too.
fn credit(st: &State, prices: Prices) -> f64 {
    if st.closed_significant {
        prices.component
    } else if st.closed_speck {
        prices.speck
    } else {
        0.0
    }
}

/// Whether `val` reached by `path` (or by `path` then `step`) beats `old`: cheaper, or equal
/// within 1e-12 and lexicographically smaller.
fn better(val: f64, path: &[u32], step: Option<u32>, old: Option<&(f64, Vec<u32>)>) -> bool {
    match old {
        None => true,
        Some((o, op)) => {
            val < o - 1e-12
                || ((val - o).abs() <= 1e-12 && match step {
                    None => path < op.as_slice(),
                    Some(j) => path.iter().copied().chain([j]).lt(op.iter().copied()),
                })
        }
    }
}

/// The cheapest priced path over `lists` (each non-empty). Ties go to the lexicographically
/// smallest path (the order of the lists).
pub fn priced_programme(shape: &StackShape, lists: &[Vec<Listed>], prices: Prices) -> Result<PricedPath> {
    priced_programme_until(shape, lists, prices, None)
}

/// [`priced_programme`] that gives up at the wall-clock `deadline` (a [`CoreError::TooLarge`]):
/// its states can grow as the product of the lists' lengths.
pub fn priced_programme_until(shape: &StackShape, lists: &[Vec<Listed>], prices: Prices,
                              deadline: Option<std::time::Instant>) -> Result<PricedPath> {
    let n_its = lists.len();
    let start = start_state(shape, lists)?;
    let mut sc = Scratch::default();
    let price = |s: &Step| step_price(s, prices);
    let mut layer: HashMap<State, (f64, Vec<u32>)> = HashMap::default();
    layer.insert(start, (0.0, Vec::new()));
    let mut prefix = Vec::with_capacity(n_its);
    for (i, list) in lists.iter().enumerate() {
        // a path's cost so far, less the first piece's price where a piece has closed below
        // (the top gives that back, see below): a lower bound on every completion's cost
        // before interspace i's candidate and what follows it
        prefix.push(layer.iter().map(|(st, v)| v.0 - credit(st, prices)).fold(f64::INFINITY, f64::min));
        let n_up = shape.sizes[i + 1];
        let lv = shape.levels[i + 1].as_deref();
        let mut next: HashMap<State, (f64, Vec<u32>)> = HashMap::default();
        // states in a fixed order, so that the result does not depend on the hash order
        let mut states: Vec<(&State, &(f64, Vec<u32>))> = layer.iter().collect();
        states.sort_by(|a, b| a.1 .1.cmp(&b.1 .1));
        for (n_state, (st, (cost, path))) in states.into_iter().enumerate() {
            if n_state % 64 == 0 && deadline.is_some_and(|d| std::time::Instant::now() >= d) {
                return Err(CoreError::TooLarge(format!("the priced programme ran out of time at interspace {i}")));
            }
            for (j, (c, comps)) in list.iter().enumerate() {
                let (new, did) = step(st, comps, n_up, lv, &mut sc)?;
                let val = cost + c + price(&did);
                if better(val, path, Some(j as u32), next.get(&new)) {
                    let mut p = path.clone(); // the path is copied only when it is kept
                    p.push(j as u32);
                    next.insert(new, (val, p));
                }
            }
        }
        layer = next;
    }
    let mut best: Option<(f64, Vec<u32>)> = None;
    for (st, (cost, path)) in &layer {
        let val = cost + top_price(st, shape, prices);
        if better(val, path, None, best.as_ref()) {
            best = Some((val, path.clone()));
        }
    }
    let (cost, path) = best.ok_or_else(|| CoreError::Internal("the priced programme found no path".into()))?;
    Ok(PricedPath { cost, path: path.into_iter().map(|x| x as usize).collect(), prefix })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(sizes: &[usize]) -> StackShape {
        StackShape { sizes: sizes.to_vec(), start: (0..sizes[0]).collect(), last_group: None, levels: vec![None; sizes.len()] }
    }

    #[test]
    fn a_split_then_a_merge_is_a_short_handle() {
        let sh = shape(&[1, 2, 1]);
        let split = vec![(vec![0], vec![0, 1])];
        let merge = vec![(vec![0, 1], vec![0])];
        let apart = vec![(vec![0], vec![0]), (vec![], vec![1])];
        let ends = vec![(vec![0], vec![0]), (vec![1], vec![])];
        let lists = vec![vec![(1.0, split), (1.5, apart)], vec![(1.0, merge), (1.5, ends)]];
        let free = Prices { handle: 0.0, short_handle: 0.0, component: 0.0, speck: 0.0 };
        assert_eq!(priced_programme(&sh, &lists, free).unwrap().path, vec![0, 0]);
        // a short handle priced 2: cheaper to start and end a contour (2 × 0.5 more)
        let dear = Prices { handle: 0.0, short_handle: 2.0, component: 0.0, speck: 0.0 };
        let got = priced_programme(&sh, &lists, dear).unwrap();
        assert!(got.path != vec![0, 0]);
        // a tall-handle price does not touch it
        let tall = Prices { handle: 5.0, short_handle: 0.0, component: 0.0, speck: 0.0 };
        assert_eq!(priced_programme(&sh, &lists, tall).unwrap().path, vec![0, 0]);
    }

    #[test]
    fn a_speck_pays_its_own_price_and_the_first_piece_is_free() {
        // a contour and a speck beside it, on two slices: joined (one piece) or apart (two)
        let mut sh = shape(&[2, 2]);
        sh.levels = vec![Some(vec![SIGNIFICANT, SPECK]); 2];
        let apart = vec![(vec![0], vec![0]), (vec![1], vec![1])];
        let joined = vec![(vec![0, 1], vec![0, 1])];
        let lists = vec![vec![(1.0, apart), (1.5, joined)]];
        let p = |component: f64, speck: f64| Prices { handle: 0.0, short_handle: 0.0, component, speck };
        assert_eq!(priced_programme(&sh, &lists, p(0.0, 0.0)).unwrap().path, vec![0]);
        // the speck's piece is priced by `speck`, not by `component`
        assert_eq!(priced_programme(&sh, &lists, p(5.0, 0.25)).unwrap().path, vec![0]);
        let got = priced_programme(&sh, &lists, p(0.0, 1.0)).unwrap();
        assert_eq!(got.path, vec![1]);
        assert!((got.cost - 1.5).abs() < 1e-12);
        // two specks alone: the first is free
        sh.levels = vec![Some(vec![SPECK, SPECK]); 2];
        let got = priced_programme(&sh, &lists, p(0.0, 0.25)).unwrap();
        assert_eq!(got.path, vec![0]);
        assert!((got.cost - 1.25).abs() < 1e-12);
    }

    #[test]
    fn the_prefix_bounds_every_path_from_below() {
        // a big contour and two specks: the big one may close first (below the top) and leave
        // only specks, so the prefix must allow for the first piece's price that the top gives
        // back (the cheapest prefix, (1, _), closes it; the path (1, 1) costs 0.1 + 0.5 + speck)
        let mut sh = shape(&[3, 2, 1]);
        sh.levels = vec![Some(vec![SIGNIFICANT, SPECK, SPECK]), Some(vec![SPECK, SPECK]), Some(vec![SPECK])];
        let l0 = vec![(0.5, vec![(vec![0], vec![0]), (vec![1], vec![1]), (vec![2], vec![])]),
                      (0.1, vec![(vec![0], vec![]), (vec![1, 2], vec![0, 1])]),
                      (2.0, vec![(vec![0, 1, 2], vec![0, 1])])];
        let l1 = vec![(0.25, vec![(vec![0], vec![]), (vec![1], vec![0])]),
                      (0.5, vec![(vec![0, 1], vec![0])])];
        let lists = vec![l0, l1];
        for prices in [Prices { handle: 1.0, short_handle: 3.0, component: 3.0, speck: 1.0 },
                       Prices { handle: 0.0, short_handle: 0.0, component: 2.0, speck: 0.5 },
                       Prices { handle: 0.0, short_handle: 0.0, component: 0.5, speck: 2.0 }] {
            let prefix = priced_programme(&sh, &lists, prices).unwrap().prefix;
            for a in 0..lists[0].len() {
                for b in 0..lists[1].len() {
                    let one = vec![vec![lists[0][a].clone()], vec![lists[1][b].clone()]];
                    let cost = priced_programme(&sh, &one, prices).unwrap().cost;
                    let rest = [lists[0][a].0 + lists[1][b].0, lists[1][b].0];
                    for i in 0..2 {
                        assert!(prefix[i] + rest[i] <= cost + 1e-12, "path ({a}, {b}), interspace {i}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_marginals_are_the_best_path_through_each_candidate() {
        // every pair of candidates of two interspaces, priced alone: the marginal of (i, j) is the
        // least over the paths through it, and each row's least is the programme's optimum
        let mut sh = shape(&[3, 2, 1]);
        sh.levels = vec![Some(vec![SIGNIFICANT, SPECK, SPECK]), Some(vec![SPECK, SIGNIFICANT]), Some(vec![SPECK])];
        let l0 = vec![(0.5, vec![(vec![0], vec![0]), (vec![1], vec![1]), (vec![2], vec![])]),
                      (0.1, vec![(vec![0], vec![]), (vec![1, 2], vec![0, 1])]),
                      (0.3, vec![(vec![0, 1], vec![0]), (vec![2], vec![1])]),
                      (2.0, vec![(vec![0, 1, 2], vec![0, 1])])];
        let l1 = vec![(0.25, vec![(vec![0], vec![]), (vec![1], vec![0])]),
                      (0.5, vec![(vec![0, 1], vec![0])]),
                      (0.05, vec![(vec![0], vec![0]), (vec![1], vec![])])];
        let lists = vec![l0, l1];
        for prices in [Prices { handle: 1.0, short_handle: 3.0, component: 3.0, speck: 1.0 },
                       Prices { handle: 0.0, short_handle: 0.0, component: 2.0, speck: 0.5 },
                       Prices { handle: 0.5, short_handle: 0.25, component: 0.5, speck: 2.0 }] {
            let got = priced_marginals(&sh, &lists, prices, None).unwrap();
            let mut brute = vec![vec![f64::INFINITY; 4], vec![f64::INFINITY; 3]];
            for a in 0..lists[0].len() {
                for b in 0..lists[1].len() {
                    let one = vec![vec![lists[0][a].clone()], vec![lists[1][b].clone()]];
                    let cost = priced_programme(&sh, &one, prices).unwrap().cost;
                    brute[0][a] = brute[0][a].min(cost);
                    brute[1][b] = brute[1][b].min(cost);
                }
            }
            let best = priced_programme(&sh, &lists, prices).unwrap();
            for i in 0..2 {
                for (g, w) in got[i].iter().zip(&brute[i]) {
                    assert!((g - w).abs() < 1e-12, "interspace {i}: {g} against {w}");
                }
                let least = got[i].iter().cloned().fold(f64::INFINITY, f64::min);
                assert!((least - best.cost).abs() < 1e-12);
                assert!((got[i][best.path[i]] - best.cost).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn the_marginals_equal_brute_force_on_random_lists() {
        let mut g = crate::testing::XorShift(0x2545_f491_4f6c_dd1d);
        let mut rnd = |n: usize| (g.next_u64() % n as u64) as usize;
        for _ in 0..200 {
            let sizes: Vec<usize> = (0..4).map(|_| 1 + rnd(3)).collect();
            let mut sh = shape(&sizes);
            sh.levels = sizes.iter().map(|&n| Some((0..n).map(|_| rnd(3) as u8).collect())).collect();
            let lists: Vec<Vec<Listed>> = (0..3).map(|i| {
                (0..1 + rnd(3)).map(|_| {
                    let k = 1 + rnd(3);
                    let mut comps = vec![(Vec::new(), Vec::new()); k];
                    for j in 0..sizes[i] {
                        comps[rnd(k)].0.push(j);
                    }
                    for j in 0..sizes[i + 1] {
                        comps[rnd(k)].1.push(j);
                    }
                    comps.retain(|c: &(Vec<usize>, Vec<usize>)| !c.0.is_empty() || !c.1.is_empty());
                    (rnd(100) as f64 / 50.0, comps)
                }).collect()
            }).collect();
            let prices = Prices { handle: rnd(3) as f64 * 0.5, short_handle: rnd(4) as f64, component: rnd(4) as f64,
                                  speck: rnd(3) as f64 * 0.5 };
            let got = priced_marginals(&sh, &lists, prices, None).unwrap();
            let mut brute: Vec<Vec<f64>> = lists.iter().map(|l| vec![f64::INFINITY; l.len()]).collect();
            for a in 0..lists[0].len() {
                for b in 0..lists[1].len() {
                    for c in 0..lists[2].len() {
                        let one = vec![vec![lists[0][a].clone()], vec![lists[1][b].clone()], vec![lists[2][c].clone()]];
                        let cost = priced_programme(&sh, &one, prices).unwrap().cost;
                        for (i, j) in [(0, a), (1, b), (2, c)] {
                            brute[i][j] = brute[i][j].min(cost);
                        }
                    }
                }
            }
            for i in 0..3 {
                for (g, w) in got[i].iter().zip(&brute[i]) {
                    assert!((g - w).abs() < 1e-9, "{sizes:?} interspace {i}: {g} against {w}");
                }
            }
        }
    }

    #[test]
    fn bad_lists_are_errors_not_panics() {
        let sh = shape(&[1, 1]);
        let bad = vec![vec![(1.0, vec![(vec![3], vec![0])])]];
        let p = Prices { handle: 0.0, short_handle: 0.0, component: 0.0, speck: 0.0 };
        assert!(priced_programme(&sh, &bad, p).is_err());
        assert!(priced_programme(&sh, &[vec![]], p).is_err());
        assert!(priced_programme(&sh, &[], p).is_err());
        assert!(priced_marginals(&sh, &bad, p, None).is_err());
        assert!(priced_marginals(&sh, &[], p, None).is_err());
    }
}
