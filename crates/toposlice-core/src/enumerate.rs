//! Streaming enumeration of the candidates of an interspace (SPEC §5).
//!
//! Order (deterministic): lower transforms in generator order; for each, the upper transforms
//! in generator order whose reduced tree has the same shape; for each such pair, the
//! isomorphisms of the two reduced trees in odometer order of the permutations of
//! interchangeable children. The state is O(m + n) whatever the number of candidates.

use std::sync::Arc;

use crate::count::blocks_for;
use crate::error::{Result, Side};
use crate::shape::Canon;
use crate::transform::{canonical_joins, Fate, SingularKind, SingularPoint, Transform, TransformGen};
use crate::tree::ContourTree;

/// Enumerates the isomorphisms between two reduced trees of the same shape.
#[derive(Debug, Clone, Default)]
struct IsoEnum {
    lower: Option<Canon>,
    upper: Option<Canon>,
    /// (lower node, offset into its sorted children, run length) for runs of length >= 2
    slots: Vec<(u32, u32, u32)>,
    /// per slot: true when every child in the run is a leaf (its permutation moves nothing else)
    leaf_run: Vec<bool>,
    /// first slot of each lower node (index c = root)
    first_slot: Vec<u32>,
    perm: Vec<Vec<u32>>,
    matching: Vec<u32>,
    queue: Vec<u32>,
    started: bool,
    c: usize,
}

impl IsoEnum {
    fn reset(&mut self, lower: Canon, upper: Canon, c: usize) {
        self.c = c;
        self.slots.clear();
        self.leaf_run.clear();
        self.first_slot.clear();
        self.perm.clear();
        // slots in breadth-first order of the lower tree, from the root
        let mut order = vec![c as u32];
        let mut head = 0;
        self.first_slot.resize(c + 1, 0);
        while head < order.len() {
            let u = order[head] as usize;
            head += 1;
            self.first_slot[u] = self.slots.len() as u32;
            let mut off = 0u32;
            for &r in &lower.classes[u] {
                if r >= 2 {
                    self.slots.push((u as u32, off, r));
                    self.perm.push((0..r).collect());
                    let run = &lower.sorted_children[u][off as usize..(off + r) as usize];
                    self.leaf_run.push(run.iter().all(|&x| lower.sorted_children[x as usize].is_empty()));
                }
                off += r;
            }
            order.extend(lower.sorted_children[u].iter().copied());
        }
        self.lower = Some(lower);
        self.upper = Some(upper);
        self.matching.clear();
        self.matching.resize(c, 0);
        self.started = false;
    }

    fn compute(&mut self) {
        let (l, u) = (self.lower.as_ref().unwrap(), self.upper.as_ref().unwrap());
        let c = self.c;
        self.queue.clear();
        self.queue.push(c as u32);
        let mut map_root = true;
        let mut head = 0;
        while head < self.queue.len() {
            let a = self.queue[head] as usize;
            head += 1;
            let w = if map_root { c } else { self.matching[a] as usize };
            map_root = false;
            let (cl, cu) = (&l.sorted_children[a], &u.sorted_children[w]);
            let mut slot = self.first_slot[a] as usize;
            let mut off = 0usize;
            for &r in &l.classes[a] {
                let r = r as usize;
                if r == 1 {
                    self.matching[cl[off] as usize] = cu[off];
                } else {
                    let p = &self.perm[slot];
                    for i in 0..r {
                        self.matching[cl[off + i] as usize] = cu[off + p[i] as usize];
                    }
                    slot += 1;
                }
                off += r;
            }
            self.queue.extend(cl.iter().copied());
        }
    }

    fn update_slot(&mut self, k: usize, from: usize) {
        let (l, u) = (self.lower.as_ref().unwrap(), self.upper.as_ref().unwrap());
        let (a, off, r) = self.slots[k];
        let (a, off, r) = (a as usize, off as usize, r as usize);
        let w = if a == self.c { self.c } else { self.matching[a] as usize };
        let (cl, cu) = (&l.sorted_children[a][off..off + r], &u.sorted_children[w][off..off + r]);
        let p = &self.perm[k];
        for i in from..r {
            self.matching[cl[i] as usize] = cu[p[i] as usize];
        }
    }

    fn advance(&mut self) -> bool {
        if self.lower.is_none() {
            return false;
        }
        if !self.started {
            self.started = true;
            self.compute();
            return true;
        }
        let last = self.perm.len();
        for k in (0..last).rev() {
            if let Some(from) = next_permutation_from(&mut self.perm[k]) {
                if k + 1 == last && self.leaf_run[k] {
                    // only this run of leaves moved: rewrite the entries that changed
                    self.update_slot(k, from);
                } else {
                    self.compute();
                }
                return true;
            }
        }
        self.lower = None;
        false
    }
}

/// Lexicographic next permutation; on the last one, resets to ascending and returns false.
#[cfg(test)]
fn next_permutation(p: &mut [u32]) -> bool {
    next_permutation_from(p).is_some()
}

/// As [`next_permutation`], returning the first position that changed.
#[inline]
fn next_permutation_from(p: &mut [u32]) -> Option<usize> {
    let n = p.len();
    if n < 2 {
        return None;
    }
    let mut i = n - 1;
    while i > 0 && p[i - 1] >= p[i] {
        i -= 1;
    }
    if i == 0 {
        p.reverse();
        return None;
    }
    let mut j = n - 1;
    while p[j] <= p[i - 1] {
        j -= 1;
    }
    p.swap(i - 1, j);
    p[i..].reverse();
    Some(i - 1)
}

/// One candidate as owned data.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Candidate {
    pub lower: Transform,
    pub upper: Transform,
    /// `matching[b]` is the upper block matched with lower block `b`.
    pub matching: Vec<u32>,
}

/// A component of a candidate: (lower contours, upper contours), ascending.
pub type Component = (Vec<usize>, Vec<usize>);

impl Candidate {
    pub fn num_blocks(&self) -> usize {
        self.matching.len()
    }

    /// `s = m + n - 2c`.
    pub fn singularities(&self) -> usize {
        self.lower.fate.len() + self.upper.fate.len() - 2 * self.num_blocks()
    }

    /// Components (SPEC §5): matched block pairs in lower-block order, then the lower E0
    /// contours, then the upper E0 contours, each alone.
    pub fn components(&self) -> Vec<Component> {
        let lb = self.lower.blocks();
        let ub = self.upper.blocks();
        let mut out: Vec<Component> =
            lb.into_iter().enumerate().map(|(b, l)| (l, ub[self.matching[b] as usize].clone())).collect();
        out.extend(self.lower.e0().into_iter().map(|j| (vec![j], vec![])));
        out.extend(self.upper.e0().into_iter().map(|j| (vec![], vec![j])));
        out
    }

    /// Singular points: per side (lower first), the e0 points (one per vanishing contour, by
    /// index), then the e1 joins in canonical order.
    pub fn singular_points(&self, lower: &ContourTree, upper: &ContourTree) -> Vec<SingularPoint> {
        let mut out = Vec::with_capacity(self.singularities());
        for (tree, t, side) in [(lower, &self.lower, Side::Lower), (upper, &self.upper, Side::Upper)] {
            for j in t.e0() {
                out.push(SingularPoint { kind: SingularKind::E0, side, joined: (vec![j], vec![]) });
            }
            out.extend(canonical_joins(tree, t, side));
        }
        out
    }
}

/// Lazy cursor over all candidates of an interspace at a fixed number of singular points.
#[derive(Debug, Clone)]
pub struct CandidateStream {
    lower: Arc<ContourTree>,
    upper: Arc<ContourTree>,
    c: usize,
    lgen: TransformGen,
    ugen: TransformGen,
    lcanon: Option<Canon>,
    lparents: Vec<Option<u32>>,
    uparents: Vec<Option<u32>>,
    have_lower: bool,
    iso: IsoEnum,
    produced: u64,
    /// steps taken (transforms of either side and matchings tried): the stream's work so far
    steps: u64,
    /// where [`Self::advance_within`] stops
    step_limit: Option<u64>,
    done: bool,
}

impl CandidateStream {
    /// All candidates at `s` singular points (`None` = the minimum); errors as [`crate::count()`].
    pub fn new(lower: Arc<ContourTree>, upper: Arc<ContourTree>, s: Option<usize>) -> Result<Self> {
        let c = blocks_for(&lower, &upper, s)?;
        Ok(Self::with_blocks(lower, upper, c))
    }

    /// All candidates with exactly `c` blocks.
    pub fn with_blocks(lower: Arc<ContourTree>, upper: Arc<ContourTree>, c: usize) -> Self {
        CandidateStream {
            lgen: TransformGen::new(lower.clone(), Some(c)),
            ugen: TransformGen::new(upper.clone(), Some(c)),
            lower,
            upper,
            c,
            lcanon: None,
            lparents: Vec::new(),
            uparents: Vec::new(),
            have_lower: false,
            iso: IsoEnum::default(),
            produced: 0,
            steps: 0,
            step_limit: None,
            done: false,
        }
    }

    pub fn lower_tree(&self) -> &ContourTree {
        &self.lower
    }
    pub fn upper_tree(&self) -> &ContourTree {
        &self.upper
    }
    pub fn num_blocks(&self) -> usize {
        self.c
    }
    /// Number of candidates produced so far.
    pub fn produced(&self) -> u64 {
        self.produced
    }
    /// Work so far: transforms of either side and matchings tried (a bound on the time taken,
    /// which candidates produced alone are not: most upper transforms may fit no lower one).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// [`Self::advance`] within a budget of `max_steps` steps in all: `Some(true)` at the next
    /// candidate, `Some(false)` at the end, `None` when the budget ran out first (the stream
    /// is then left where it stopped, part way through a step).
    pub fn advance_within(&mut self, max_steps: u64) -> Option<bool> {
        self.step_limit = Some(max_steps);
        let r = self.advance();
        self.step_limit = None;
        if self.steps > max_steps { None } else { Some(r) }
    }

    /// Counts one step; true when it goes past [`Self::advance_within`]'s budget.
    fn step_over_limit(&mut self) -> bool {
        self.steps += 1;
        self.step_limit.is_some_and(|l| self.steps > l)
    }

    /// Moves to the next candidate; false at the end.
    pub fn advance(&mut self) -> bool {
        if self.done {
            return false;
        }
        loop {
            if self.step_over_limit() {
                return false;
            }
            if self.have_lower && self.iso.advance() {
                self.produced += 1;
                return true;
            }
            // next upper transform with the lower one's shape
            if self.have_lower {
                while self.ugen.advance() {
                    if self.step_over_limit() {
                        return false;
                    }
                    self.ugen.block_parents_into(&mut self.uparents);
                    let uc = Canon::new(&self.uparents);
                    let lc = self.lcanon.as_ref().expect("lower transform present");
                    if uc.code == lc.code {
                        self.iso.reset(lc.clone(), uc, self.c);
                        break;
                    }
                }
                if self.iso.lower.is_some() {
                    continue;
                }
            }
            // next lower transform
            if !self.lgen.advance() {
                self.done = true;
                return false;
            }
            self.lgen.block_parents_into(&mut self.lparents);
            self.lcanon = Some(Canon::new(&self.lparents));
            self.ugen = TransformGen::new(self.upper.clone(), Some(self.c));
            self.have_lower = true;
            self.iso.lower = None;
        }
    }

    pub fn lower_fate(&self) -> &[Fate] {
        self.lgen.fate()
    }
    pub fn upper_fate(&self) -> &[Fate] {
        self.ugen.fate()
    }
    pub fn lower_block_parents(&self) -> &[Option<u32>] {
        &self.lparents
    }
    pub fn upper_block_parents(&self) -> &[Option<u32>] {
        &self.uparents
    }
    /// `matching()[b]` is the upper block matched with lower block `b`.
    pub fn matching(&self) -> &[u32] {
        &self.iso.matching
    }

    /// The current candidate as owned data.
    pub fn current(&self) -> Candidate {
        Candidate {
            lower: Transform { fate: self.lgen.fate().to_vec(), block_parent: self.lparents.clone() },
            upper: Transform { fate: self.ugen.fate().to_vec(), block_parent: self.uparents.clone() },
            matching: self.iso.matching.clone(),
        }
    }
}

impl Iterator for CandidateStream {
    type Item = Candidate;
    fn next(&mut self) -> Option<Candidate> {
        if self.advance() {
            Some(self.current())
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_traits::ToPrimitive;

    fn stream(l: &[i64], u: &[i64], s: Option<usize>) -> CandidateStream {
        CandidateStream::new(
            Arc::new(ContourTree::from_parents(l).unwrap()),
            Arc::new(ContourTree::from_parents(u).unwrap()),
            s,
        )
        .unwrap()
    }

    #[test]
    fn permutations_cycle() {
        let mut p = vec![0, 1, 2];
        let mut n = 1;
        while next_permutation(&mut p) {
            n += 1;
        }
        assert_eq!(n, 6);
        assert_eq!(p, vec![0, 1, 2]);
    }

    #[test]
    fn flat_stream_matches_count() {
        for (l, u, s) in [(3, 3, 0), (3, 4, 1), (4, 2, 2), (0, 3, 3), (5, 3, 2), (2, 0, 2)] {
            let (lo, up) = (vec![-1; l], vec![-1; u]);
            let n = stream(&lo, &up, Some(s)).count() as u64;
            let k = crate::count(
                &ContourTree::from_parents(&lo).unwrap(),
                &ContourTree::from_parents(&up).unwrap(),
                Some(s),
            )
            .unwrap()
            .to_u64()
            .unwrap();
            assert_eq!(n, k, "{l}-{u} s={s}");
        }
    }

    #[test]
    fn nested_stream_is_distinct_and_isomorphic() {
        let l = [-1, 0, 0, -1, 3];
        let u = [-1, 0, -1, 2, 2];
        let lt = ContourTree::from_parents(&l).unwrap();
        let ut = ContourTree::from_parents(&u).unwrap();
        let census = crate::census(&lt, &ut).unwrap();
        for (&s, k) in &census {
            let all: Vec<Candidate> = stream(&l, &u, Some(s)).collect();
            assert_eq!(all.len() as u64, k.to_u64().unwrap(), "s={s}");
            let set: std::collections::HashSet<_> = all.iter().cloned().collect();
            assert_eq!(set.len(), all.len());
            for cand in &all {
                // matching is a parent-preserving bijection
                let m = &cand.matching;
                let mut seen = vec![false; m.len()];
                for (b, &t) in m.iter().enumerate() {
                    assert!(!seen[t as usize]);
                    seen[t as usize] = true;
                    let pl = cand.lower.block_parent[b];
                    let pu = cand.upper.block_parent[t as usize];
                    assert_eq!(pl.map(|p| m[p as usize]), pu);
                }
                assert_eq!(cand.singular_points(&lt, &ut).len(), cand.singularities());
            }
        }
    }
}
