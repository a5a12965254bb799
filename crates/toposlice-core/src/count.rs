//! Exact counting of candidates without enumerating them (SPEC §5).
//!
//! A candidate is (lower transform, upper transform, isomorphism of their reduced trees). With
//! `surj_T(S)` the number of root-preserving graph morphisms from the survivors' region tree of
//! `T` *onto* a shape `S` (see [`crate::transform`] for why these are exactly the valid
//! transforms, each counted `|Aut S|` times), the number of transforms of `T` whose reduced tree
//! is `S` is `surj_T(S) / |Aut S|`, and the number of candidates with `c` blocks is
//!
//! ```text
//!     Σ_{S with c edges}  surj_L(S) · surj_U(S) / |Aut S|
//! ```
//!
//! Morphisms *into* `S` (with E0 as "this child and its subtree are not mapped") are counted by a
//! product formula over the tree, and surjections by inclusion–exclusion over the leaves of `S`.
//! When either slice is flat only stars can occur; for stars the count has a closed form in big
//! integers, so flat slices of any size are exact: for two flat slices of `m` and `n` contours it
//! is `c! · S(m+1, c+1) · S(n+1, c+1)` (Stirling numbers of the second kind).

use std::collections::{BTreeMap, HashMap};

use num_bigint::{BigInt, BigUint};
use num_integer::Integer;
use num_traits::{One, Zero};

use crate::error::{CoreError, Result};
use crate::shape::{all_shapes, level_seq_to_parents, Canon, LevelSeq};
use crate::tree::ContourTree;

/// Largest number of shapes the general (nested against nested) count may consider.
pub const SHAPE_BUDGET: usize = 3_000_000;

// ---------------------------------------------------------------------------------------------
// Stars (at least one flat slice): closed form in big integers.

/// Subtree classes of a contour tree: identical subtrees share an id, so that a slice with many
/// equal contours costs one power instead of many products.
struct Classes {
    /// per class: (child class, multiplicity) pairs
    children: Vec<Vec<(usize, u32)>>,
    /// classes of the contours directly under the VHC, with multiplicities
    roots: Vec<(usize, u32)>,
}

impl Classes {
    fn new(tree: &ContourTree) -> Self {
        let mut id_of: HashMap<Vec<(usize, u32)>, usize> = HashMap::new();
        let mut children: Vec<Vec<(usize, u32)>> = Vec::new();
        let mut class = vec![0usize; tree.len()];
        let group = |ids: &mut Vec<usize>| -> Vec<(usize, u32)> {
            ids.sort_unstable();
            let mut out: Vec<(usize, u32)> = Vec::new();
            for &i in ids.iter() {
                match out.last_mut() {
                    Some((last, m)) if *last == i => *m += 1,
                    _ => out.push((i, 1)),
                }
            }
            out
        };
        for &j in tree.order().iter().rev() {
            let mut ids: Vec<usize> = tree.children(j).iter().map(|&c| class[c]).collect();
            let key = group(&mut ids);
            let next = children.len();
            let id = *id_of.entry(key.clone()).or_insert(next);
            if id == next {
                children.push(key);
            }
            class[j] = id;
        }
        let mut ids: Vec<usize> = tree.roots().iter().map(|&c| class[c]).collect();
        let roots = group(&mut ids);
        Classes { children, roots }
    }

    /// Number of morphisms (with E0) of the tree into the star with `k` leaves, root to root.
    fn star_homs(&self, k: &BigUint) -> BigUint {
        // a[id]: subtree's top region maps to the star's root; b[id]: to a leaf.
        // Class ids are assigned children-first, so a single forward pass suffices.
        let mut a: Vec<BigUint> = Vec::with_capacity(self.children.len());
        let mut b: Vec<BigUint> = Vec::with_capacity(self.children.len());
        for ch in &self.children {
            let mut av = BigUint::one();
            let mut bv = BigUint::one();
            for &(c, m) in ch {
                av *= (BigUint::one() + k * &b[c]).pow(m);
                bv *= (BigUint::one() + &a[c]).pow(m);
            }
            a.push(av);
            b.push(bv);
        }
        let mut h = BigUint::one();
        for &(c, m) in &self.roots {
            h *= (BigUint::one() + k * &b[c]).pow(m);
        }
        h
    }

    /// `star_homs(k)` for `k = 0..=kmax`.
    fn star_homs_table(&self, kmax: usize) -> Vec<BigInt> {
        (0..=kmax).map(|k| BigInt::from(self.star_homs(&BigUint::from(k)))).collect()
    }

    /// Number of morphisms onto the star with `c` leaves (= `c!` × transforms with `c` blocks).
    fn star_surjections(&self, c: usize) -> BigUint {
        surjections_from_table(&self.star_homs_table(c), c)
    }
}

/// `Σ_i (−1)^i C(c, i) H(c − i)`, with `table[k] = H(k)`.
fn surjections_from_table(table: &[BigInt], c: usize) -> BigUint {
    let mut sum = BigInt::zero();
    let mut binom = BigInt::one();
    for i in 0..=c {
        let term = &binom * &table[c - i];
        if i % 2 == 0 {
            sum += term;
        } else {
            sum -= term;
        }
        binom = binom * BigInt::from(c - i) / BigInt::from(i + 1);
    }
    sum.to_biguint().unwrap_or_default()
}

/// Largest number of blocks for which the star formula is attempted (its cost grows as c³
/// in bit operations: about a second at 3,000 on the reference machine).
pub const STAR_LIMIT: usize = 6_000;
/// The same for a whole census (every c at once).
pub const CENSUS_STAR_LIMIT: usize = 1_000;

fn check_star_limit(c: usize, limit: usize, what: &str) -> Result<()> {
    if c > limit {
        return Err(CoreError::TooLarge(format!(
            "{what} with up to {c} matched contours is beyond this version's limit of {limit}; ask for one number of singular points, or split the slice"
        )));
    }
    Ok(())
}

fn check_star(c: usize) -> Result<()> {
    check_star_limit(c, STAR_LIMIT, "an exact count")
}

fn factorial(n: usize) -> BigUint {
    let mut f = BigUint::one();
    for k in 2..=n {
        f *= k;
    }
    f
}

// ---------------------------------------------------------------------------------------------
// General shapes: morphism counts by dynamic programming.

trait Ring: Clone {
    fn r_zero() -> Self;
    fn r_one() -> Self;
    fn add(&self, o: &Self) -> Option<Self>;
    fn sub(&self, o: &Self) -> Option<Self>;
    fn mul(&self, o: &Self) -> Option<Self>;
    fn from_u128(v: u128) -> Option<Self>;
}

impl Ring for i128 {
    fn r_zero() -> Self { 0 }
    fn r_one() -> Self { 1 }
    fn add(&self, o: &Self) -> Option<Self> { self.checked_add(*o) }
    fn sub(&self, o: &Self) -> Option<Self> { self.checked_sub(*o) }
    fn mul(&self, o: &Self) -> Option<Self> { self.checked_mul(*o) }
    fn from_u128(v: u128) -> Option<Self> { i128::try_from(v).ok() }
}

impl Ring for BigInt {
    fn r_zero() -> Self { Zero::zero() }
    fn r_one() -> Self { One::one() }
    fn add(&self, o: &Self) -> Option<Self> { Some(self + o) }
    fn sub(&self, o: &Self) -> Option<Self> { Some(self - o) }
    fn mul(&self, o: &Self) -> Option<Self> { Some(self * o) }
    fn from_u128(v: u128) -> Option<Self> { Some(BigInt::from(v)) }
}

/// A shape prepared for the dynamic programme: node 0 is the root.
struct ShapeGraph {
    parent: Vec<usize>, // parent[0] unused
    children: Vec<Vec<usize>>,
    /// per node: its children that are leaves
    leaf_children: Vec<Vec<usize>>,
}

impl ShapeGraph {
    fn from_level_seq(seq: &[u8]) -> Self {
        let n = seq.len();
        let mut parent = vec![0usize; n];
        let mut children = vec![Vec::new(); n];
        let mut stack: Vec<usize> = Vec::new();
        for (k, &d) in seq.iter().enumerate() {
            stack.truncate(d as usize);
            if k > 0 {
                let p = stack[d as usize - 1];
                parent[k] = p;
                children[p].push(k);
            }
            stack.push(k);
        }
        let leaf_children = children
            .iter()
            .map(|ch| ch.iter().copied().filter(|&y| children[y].is_empty()).collect())
            .collect();
        ShapeGraph { parent, children, leaf_children }
    }
}

/// Morphisms (with E0) of `tree` into the allowed part of `s`, root to root.
fn homs<R: Ring>(tree: &ContourTree, s: &ShapeGraph, allowed: &[bool]) -> Option<R> {
    let ns = s.parent.len();
    let nt = tree.len();
    // g[j * ns + x] = Σ_{y ∈ N(x)} h(region of j, y): ways to place contour j's region next to x
    let mut h_row = vec![R::r_one(); ns];
    let mut g = vec![R::r_zero(); nt * ns];
    for &j in tree.order().iter().rev() {
        for x in 0..ns {
            if !allowed[x] {
                continue;
            }
            let mut v = R::r_one();
            for &c in tree.children(j) {
                v = v.mul(&R::r_one().add(&g[c * ns + x])?)?;
            }
            h_row[x] = v;
        }
        for x in 0..ns {
            if !allowed[x] {
                continue;
            }
            let mut acc = R::r_zero();
            if x != 0 {
                acc = acc.add(&h_row[s.parent[x]])?;
            }
            for &y in &s.children[x] {
                if allowed[y] {
                    acc = acc.add(&h_row[y])?;
                }
            }
            g[j * ns + x] = acc;
        }
    }
    let mut v = R::r_one();
    for &c in tree.roots() {
        v = v.mul(&R::r_one().add(&g[c * ns])?)?;
    }
    Some(v)
}

/// Morphisms of `tree` onto `s`, by inclusion–exclusion over which leaves are missed (sibling
/// leaves are interchangeable, so only how many of each node's leaf children are missed matters).
fn surjections<R: Ring>(tree: &ContourTree, s: &ShapeGraph) -> Option<R> {
    let holders: Vec<usize> = (0..s.parent.len()).filter(|&v| !s.leaf_children[v].is_empty()).collect();
    let mut missed = vec![0usize; holders.len()];
    let mut allowed = vec![true; s.parent.len()];
    let mut total = R::r_zero();
    loop {
        // weight Π (−1)^{j_v} C(ℓ_v, j_v)
        let mut w: u128 = 1;
        let mut neg = false;
        for (k, &v) in holders.iter().enumerate() {
            let l = s.leaf_children[v].len();
            let j = missed[k];
            w = w.checked_mul(binomial_u128(l, j)?)?;
            neg ^= j % 2 == 1;
            for (i, &y) in s.leaf_children[v].iter().enumerate() {
                allowed[y] = i >= j;
            }
        }
        let h: R = homs(tree, s, &allowed)?;
        let term = h.mul(&R::from_u128(w)?)?;
        total = if neg { total.sub(&term)? } else { total.add(&term)? };
        // odometer
        let mut k = 0;
        loop {
            if k == holders.len() {
                return Some(total);
            }
            missed[k] += 1;
            if missed[k] <= s.leaf_children[holders[k]].len() {
                break;
            }
            missed[k] = 0;
            k += 1;
        }
    }
}

fn binomial_u128(n: usize, k: usize) -> Option<u128> {
    let mut r: u128 = 1;
    for i in 0..k {
        r = r.checked_mul((n - i) as u128)? / (i as u128 + 1);
    }
    Some(r)
}

fn surjections_exact(tree: &ContourTree, s: &ShapeGraph) -> BigInt {
    match surjections::<i128>(tree, s) {
        Some(v) => BigInt::from(v),
        None => surjections::<BigInt>(tree, s).expect("big integers do not overflow"),
    }
}

// ---------------------------------------------------------------------------------------------
// Public counting API.

/// The transforms of one slice grouped by the shape of their reduced tree.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ShapeCount {
    /// The reduced tree's shape as a level sequence (pre-order depths, root first).
    pub shape: LevelSeq,
    /// Number of transforms with that reduced tree.
    pub transforms: BigUint,
    /// Automorphisms of the shape (= isomorphisms between two reduced trees of that shape).
    pub automorphisms: BigUint,
}

/// Census of the transforms of `tree` with exactly `c` blocks, by reduced-tree shape, among
/// shapes of height at most `max_height`. Shapes with no transform are left out.
pub fn side_census(tree: &ContourTree, c: usize, max_height: usize) -> Result<Vec<ShapeCount>> {
    let mut out = Vec::new();
    if c > tree.len() {
        return Ok(out);
    }
    let height = max_height.min(tree.max_depth());
    if height <= 1 || tree.is_flat() {
        check_star(c)?;
        if c == 0 || height >= 1 {
            let cl = Classes::new(tree);
            let aut = factorial(c);
            let t = cl.star_surjections(c) / &aut;
            if !t.is_zero() {
                let mut seq = vec![0u8];
                seq.extend(std::iter::repeat(1u8).take(c));
                out.push(ShapeCount { shape: seq, transforms: t, automorphisms: aut });
            }
        }
        return Ok(out);
    }
    let shapes = all_shapes(c + 1, height, SHAPE_BUDGET).ok_or_else(|| too_large(tree.len(), tree.len()))?;
    for seq in shapes {
        let g = ShapeGraph::from_level_seq(&seq);
        let surj = surjections_exact(tree, &g);
        if surj.is_zero() {
            continue;
        }
        let aut = Canon::new(&level_seq_to_parents(&seq)).automorphisms();
        let t = surj.to_biguint().unwrap_or_default() / &aut;
        out.push(ShapeCount { shape: seq, transforms: t, automorphisms: aut });
    }
    Ok(out)
}

fn too_large(m: usize, n: usize) -> CoreError {
    CoreError::TooLarge(format!(
        "exact counting between nested slices of {m} and {n} contours needs more than {SHAPE_BUDGET} \
         reduced-tree shapes; flat slices (up to {STAR_LIMIT} matched contours) and nested slices of up to 12 contours are always counted"
    ))
}

/// Number of candidates whose reduced trees have exactly `c` blocks
/// (that is, `m + n - 2c` singular points).
pub fn count_with_blocks(lower: &ContourTree, upper: &ContourTree, c: usize) -> Result<BigUint> {
    count_within(lower, upper, c, SHAPE_BUDGET)?.ok_or_else(|| too_large(lower.len(), upper.len()))
}

/// [`count_with_blocks`] where it needs at most `shapes` reduced-tree shapes (a count of
/// nested slices costs about one surjection count per shape); `None` beyond. Two slices one of
/// which is flat (stars only) are always counted.
pub fn count_within(lower: &ContourTree, upper: &ContourTree, c: usize, shapes: usize) -> Result<Option<BigUint>> {
    if c > lower.len() || c > upper.len() {
        return Ok(Some(BigUint::zero()));
    }
    let height = lower.max_depth().min(upper.max_depth());
    if height <= 1 {
        // only stars (or the empty tree) can be common to both sides
        if c > 0 && height == 0 {
            return Ok(Some(BigUint::zero()));
        }
        check_star(c)?;
        let l = Classes::new(lower).star_surjections(c);
        if l.is_zero() {
            return Ok(Some(l));
        }
        let u = Classes::new(upper).star_surjections(c);
        return Ok(Some(l * u / factorial(c)));
    }
    let Some(shapes) = all_shapes(c + 1, height, shapes) else { return Ok(None) };
    let mut total = BigUint::zero();
    for seq in shapes {
        let g = ShapeGraph::from_level_seq(&seq);
        let l = surjections_exact(lower, &g);
        if l.is_zero() {
            continue;
        }
        let u = surjections_exact(upper, &g);
        if u.is_zero() {
            continue;
        }
        let aut = BigInt::from(Canon::new(&level_seq_to_parents(&seq)).automorphisms());
        let (q, r) = (l * u).div_rem(&aut);
        debug_assert!(r.is_zero());
        total += q.to_biguint().unwrap_or_default();
    }
    Ok(Some(total))
}

/// Every feasible number of singular points with its number of candidates (nonzero only).
pub fn census(lower: &ContourTree, upper: &ContourTree) -> Result<BTreeMap<usize, BigUint>> {
    let (m, n) = (lower.len(), upper.len());
    let mut out = BTreeMap::new();
    let top = m.min(n);
    if lower.max_depth().min(upper.max_depth()) <= 1 {
        // stars only: the morphism counts H(k) serve every c
        check_star_limit(top, CENSUS_STAR_LIMIT, "a census of every number of singular points")?;
        let (lt, ut) = (Classes::new(lower).star_homs_table(top), Classes::new(upper).star_homs_table(top));
        let mut fact = BigUint::one();
        for c in 0..=top {
            if c > 0 {
                fact *= c;
            }
            if c > 0 && lower.max_depth().min(upper.max_depth()) == 0 {
                break;
            }
            let l = surjections_from_table(&lt, c);
            if l.is_zero() {
                continue;
            }
            let k = l * surjections_from_table(&ut, c) / &fact;
            if !k.is_zero() {
                out.insert(m + n - 2 * c, k);
            }
        }
        return Ok(out);
    }
    for c in 0..=m.min(n) {
        let k = count_with_blocks(lower, upper, c)?;
        if !k.is_zero() {
            out.insert(m + n - 2 * c, k);
        }
    }
    Ok(out)
}

/// The largest number of blocks any candidate reaches (`c_max`).
pub fn max_blocks(lower: &ContourTree, upper: &ContourTree) -> Result<usize> {
    let top = lower.len().min(upper.len());
    if lower.max_depth() <= 1 && upper.max_depth() <= 1 {
        // two flat slices: the star with c = min(m, n) leaves is reached by both (E0 the surplus)
        return Ok(top);
    }
    for c in (0..=top).rev() {
        if has_candidate(lower, upper, c)? {
            return Ok(c);
        }
    }
    Ok(0)
}

/// How much work ([`crate::enumerate::CandidateStream::steps`]) the search for one candidate
/// with `c` blocks may take before [`has_candidate`] counts them instead.
const EXISTENCE_STEPS: u64 = 20_000;

/// The most reduced-tree shapes of a quick count ([`count_within`]): slices with holes, whose
/// trees are shallow, need a few dozen (and a count takes about a millisecond), where
/// deeply nested ones need thousands (and tens of milliseconds).
pub const QUICK_COUNT_SHAPES: usize = 200;

/// Whether some candidate has exactly `c` blocks: a quick count where the trees are shallow
/// ([`QUICK_COUNT_SHAPES`]), else the enumeration's first candidate (or its end), which is
/// quick where a count over every reduced-tree shape is not (deeply nested slices), else the
/// count where the enumeration takes longer.
fn has_candidate(lower: &ContourTree, upper: &ContourTree, c: usize) -> Result<bool> {
    use crate::enumerate::CandidateStream;
    use std::sync::Arc;
    if let Some(k) = count_within(lower, upper, c, QUICK_COUNT_SHAPES)? {
        return Ok(!k.is_zero());
    }
    let mut st = CandidateStream::with_blocks(Arc::new(lower.clone()), Arc::new(upper.clone()), c);
    match st.advance_within(EXISTENCE_STEPS) {
        Some(found) => Ok(found),
        None => Ok(!count_with_blocks(lower, upper, c)?.is_zero()),
    }
}

/// Minimum number of singular points of an interspace (SPEC §5).
pub fn min_singularities(lower: &ContourTree, upper: &ContourTree) -> Result<usize> {
    Ok(lower.len() + upper.len() - 2 * max_blocks(lower, upper)?)
}

/// Checks a requested number of singular points and returns the number of blocks it means.
/// `None` is the minimum. Wrong parity or a value outside `[minimum, m + n]` is an error.
///
/// Every number of blocks from 0 up to the most has a candidate (tested below), so a given
/// `s` of the right parity within `m + n` is feasible exactly when its own number of blocks
/// has one: that one existence check, quick where the enumeration finds a candidate at once,
/// replaces the search for the most blocks, which tries every larger number first (40 ms
/// for 12 against 12 contours with holes), and the minimum is found only for an error.
pub fn blocks_for(lower: &ContourTree, upper: &ContourTree, s: Option<usize>) -> Result<usize> {
    let (m, n) = (lower.len(), upper.len());
    let Some(s) = s else { return max_blocks(lower, upper) };
    let feasible = || -> Result<String> { Ok(feasible_list(m + n - 2 * max_blocks(lower, upper)?, m + n)) };
    let parity = if (m + n) % 2 == 0 { "even" } else { "odd" };
    if s % 2 != (m + n) % 2 {
        return Err(CoreError::InfeasibleSingularities(format!(
            "{s} singular points is impossible between {m} and {n} contours: the number of singular \
             points has the parity of {m} + {n} = {} ({parity}); feasible values are {}",
            m + n,
            feasible()?
        )));
    }
    let c = (m + n).saturating_sub(s) / 2;
    if s > m + n || c > m.min(n) || !has_candidate(lower, upper, c)? {
        return Err(CoreError::InfeasibleSingularities(format!(
            "{s} singular points is out of range between {m} and {n} contours: feasible values are {}",
            feasible()?
        )));
    }
    Ok(c)
}

fn feasible_list(smin: usize, smax: usize) -> String {
    if smin == smax {
        format!("{smin} only")
    } else if smin + 2 == smax {
        format!("{smin} and {smax}")
    } else {
        format!("{smin}, {}, ..., {smax}", smin + 2)
    }
}

/// Number of candidates at `s` singular points (`None` = the minimum).
pub fn count(lower: &ContourTree, upper: &ContourTree, s: Option<usize>) -> Result<BigUint> {
    let c = blocks_for(lower, upper, s)?;
    count_with_blocks(lower, upper, c)
}


#[cfg(test)]
mod tests {
    use super::*;

    /// (upper, lower, s, count): SPEC §6.
    pub const TABLE: [(usize, usize, usize, u64); 39] = [
        (0, 3, 3, 1), (3, 6, 3, 2100), (6, 3, 3, 2100), (3, 3, 0, 6), (3, 3, 0, 6), (3, 4, 1, 60),
        (4, 3, 1, 60), (3, 3, 0, 6), (3, 5, 2, 390), (5, 5, 0, 120), (5, 4, 1, 360), (4, 6, 2, 3360),
        (6, 4, 2, 3360), (4, 4, 0, 24), (4, 2, 2, 50), (2, 2, 0, 2), (2, 0, 2, 1),
        (0, 3, 3, 1), (3, 4, 1, 60), (4, 5, 1, 360), (5, 5, 2, 5400), (5, 7, 4, 378000),
        (7, 8, 1, 181440), (8, 7, 1, 181440), (7, 7, 0, 5040), (7, 6, 3, 670320), (6, 6, 2, 52920),
        (6, 6, 0, 720), (6, 6, 0, 720), (6, 5, 1, 2520), (5, 5, 0, 120), (5, 5, 0, 120),
        (5, 3, 2, 390), (3, 2, 1, 12), (2, 2, 0, 2), (2, 2, 0, 2), (2, 2, 0, 2), (2, 2, 0, 2),
        (2, 0, 2, 1),
    ];

    #[test]
    fn paper_tables() {
        for &(u, l, s, k) in TABLE.iter() {
            let (lo, up) = (ContourTree::flat(l), ContourTree::flat(u));
            assert_eq!(count(&lo, &up, Some(s)).unwrap(), BigUint::from(k), "{u}-{l} s={s}");
            if s == l.abs_diff(u) {
                assert_eq!(count(&lo, &up, None).unwrap(), BigUint::from(k), "{u}-{l} minimum");
            }
        }
    }

    #[test]
    fn flat_closed_form_is_big() {
        let (a, b) = (ContourTree::flat(60), ContourTree::flat(70));
        let k = count(&a, &b, None).unwrap();
        // c = 60: 60! * S(61,61) * S(71,61)
        assert!(k.bits() > 250);
        assert_eq!(count(&a, &b, Some(130)).unwrap(), BigUint::one());
    }

    #[test]
    fn parity_and_range_errors() {
        let (a, b) = (ContourTree::flat(7), ContourTree::flat(6));
        assert!(matches!(count(&a, &b, Some(4)), Err(CoreError::InfeasibleSingularities(_))));
        assert!(matches!(count(&a, &b, Some(15)), Err(CoreError::InfeasibleSingularities(_))));
        assert_eq!(count(&a, &b, Some(13)).unwrap(), BigUint::one());
        assert_eq!(min_singularities(&a, &b).unwrap(), 1);
    }

    #[test]
    fn existence_agrees_with_the_count() {
        // every forest of up to 5 contours (parents before children) against a few others:
        // the enumeration's first candidate exists exactly when the count is not zero
        let forests = forests_up_to(5);
        let others = [vec![-1], vec![-1, 0], vec![-1, 0, 1], vec![-1, -1, 1], vec![-1, 0, 0, 2]];
        for f in forests.iter().step_by(7) {
            for o in &others {
                let (a, b) = (ContourTree::from_parents(f).unwrap(), ContourTree::from_parents(o).unwrap());
                for c in 0..=a.len().min(b.len()) {
                    let some = !count_with_blocks(&a, &b, c).unwrap().is_zero();
                    assert_eq!(has_candidate(&a, &b, c).unwrap(), some, "{f:?} vs {o:?}, c = {c}");
                    // (the enumeration's answer, which `has_candidate` takes past a quick count)
                    let mut st = crate::enumerate::CandidateStream::with_blocks(std::sync::Arc::new(a.clone()),
                                                                             std::sync::Arc::new(b.clone()), c);
                    assert_eq!(st.advance_within(EXISTENCE_STEPS).unwrap_or(some), some, "{f:?} vs {o:?}, c = {c}");
                }
            }
        }
    }

    #[test]
    fn every_number_of_blocks_up_to_the_most_has_a_candidate() {
        // (what `blocks_for` relies on: a requested s at or above the minimum is feasible
        // exactly when its own number of blocks has a candidate)
        for (f, g, a, b) in forest_pairs(5, 7, 13) {
            let most = max_blocks(&a, &b).unwrap();
            for c in 0..=most {
                assert!(!count_with_blocks(&a, &b, c).unwrap().is_zero(), "{f:?} vs {g:?}: c = {c} of at most {most}");
            }
        }
    }

    /// Pairs of forests of up to 6 contours (as parents, and as trees): every `every`-th
    /// forest against every `step`-th from the `x % shift`-th (`x` the first one's index).
    fn forest_pairs(every: usize, shift: usize, step: usize) -> Vec<(Vec<i64>, Vec<i64>, ContourTree, ContourTree)> {
        let forests = forests_up_to(6);
        let mut out = Vec::new();
        for (x, f) in forests.iter().enumerate().step_by(every) {
            for g in forests.iter().skip(x % shift).step_by(step) {
                out.push((f.clone(), g.clone(), ContourTree::from_parents(f).unwrap(), ContourTree::from_parents(g).unwrap()));
            }
        }
        out
    }

    /// Every forest of up to `k` contours, each as parents (a parent before its children).
    fn forests_up_to(k: usize) -> Vec<Vec<i64>> {
        let mut out: Vec<Vec<i64>> = vec![vec![]];
        let mut level = vec![vec![]];
        for _ in 0..k {
            let mut next = Vec::new();
            for p in &level {
                for parent in -1..p.len() as i64 {
                    let mut q: Vec<i64> = p.clone();
                    q.push(parent);
                    next.push(q);
                }
            }
            out.extend(next.iter().cloned());
            level = next;
        }
        out
    }

    #[test]
    fn a_count_within_a_shape_budget_is_the_count_or_none() {
        for (f, g, a, b) in forest_pairs(17, 5, 29) {
            for c in 0..=a.len().min(b.len()) {
                let full = count_with_blocks(&a, &b, c).unwrap();
                for budget in [1, 3, QUICK_COUNT_SHAPES] {
                    if let Some(k) = count_within(&a, &b, c, budget).unwrap() {
                        assert_eq!(k, full, "{f:?} vs {g:?}, c = {c}, budget {budget}");
                    }
                }
                assert_eq!(count_within(&a, &b, c, SHAPE_BUDGET).unwrap(), Some(full));
            }
        }
        // a chain of 12 nested contours needs more shapes than a quick count may take, while
        // 12 contours with holes (depth 2) need few
        let chain: Vec<i64> = (-1..11).collect();
        let chain = ContourTree::from_parents(&chain).unwrap();
        assert_eq!(count_within(&chain, &chain, 9, QUICK_COUNT_SHAPES).unwrap(), None);
        let holes = ContourTree::from_parents(&[-1, 0, -1, 2, -1, 4, -1, -1, 7, -1, -1, 10]).unwrap();
        assert!(count_within(&holes, &holes, 9, QUICK_COUNT_SHAPES).unwrap().is_some_and(|k| !k.is_zero()));
    }

    #[test]
    fn a_given_number_of_singular_points_between_nested_slices() {
        // a contour with a hole against two separate contours: the most blocks is 1, so s = 2
        // and 4 are feasible; s = 0 is out of range, and odd values have the wrong parity
        let (a, b) = (ContourTree::from_parents(&[-1, 0]).unwrap(), ContourTree::flat(2));
        assert_eq!(blocks_for(&a, &b, Some(2)).unwrap(), 1);
        assert_eq!(blocks_for(&a, &b, Some(4)).unwrap(), 0);
        assert_eq!(blocks_for(&a, &b, None).unwrap(), 1);
        for s in [0, 1, 3, 6] {
            let e = blocks_for(&a, &b, Some(s)).unwrap_err().to_string();
            assert!(e.contains("feasible values are 2 and 4"), "s = {s}: {e}");
        }
        // two rings against a chain of three: the most blocks is 2, so s = 1 is out of range
        let rings = ContourTree::from_parents(&[-1, 0, -1, 2]).unwrap();
        let chain = ContourTree::from_parents(&[-1, 0, 1]).unwrap();
        let most = max_blocks(&rings, &chain).unwrap();
        let smin = 7 - 2 * most;
        assert!(blocks_for(&rings, &chain, Some(smin)).is_ok());
        if smin >= 2 {
            assert!(matches!(blocks_for(&rings, &chain, Some(smin - 2)), Err(CoreError::InfeasibleSingularities(_))));
        }
    }

    #[test]
    fn nested_against_flat_uses_stars() {
        // a contour with a hole against two separate contours: c = 2 impossible (shapes differ)
        let a = ContourTree::from_parents(&[-1, 0]).unwrap();
        let b = ContourTree::flat(2);
        assert_eq!(max_blocks(&a, &b).unwrap(), 1);
        // c = 1: lower {a+b} (PC) or {a}, b E0; upper: 3 ways (join, drop one of two)
        assert_eq!(count_with_blocks(&a, &b, 1).unwrap(), BigUint::from(6u32));
    }
}
