//! Rooted trees up to isomorphism: canonical codes, automorphism counts, the
//! child orderings that isomorphisms are built from, and enumeration of all shapes.
//!
//! A *reduced tree* (SPEC §4) is a tree over blocks `0..c` whose root is the VHC; it is
//! given as a parent list (`None` for the VHC).

use num_bigint::BigUint;
use num_traits::One;

/// Canonical form of a rooted tree over nodes `0..c` under an implicit root (the VHC).
#[derive(Debug, Clone)]
pub struct Canon {
    /// AHU code of the whole tree (root included): equal codes ⇔ isomorphic trees.
    pub code: Vec<u8>,
    /// For each node, then the root at index `c`: children sorted by canonical code.
    pub sorted_children: Vec<Vec<u32>>,
    /// For each node (root at index `c`): the lengths of the runs of equal codes in
    /// `sorted_children` (children in one run are interchangeable).
    pub classes: Vec<Vec<u32>>,
}

impl Canon {
    pub fn new(parent: &[Option<u32>]) -> Self {
        let c = parent.len();
        let root = c;
        if parent.iter().all(|p| p.is_none()) {
            // a star (the common case of flat slices): no sorting needed
            let mut code = Vec::with_capacity(2 * c + 2);
            code.push(b'(');
            for _ in 0..c {
                code.extend_from_slice(b"()");
            }
            code.push(b')');
            let mut sorted_children = vec![Vec::new(); c + 1];
            sorted_children[root] = (0..c as u32).collect();
            let mut classes = vec![Vec::new(); c + 1];
            if c > 0 {
                classes[root].push(c as u32);
            }
            return Canon { code, sorted_children, classes };
        }
        let mut children: Vec<Vec<u32>> = vec![Vec::new(); c + 1];
        for (i, p) in parent.iter().enumerate() {
            let p = p.map_or(root, |p| p as usize);
            children[p].push(i as u32);
        }
        // Post-order: process nodes so that children come before parents.
        let mut order = Vec::with_capacity(c + 1);
        order.push(root as u32);
        let mut head = 0;
        while head < order.len() {
            let v = order[head] as usize;
            head += 1;
            order.extend(children[v].iter().copied());
        }
        let mut codes: Vec<Vec<u8>> = vec![Vec::new(); c + 1];
        let mut sorted_children = vec![Vec::new(); c + 1];
        let mut classes = vec![Vec::new(); c + 1];
        for &v in order.iter().rev() {
            let v = v as usize;
            let mut ch = std::mem::take(&mut children[v]);
            ch.sort_by(|&a, &b| codes[a as usize].cmp(&codes[b as usize]).then(a.cmp(&b)));
            let mut code = Vec::with_capacity(2 + ch.iter().map(|&x| codes[x as usize].len()).sum::<usize>());
            code.push(b'(');
            let mut runs: Vec<u32> = Vec::new();
            for (k, &x) in ch.iter().enumerate() {
                if k > 0 && codes[x as usize] == codes[ch[k - 1] as usize] {
                    *runs.last_mut().unwrap() += 1;
                } else {
                    runs.push(1);
                }
                code.extend_from_slice(&codes[x as usize]);
            }
            code.push(b')');
            for &x in &ch {
                codes[x as usize] = Vec::new(); // no longer needed
            }
            codes[v] = code;
            sorted_children[v] = ch;
            classes[v] = runs;
        }
        Canon { code: std::mem::take(&mut codes[root]), sorted_children, classes }
    }

    /// Number of automorphisms (= number of isomorphisms to any isomorphic tree).
    pub fn automorphisms(&self) -> BigUint {
        let mut a = BigUint::one();
        for runs in &self.classes {
            for &r in runs {
                for k in 2..=r {
                    a *= k;
                }
            }
        }
        a
    }
}

/// Number of automorphisms of a reduced tree.
pub fn automorphisms(parent: &[Option<u32>]) -> BigUint {
    Canon::new(parent).automorphisms()
}

/// A rooted tree as a level sequence in canonical pre-order: entry 0 is the root (depth 0).
pub type LevelSeq = Vec<u8>;

/// Parent list (over non-root nodes `0..c`, `None` = root) of a level sequence.
pub fn level_seq_to_parents(seq: &[u8]) -> Vec<Option<u32>> {
    // node k of the sequence (k >= 1) becomes block k-1
    let mut stack: Vec<usize> = Vec::new(); // stack[d] = last sequence index at depth d
    let mut parent = Vec::with_capacity(seq.len().saturating_sub(1));
    for (k, &d) in seq.iter().enumerate() {
        let d = d as usize;
        stack.truncate(d);
        if k > 0 {
            let p = stack[d - 1];
            parent.push(if p == 0 { None } else { Some((p - 1) as u32) });
        }
        stack.push(k);
    }
    parent
}

/// Enumerates every rooted tree with `nodes` nodes (root included) and height at most
/// `max_height`, each exactly once, as level sequences. Returns `None` when more than
/// `budget` trees would be produced.
pub fn all_shapes(nodes: usize, max_height: usize, budget: usize) -> Option<Vec<LevelSeq>> {
    let mut memo = ShapeMemo { lists: std::collections::HashMap::new(), budget, produced: 0 };
    let v = memo.trees(nodes, max_height)?;
    Some(v.as_ref().clone())
}

struct ShapeMemo {
    lists: std::collections::HashMap<(usize, usize), std::rc::Rc<Vec<LevelSeq>>>,
    budget: usize,
    produced: usize,
}

impl ShapeMemo {
    /// All trees with `n` nodes and height <= h, in a fixed order.
    fn trees(&mut self, n: usize, h: usize) -> Option<std::rc::Rc<Vec<LevelSeq>>> {
        if n == 0 {
            return Some(std::rc::Rc::new(Vec::new()));
        }
        let h = h.min(n - 1);
        if let Some(v) = self.lists.get(&(n, h)) {
            return Some(v.clone());
        }
        let mut out = Vec::new();
        if n == 1 {
            out.push(vec![0u8]);
        } else if h > 0 {
            // Children: a multiset of subtrees of height <= h-1, sizes summing to n-1, chosen
            // in non-increasing (size, index) order so that each multiset appears once.
            let mut pools = Vec::new();
            for s in 1..n {
                pools.push(self.trees(s, h - 1)?);
            }
            let mut chosen: Vec<(usize, usize)> = Vec::new();
            self.forests(&pools, n - 1, (n - 1, usize::MAX), &mut chosen, &mut out)?;
        }
        self.produced += out.len();
        if self.produced > self.budget {
            return None;
        }
        let rc = std::rc::Rc::new(out);
        self.lists.insert((n, h), rc.clone());
        Some(rc)
    }

    fn forests(
        &self,
        pools: &[std::rc::Rc<Vec<LevelSeq>>],
        remaining: usize,
        bound: (usize, usize),
        chosen: &mut Vec<(usize, usize)>,
        out: &mut Vec<LevelSeq>,
    ) -> Option<()> {
        if remaining == 0 {
            let mut seq = vec![0u8];
            for &(s, i) in chosen.iter() {
                seq.extend(pools[s - 1][i].iter().map(|d| d + 1));
            }
            out.push(seq);
            if self.produced + out.len() > self.budget {
                return None;
            }
            return Some(());
        }
        let max_size = remaining.min(bound.0);
        for s in (1..=max_size).rev() {
            let pool = &pools[s - 1];
            let max_i = if s == bound.0 { bound.1.min(pool.len().saturating_sub(1)) } else { pool.len().saturating_sub(1) };
            if pool.is_empty() {
                continue;
            }
            for i in (0..=max_i).rev() {
                chosen.push((s, i));
                self.forests(pools, remaining - s, (s, i), chosen, out)?;
                chosen.pop();
            }
        }
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn counts_rooted_trees() {
        // OEIS A000081: rooted trees with n nodes.
        let expect = [1usize, 1, 2, 4, 9, 20, 48, 115, 286, 719, 1842];
        for (k, &e) in expect.iter().enumerate() {
            let v = all_shapes(k + 1, usize::MAX, 1 << 30).unwrap();
            assert_eq!(v.len(), e, "n={}", k + 1);
            let codes: HashSet<Vec<u8>> =
                v.iter().map(|s| Canon::new(&level_seq_to_parents(s)).code).collect();
            assert_eq!(codes.len(), e, "shapes must be pairwise non-isomorphic");
        }
        // height <= 1: only the star
        assert_eq!(all_shapes(6, 1, 100).unwrap().len(), 1);
        assert!(all_shapes(12, usize::MAX, 100).is_none());
    }

    #[test]
    fn automorphisms_of_simple_trees() {
        assert_eq!(automorphisms(&[None, None, None]), BigUint::from(6u32));
        // two roots each with two leaf children: 2! * 2! * 2!
        let p = [None, None, Some(0), Some(0), Some(1), Some(1)];
        assert_eq!(automorphisms(&p), BigUint::from(8u32));
        assert_eq!(automorphisms(&[]), BigUint::from(1u32));
    }

    #[test]
    fn codes_detect_isomorphism() {
        let a = Canon::new(&[None, Some(0), None]);
        let b = Canon::new(&[None, None, Some(1)]);
        let c = Canon::new(&[None, Some(0), Some(1)]);
        assert_eq!(a.code, b.code);
        assert_ne!(a.code, c.code);
    }
}
