//! Transforms of one side (SPEC §4): an E0 set closed under descendants and a valid block
//! partition of the survivors, generated lazily without ever producing an invalid one.
//!
//! # How validity is decided without trial joins
//!
//! Look at a slice as the tree of its *regions* (the VHC region outside everything, and the
//! region just inside each contour): contour `j` is the edge between region `j` and the region
//! of its parent. Both e1 operators (E1_SI and E1_PC) join two contours that border one common
//! region, and the effect on the region tree is a *fold*: the two edges become one and their
//! far ends become one region. A block partition is therefore valid exactly when the survivors'
//! region tree maps onto some tree `Q` by a graph morphism (root to root, edges to edges) whose
//! edge fibres are the blocks; `Q` is the reduced tree. (Folding is confluent, and a locally
//! injective morphism of trees is injective, so a partition that leaves two contours of a block
//! unjoined has no such morphism.)
//!
//! The generator builds that morphism contour by contour, parents first: a surviving contour
//! whose parent region sits at node `x` of `Q` either vanishes (E0, with its subtree), folds onto
//! an edge of `Q` at `x` that already exists (a child edge of `x`, or the edge from `x` to its
//! parent), or opens a new edge below `x`. Every sequence of choices is a valid transform and
//! every transform arises from exactly one sequence (blocks are numbered by first appearance).

use crate::error::Side;
use crate::tree::ContourTree;
use std::sync::Arc;

/// Fate of one contour under a transform.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fate {
    /// Marked E0 itself or removed with an ancestor: an e0 singular point.
    Vanish,
    /// Member of block `b`.
    Block(u32),
}

/// One transform of a side, as plain data.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Transform {
    /// Per input contour: its fate.
    pub fate: Vec<Fate>,
    /// The reduced tree: per block, its parent block (`None` for the VHC).
    pub block_parent: Vec<Option<u32>>,
}

impl Transform {
    pub fn num_blocks(&self) -> usize {
        self.block_parent.len()
    }
    /// Contours of the E0 set (ascending).
    pub fn e0(&self) -> Vec<usize> {
        self.fate.iter().enumerate().filter(|(_, f)| **f == Fate::Vanish).map(|(j, _)| j).collect()
    }
    /// Members of each block (ascending within a block).
    pub fn blocks(&self) -> Vec<Vec<usize>> {
        let mut b = vec![Vec::new(); self.block_parent.len()];
        for (j, f) in self.fate.iter().enumerate() {
            if let Fate::Block(k) = f {
                b[*k as usize].push(j);
            }
        }
        b
    }
}

const REMOVED: u32 = u32::MAX; // option index recorded for contours removed with an ancestor

/// Lazy, resumable generator of the transforms of one side, optionally restricted to
/// exactly `target` blocks. Memory is O(number of contours).
#[derive(Debug, Clone)]
pub struct TransformGen {
    tree: Arc<ContourTree>,
    target: Option<usize>,
    /// per position in `tree.order()`: the option applied
    opt: Vec<u32>,
    /// per contour: its fate under the current partial assignment
    fate: Vec<Fate>,
    /// per contour: the node of Q its inner region maps to (0 = root of Q)
    rmap: Vec<u32>,
    /// parent of each node of Q (node b+1 is block b); index 0 unused
    qpar: Vec<u32>,
    /// number of unprocessed contours not removed with an ancestor
    alive: usize,
    started: bool,
    done: bool,
}

impl TransformGen {
    pub fn new(tree: Arc<ContourTree>, target: Option<usize>) -> Self {
        let n = tree.len();
        TransformGen {
            tree,
            target,
            opt: vec![0; n],
            fate: vec![Fate::Vanish; n],
            rmap: vec![0; n],
            qpar: vec![0; 1],
            alive: n,
            started: false,
            done: false,
        }
    }

    pub fn tree(&self) -> &ContourTree {
        &self.tree
    }

    fn made(&self) -> usize {
        self.qpar.len() - 1
    }

    fn feasible(&self) -> bool {
        match self.target {
            None => true,
            Some(c) => self.made() <= c && self.made() + self.alive >= c,
        }
    }

    /// Q node the parent region of contour `j` maps to, or None if the parent vanished.
    fn parent_node(&self, j: usize) -> Option<u32> {
        match self.tree.parent(j) {
            None => Some(0),
            Some(p) => match self.fate[p] {
                Fate::Vanish => None,
                Fate::Block(_) => Some(self.rmap[p]),
            },
        }
    }

    /// Existing child nodes of Q node `x`, the `k`-th (ascending), if any.
    fn kth_child(&self, x: u32, k: usize) -> Option<u32> {
        let mut seen = 0;
        for y in 1..self.qpar.len() {
            if self.qpar[y] == x {
                if seen == k {
                    return Some(y as u32);
                }
                seen += 1;
            }
        }
        None
    }

    fn num_children(&self, x: u32) -> usize {
        self.qpar[1..].iter().filter(|&&p| p == x).count()
    }

    /// Applies the first feasible option `>= start` at position `i`. Options for a surviving
    /// contour over Q node `x`: 0 = new block; 1..=K = fold onto the K existing child edges of
    /// `x`; K+1 = fold onto the edge above `x` (if `x` is not the root); last = E0.
    fn try_from(&mut self, i: usize, start: u32) -> bool {
        let j = self.tree.order()[i];
        let x = match self.parent_node(j) {
            None => {
                if start > 0 {
                    return false;
                }
                self.opt[i] = REMOVED;
                self.fate[j] = Fate::Vanish;
                return self.feasible();
            }
            Some(x) => x,
        };
        let k_children = self.num_children(x) as u32;
        let has_up = x != 0;
        let n_opts = 1 + k_children + has_up as u32 + 1;
        let mut o = start;
        while o < n_opts {
            self.alive -= 1;
            if o == 0 {
                self.qpar.push(x);
                let b = self.made() as u32; // node index of the new block
                self.fate[j] = Fate::Block(b - 1);
                self.rmap[j] = b;
            } else if o <= k_children {
                let y = self.kth_child(x, (o - 1) as usize).expect("child exists");
                self.fate[j] = Fate::Block(y - 1);
                self.rmap[j] = y;
            } else if has_up && o == k_children + 1 {
                self.fate[j] = Fate::Block(x - 1);
                self.rmap[j] = self.qpar[x as usize];
            } else {
                self.fate[j] = Fate::Vanish;
                self.alive -= self.tree.subtree_size(j) - 1;
            }
            self.opt[i] = o;
            if self.feasible() {
                return true;
            }
            self.undo(i);
            o += 1;
        }
        false
    }

    fn undo(&mut self, i: usize) {
        let j = self.tree.order()[i];
        let o = self.opt[i];
        if o == REMOVED {
            return;
        }
        self.alive += 1;
        match self.fate[j] {
            Fate::Vanish => self.alive += self.tree.subtree_size(j) - 1,
            Fate::Block(_) => {
                if o == 0 {
                    self.qpar.pop();
                }
            }
        }
    }

    fn descend(&mut self, mut i: usize) -> bool {
        let n = self.tree.len();
        while i < n {
            if self.try_from(i, 0) {
                i += 1;
                continue;
            }
            // backtrack
            loop {
                if i == 0 {
                    self.done = true;
                    return false;
                }
                i -= 1;
                let o = self.opt[i];
                self.undo(i);
                if o != REMOVED && self.try_from(i, o + 1) {
                    i += 1;
                    break;
                }
            }
        }
        true
    }

    /// Moves to the next transform; false when there is none left.
    pub fn advance(&mut self) -> bool {
        if self.done {
            return false;
        }
        let n = self.tree.len();
        if !self.started {
            self.started = true;
            if !self.feasible() {
                self.done = true;
                return false;
            }
            if n == 0 {
                return true;
            }
            return self.descend(0);
        }
        let mut i = n;
        loop {
            if i == 0 {
                self.done = true;
                return false;
            }
            i -= 1;
            let o = self.opt[i];
            self.undo(i);
            if o != REMOVED && self.try_from(i, o + 1) {
                return self.descend(i + 1);
            }
        }
    }

    /// Fate of every contour in the current transform.
    pub fn fate(&self) -> &[Fate] {
        &self.fate
    }

    /// Number of blocks of the current transform.
    pub fn num_blocks(&self) -> usize {
        self.made()
    }

    /// The reduced tree of the current transform (parent block per block).
    pub fn block_parents_into(&self, out: &mut Vec<Option<u32>>) {
        out.clear();
        out.extend(self.qpar[1..].iter().map(|&p| if p == 0 { None } else { Some(p - 1) }));
    }

    /// The current transform as owned data.
    pub fn current(&self) -> Transform {
        let mut bp = Vec::new();
        self.block_parents_into(&mut bp);
        Transform { fate: self.fate.clone(), block_parent: bp }
    }
}

impl Iterator for TransformGen {
    type Item = Transform;
    fn next(&mut self) -> Option<Transform> {
        if self.advance() {
            Some(self.current())
        } else {
            None
        }
    }
}

/// Kind of a singular point (SPEC §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SingularKind {
    E0,
    E1Si,
    E1Pc,
}

impl SingularKind {
    pub fn name(self) -> &'static str {
        match self {
            SingularKind::E0 => "e0",
            SingularKind::E1Si => "e1_si",
            SingularKind::E1Pc => "e1_pc",
        }
    }
}

/// One singular point of a candidate.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct SingularPoint {
    pub kind: SingularKind,
    pub side: Side,
    /// For e0: the vanishing contour alone. For e1: the input contours of the two contours
    /// that join (`joined.0` then `joined.1`), ascending within each.
    pub joined: (Vec<usize>, Vec<usize>),
}

impl SingularPoint {
    /// Every input contour involved, ascending.
    pub fn contours(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self.joined.0.iter().chain(self.joined.1.iter()).copied().collect();
        v.sort_unstable();
        v
    }
}

/// Outcome of replaying the joins of a block partition (SPEC §4, item 3).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JoinReplay {
    /// The e1 singular points in the order they were applied.
    pub joins: Vec<SingularPoint>,
    /// True when every block ended as a single contour.
    pub valid: bool,
    /// The reduced tree, as the parent (a set of input contours, ascending) of each remaining
    /// contour (also a set of input contours); `None` = VHC. Sorted by the smallest member.
    pub reduced: Vec<(Vec<usize>, Option<Vec<usize>>)>,
}

/// Replays the joins of a transform literally as SPEC §3 describes them (E0 first, then
/// E1_SI / E1_PC on neighbouring contours of one block until no two neighbours share a block).
///
/// `block_of[j]` is the block of contour `j` or `None` for the E0 set (which must be closed
/// under descendants). `pick` chooses which of the available joins to apply next (its argument
/// is the number of available joins); [`canonical_joins`] passes `|_| 0`, which applies the
/// join whose two contours have the smallest least members first.
pub fn replay_joins(
    tree: &ContourTree,
    block_of: &[Option<usize>],
    side: Side,
    mut pick: impl FnMut(usize) -> usize,
) -> JoinReplay {
    // Current contours: members, parent (index into `nodes`, None = VHC), block, alive.
    struct Node {
        members: Vec<usize>,
        parent: Option<usize>,
        block: usize,
        alive: bool,
    }
    let mut nodes: Vec<Node> = Vec::new();
    let mut idx = vec![usize::MAX; tree.len()];
    for j in 0..tree.len() {
        if let Some(b) = block_of[j] {
            idx[j] = nodes.len();
            nodes.push(Node { members: vec![j], parent: None, block: b, alive: true });
        }
    }
    for j in 0..tree.len() {
        if block_of[j].is_some() {
            // closure under descendants means a survivor's parent survives
            nodes[idx[j]].parent = tree.parent(j).map(|p| idx[p]);
        }
    }
    let mut joins = Vec::new();
    loop {
        // available joins: (u, v) with u's least member < v's, neighbours, same block
        let mut avail: Vec<(usize, usize, SingularKind)> = Vec::new();
        let alive: Vec<usize> = (0..nodes.len()).filter(|&k| nodes[k].alive).collect();
        for (a, &u) in alive.iter().enumerate() {
            for &v in &alive[a + 1..] {
                if nodes[u].block != nodes[v].block {
                    continue;
                }
                let kind = if nodes[u].parent == nodes[v].parent {
                    SingularKind::E1Si
                } else if nodes[v].parent == Some(u) || nodes[u].parent == Some(v) {
                    SingularKind::E1Pc
                } else {
                    continue;
                };
                let (x, y) = if nodes[u].members[0] < nodes[v].members[0] { (u, v) } else { (v, u) };
                avail.push((x, y, kind));
            }
        }
        if avail.is_empty() {
            break;
        }
        avail.sort_by_key(|&(x, y, _)| (nodes[x].members[0], nodes[y].members[0]));
        let k = pick(avail.len()).min(avail.len() - 1);
        let (x, y, kind) = avail[k];
        joins.push(SingularPoint {
            kind,
            side,
            joined: (nodes[x].members.clone(), nodes[y].members.clone()),
        });
        // Keep the node that is the parent in a PC join (it keeps its other children).
        let (keep, gone) = match kind {
            SingularKind::E1Pc if nodes[x].parent == Some(y) => (y, x),
            _ => (x, y),
        };
        let mut m = std::mem::take(&mut nodes[gone].members);
        nodes[keep].members.append(&mut m);
        nodes[keep].members.sort_unstable();
        nodes[gone].alive = false;
        for k in 0..nodes.len() {
            if nodes[k].alive && nodes[k].parent == Some(gone) {
                nodes[k].parent = match kind {
                    // E1_SI: children of both become children of the joined contour.
                    SingularKind::E1Si => Some(keep),
                    // E1_PC: the child's children become siblings of the joined contour.
                    _ => nodes[keep].parent,
                };
            }
        }
    }
    let alive: Vec<usize> = (0..nodes.len()).filter(|&k| nodes[k].alive).collect();
    let mut seen = std::collections::HashSet::new();
    let valid = alive.iter().all(|&k| seen.insert(nodes[k].block));
    let mut reduced: Vec<(Vec<usize>, Option<Vec<usize>>)> = alive
        .iter()
        .map(|&k| (nodes[k].members.clone(), nodes[k].parent.map(|p| nodes[p].members.clone())))
        .collect();
    reduced.sort();
    JoinReplay { joins, valid, reduced }
}

/// The e1 singular points of a transform in the canonical order used everywhere in toposlice.
pub fn canonical_joins(tree: &ContourTree, t: &Transform, side: Side) -> Vec<SingularPoint> {
    let block_of: Vec<Option<usize>> = t
        .fate
        .iter()
        .map(|f| match f {
            Fate::Vanish => None,
            Fate::Block(b) => Some(*b as usize),
        })
        .collect();
    replay_joins(tree, &block_of, side, |_| 0).joins
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count_all(parents: &[i64], target: Option<usize>) -> usize {
        let t = ContourTree::from_parents(parents).unwrap();
        TransformGen::new(Arc::new(t.clone()), target).count()
    }

    #[test]
    fn flat_counts_are_bell_numbers() {
        // sum over E0 sets of Bell(survivors) = Bell(n+1)
        let bell = [1usize, 2, 5, 15, 52, 203, 877, 4140];
        for n in 0..7 {
            assert_eq!(count_all(&vec![-1; n], None), bell[n], "n={n}");
        }
        // with exactly c blocks: S(n+1, c+1)
        assert_eq!(count_all(&[-1; 6], Some(3)), 350);
        assert_eq!(count_all(&[-1; 7], Some(5)), 266);
        assert_eq!(count_all(&[-1; 3], Some(0)), 1);
        assert_eq!(count_all(&[], Some(0)), 1);
        assert_eq!(count_all(&[], Some(1)), 0);
    }

    #[test]
    fn chain_of_two() {
        // a contains b: {}, {b} E0 / a,b separate / a+b (PC) / a alone, b E0 / all E0
        let t = ContourTree::from_parents(&[-1, 0]).unwrap();
        let all: Vec<Transform> = TransformGen::new(Arc::new(t.clone()), None).collect();
        assert_eq!(all.len(), 4);
        for tr in &all {
            let bo: Vec<Option<usize>> = tr.fate.iter().map(|f| match f { Fate::Vanish => None, Fate::Block(b) => Some(*b as usize) }).collect();
            assert!(replay_joins(&t, &bo, Side::Lower, |_| 0).valid);
        }
    }

    #[test]
    fn generated_transforms_are_valid_and_distinct() {
        for parents in [vec![-1, 0, 0, 1, -1], vec![-1, 0, 1, 2], vec![-1, -1, 0, 1, 1, 3]] {
            let t = ContourTree::from_parents(&parents).unwrap();
            let all: Vec<Transform> = TransformGen::new(Arc::new(t.clone()), None).collect();
            let set: std::collections::HashSet<_> = all.iter().cloned().collect();
            assert_eq!(set.len(), all.len());
            for tr in &all {
                let bo: Vec<Option<usize>> = tr.fate.iter().map(|f| match f { Fate::Vanish => None, Fate::Block(b) => Some(*b as usize) }).collect();
                assert!(replay_joins(&t, &bo, Side::Lower, |_| 0).valid, "{tr:?}");
            }
        }
    }

    #[test]
    fn pc_join_moves_grandchildren_up() {
        // VHC > a(0) > b(1) > c(2): join a and b; c becomes a sibling of a+b
        let t = ContourTree::from_parents(&[-1, 0, 1]).unwrap();
        let r = replay_joins(&t, &[Some(0), Some(0), Some(1)], Side::Lower, |_| 0);
        assert!(r.valid);
        assert_eq!(r.joins[0].kind, SingularKind::E1Pc);
        assert_eq!(r.reduced, vec![(vec![0, 1], None), (vec![2], None)]);
        // a and c in one block, b alone: neither siblings nor parent-child -> invalid (Fig. 14)
        let r = replay_joins(&t, &[Some(0), Some(1), Some(0)], Side::Lower, |_| 0);
        assert!(!r.valid);
    }
}
