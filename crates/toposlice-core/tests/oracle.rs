//! Brute-force oracle: every E0 set, every partition, joins replayed literally (in random
//! orders), every bijection checked for isomorphism. Compared with the exact count, the
//! transform generator and the candidate stream.

use std::collections::{BTreeSet, HashSet};
use std::sync::Arc;

use num_bigint::BigUint;
use proptest::prelude::*;
use toposlice_core::transform::replay_joins;
use toposlice_core::{census, count_with_blocks, CandidateStream, ContourTree, Fate, Side, TransformGen};

/// A transform normalised for comparison: (E0 set, blocks sorted by least member).
type Key = (Vec<usize>, Vec<Vec<usize>>);

struct Valid {
    key: Key,
    /// reduced tree over blocks numbered as in `key.1`
    parents: Vec<Option<usize>>,
}

fn partitions(n: usize) -> Vec<Vec<usize>> {
    // restricted growth strings
    let mut out = Vec::new();
    let mut a = vec![0usize; n];
    fn rec(i: usize, max: usize, a: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if i == a.len() {
            out.push(a.clone());
            return;
        }
        for v in 0..=max {
            a[i] = v;
            rec(i + 1, if v == max { max + 1 } else { max }, a, out);
        }
    }
    if n == 0 {
        out.push(Vec::new());
    } else {
        rec(0, 0, &mut a, &mut out);
    }
    out
}

fn brute_transforms(tree: &ContourTree, seed: u64) -> Vec<Valid> {
    let n = tree.len();
    let mut out = Vec::new();
    let mut rng = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    for mask in 0u32..(1 << n) {
        let e0: Vec<usize> = (0..n).filter(|&j| mask >> j & 1 == 1).collect();
        // closed under descendants: a marked contour's children are marked
        if !(0..n).all(|j| mask >> j & 1 == 0 || tree.children(j).iter().all(|&c| mask >> c & 1 == 1)) {
            continue;
        }
        let surv: Vec<usize> = (0..n).filter(|&j| mask >> j & 1 == 0).collect();
        for rgs in partitions(surv.len()) {
            let mut block_of = vec![None; n];
            for (k, &j) in surv.iter().enumerate() {
                block_of[j] = Some(rgs[k]);
            }
            let canon = replay_joins(tree, &block_of, Side::Lower, |_| 0);
            // joins in a random order give the same outcome
            let random = replay_joins(tree, &block_of, Side::Lower, |k| {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                (rng % k as u64) as usize
            });
            assert_eq!(canon.valid, random.valid, "join order changed validity");
            assert_eq!(canon.reduced, random.reduced, "join order changed the reduced tree");
            if !canon.valid {
                continue;
            }
            let mut blocks: Vec<Vec<usize>> = canon.reduced.iter().map(|(m, _)| m.clone()).collect();
            blocks.sort();
            let idx = |members: &Vec<usize>| blocks.iter().position(|b| b == members).unwrap();
            let mut parents = vec![None; blocks.len()];
            for (m, p) in &canon.reduced {
                parents[idx(m)] = p.as_ref().map(|p| idx(p));
            }
            out.push(Valid { key: (e0.clone(), blocks.clone()), parents });
        }
    }
    out
}

fn isomorphic_bijections(a: &[Option<usize>], b: &[Option<usize>]) -> u64 {
    let c = a.len();
    if b.len() != c {
        return 0;
    }
    let mut perm: Vec<usize> = (0..c).collect();
    let mut count = 0;
    loop {
        if (0..c).all(|i| a[i].map(|p| perm[p]) == b[perm[i]]) {
            count += 1;
        }
        // next permutation
        let mut i = c;
        while i > 1 && perm[i - 2] >= perm[i - 1] {
            i -= 1;
        }
        if i <= 1 {
            return count;
        }
        let mut j = c - 1;
        while perm[j] <= perm[i - 2] {
            j -= 1;
        }
        perm.swap(i - 2, j);
        perm[i - 1..].reverse();
    }
}

fn key_of_fate(fate: &[Fate]) -> Key {
    let e0 = (0..fate.len()).filter(|&j| fate[j] == Fate::Vanish).collect();
    let mut blocks: Vec<Vec<usize>> = Vec::new();
    let nb = fate.iter().filter_map(|f| if let Fate::Block(b) = f { Some(*b as usize + 1) } else { None }).max().unwrap_or(0);
    blocks.resize(nb, Vec::new());
    for (j, f) in fate.iter().enumerate() {
        if let Fate::Block(b) = f {
            blocks[*b as usize].push(j);
        }
    }
    blocks.sort();
    (e0, blocks)
}

fn tree_strategy(max: usize) -> impl Strategy<Value = Vec<i64>> {
    // parent of j is -1 or an earlier contour; then shuffle labels to avoid an ordered input
    (0..=max).prop_flat_map(|n| {
        let parents = (0..n).map(|j| -1i64..j as i64).collect::<Vec<_>>();
        (parents, Just(n)).prop_flat_map(|(p, n)| (Just(p), Just(n), Just((0..n).collect::<Vec<usize>>()).prop_shuffle()))
    })
    .prop_map(|(p, _n, perm)| {
        let mut out = vec![-1i64; p.len()];
        for (j, &pj) in p.iter().enumerate() {
            out[perm[j]] = if pj < 0 { -1 } else { perm[pj as usize] as i64 };
        }
        out
    })
}

fn check_pair(lp: &[i64], up: &[i64], seed: u64) {
    let lt = ContourTree::from_parents(lp).unwrap();
    let ut = ContourTree::from_parents(up).unwrap();
    let lb = brute_transforms(&lt, seed);
    let ub = brute_transforms(&ut, seed + 1);
    // generator == brute force, transform by transform
    for (tree, brute) in [(&lt, &lb), (&ut, &ub)] {
        let gen: Vec<Key> = TransformGen::new(Arc::new(tree.clone()), None).map(|t| key_of_fate(&t.fate)).collect();
        let gs: HashSet<Key> = gen.iter().cloned().collect();
        assert_eq!(gs.len(), gen.len(), "generator produced a duplicate");
        let bs: HashSet<Key> = brute.iter().map(|v| v.key.clone()).collect();
        assert_eq!(gs, bs, "generator and brute force disagree on {:?}", tree.parent_list());
    }
    // census == brute force
    let cen = census(&lt, &ut).unwrap();
    let (m, n) = (lt.len(), ut.len());
    for c in 0..=m.min(n) {
        let mut brute = 0u64;
        for a in lb.iter().filter(|v| v.parents.len() == c) {
            for b in ub.iter().filter(|v| v.parents.len() == c) {
                brute += isomorphic_bijections(&a.parents, &b.parents);
            }
        }
        let s = m + n - 2 * c;
        let exact = count_with_blocks(&lt, &ut, c).unwrap();
        assert_eq!(exact, BigUint::from(brute), "{lp:?} vs {up:?}, c={c}");
        assert_eq!(cen.get(&s).cloned().unwrap_or_default(), BigUint::from(brute));
        // symmetric
        assert_eq!(count_with_blocks(&ut, &lt, c).unwrap(), exact);
        // the stream: same count, no duplicates, all valid
        if brute <= 20_000 {
            let stream = CandidateStream::with_blocks(Arc::new(lt.clone()), Arc::new(ut.clone()), c);
            let mut seen = BTreeSet::new();
            let lkeys: HashSet<Key> = lb.iter().map(|v| v.key.clone()).collect();
            let ukeys: HashSet<Key> = ub.iter().map(|v| v.key.clone()).collect();
            let mut k = 0u64;
            for cand in stream {
                k += 1;
                assert!(lkeys.contains(&key_of_fate(&cand.lower.fate)));
                assert!(ukeys.contains(&key_of_fate(&cand.upper.fate)));
                let mm = &cand.matching;
                for (b, &t) in mm.iter().enumerate() {
                    assert_eq!(cand.lower.block_parent[b].map(|p| mm[p as usize]), cand.upper.block_parent[t as usize]);
                }
                assert!(seen.insert(format!("{:?}", cand.components())), "duplicate candidate");
            }
            assert_eq!(k, brute);
        }
    }
}

#[test]
fn fixed_examples() {
    check_pair(&[-1, 0, 0], &[-1, -1, 1], 1);
    check_pair(&[-1, 0, 1, 2], &[-1, 0, 1], 2);
    check_pair(&[-1, -1, -1, 2], &[-1, 0, -1, 2, 3], 3);
    check_pair(&[], &[-1, 0], 4);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 120, ..ProptestConfig::default() })]
    #[test]
    fn brute_force_agrees(lp in tree_strategy(6), up in tree_strategy(6), seed in any::<u64>()) {
        check_pair(&lp, &up, seed);
    }
}
