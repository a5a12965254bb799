//! Candidates from their components: the matched parts and vanishing contours that a ranking
//! returns ([`crate::rank::Ranked`]) or that a user names (a topology file), turned into the
//! [`Candidate`] of SPEC §4 (fates, block parents, matching), validated.

use crate::enumerate::Candidate;
use crate::error::{CoreError, Result};
use crate::rank::{fold_check, Ranked};
use crate::transform::{Fate, Transform};
use crate::tree::ContourTree;

fn side_name(side: usize) -> &'static str {
    if side == 0 {
        "lower"
    } else {
        "upper"
    }
}

/// The block of each contour (None: vanishing) of both sides of a ranked candidate.
fn blocks_of(lt: &ContourTree, ut: &ContourTree, r: &Ranked) -> [Vec<Option<usize>>; 2] {
    let mut lb = vec![None; lt.len()];
    let mut ub = vec![None; ut.len()];
    for (p, (a, b)) in r.parts.iter().enumerate() {
        for &i in a {
            lb[i] = Some(p);
        }
        for &j in b {
            ub[j] = Some(p);
        }
    }
    [lb, ub]
}

fn transform(block_of: &[Option<usize>], block_parent: &[Option<usize>]) -> Transform {
    Transform {
        fate: block_of.iter().map(|x| x.map_or(Fate::Vanish, |b| Fate::Block(b as u32))).collect(),
        block_parent: block_parent.iter().map(|x| x.map(|b| b as u32)).collect(),
    }
}

/// The candidate of a ranked result (its parts are valid blocks by construction; a part that
/// is not is a bug of the ranking: [`CoreError::Internal`]).
pub fn ranked_candidate(lt: &ContourTree, ut: &ContourTree, r: &Ranked) -> Result<Candidate> {
    let c = r.parts.len();
    let [lb, ub] = blocks_of(lt, ut, r);
    let lpar = fold_check(lt, &lb, c).ok_or_else(|| CoreError::Internal("a ranked lower partition is not valid".into()))?;
    let upar = fold_check(ut, &ub, c).ok_or_else(|| CoreError::Internal("a ranked upper partition is not valid".into()))?;
    Ok(Candidate { lower: transform(&lb, &lpar), upper: transform(&ub, &upar), matching: (0..c as u32).collect() })
}

/// The candidate whose components are `components` (each a pair of lower contours and upper
/// contours), validated: every contour in exactly one component; a component is a vanishing
/// contour (one contour, other side empty) or a matched part; the blocks of both sides are
/// valid joins (a vanishing contour's descendants vanish too) and their reduced trees
/// correspond. Returns the [`Ranked`] form (cost 0) and the candidate.
pub fn candidate_from_components(lt: &ContourTree, ut: &ContourTree, components: &[(Vec<usize>, Vec<usize>)]) -> Result<(Ranked, Candidate)> {
    let bad = CoreError::OutOfRange;
    let mut seen = [vec![false; lt.len()], vec![false; ut.len()]];
    let mut parts = Vec::new();
    let mut e0 = [Vec::new(), Vec::new()];
    for (a, b) in components {
        for (side, v) in [(0, a), (1, b)] {
            for &x in v {
                let n = seen[side].len();
                if x >= n {
                    return Err(bad(format!("contour {x} does not exist on the {} slice ({n} contours)", side_name(side))));
                }
                if seen[side][x] {
                    return Err(bad(format!("contour {x} of the {} slice is in two components", side_name(side))));
                }
                seen[side][x] = true;
            }
        }
        match (a.len(), b.len()) {
            (0, 0) => return Err(bad("an empty component".into())),
            (1, 0) => e0[0].push(a[0]),
            (0, 1) => e0[1].push(b[0]),
            (_, 0) | (0, _) => return Err(bad("a component with several contours on one side only is outside the model".into())),
            _ => {
                let (mut a, mut b) = (a.clone(), b.clone());
                a.sort_unstable();
                b.sort_unstable();
                parts.push((a, b));
            }
        }
    }
    for (side, s) in seen.iter().enumerate() {
        if let Some(x) = s.iter().position(|v| !v) {
            return Err(bad(format!("contour {x} of the {} slice is in no component", side_name(side))));
        }
    }
    parts.sort();
    for v in e0.iter_mut() {
        v.sort_unstable();
    }
    let singularities = lt.len() + ut.len() - 2 * parts.len();
    let r = Ranked { cost: 0.0, singularities, parts, e0 };
    let c = r.parts.len();
    let [lb, ub] = blocks_of(lt, ut, &r);
    let lp = fold_check(lt, &lb, c).ok_or_else(|| bad("the lower blocks cannot be joined (or a vanishing contour's descendant survives)".into()))?;
    let up = fold_check(ut, &ub, c).ok_or_else(|| bad("the upper blocks cannot be joined (or a vanishing contour's descendant survives)".into()))?;
    if lp != up {
        return Err(bad("the matched blocks' reduced trees do not correspond (not an isomorphism)".into()));
    }
    let cand = Candidate { lower: transform(&lb, &lp), upper: transform(&ub, &up), matching: (0..c as u32).collect() };
    Ok((r, cand))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::enumerate::CandidateStream;
    use std::sync::Arc;

    fn t(p: &[i64]) -> ContourTree {
        ContourTree::from_parents_on(p, None).unwrap()
    }

    /// Every enumerated candidate comes back from its own components (brute-force oracle).
    #[test]
    fn every_candidate_is_rebuilt_from_its_components() {
        for (lo, up) in [(vec![-1, -1], vec![-1]), (vec![-1, 0], vec![-1, -1]), (vec![-1, -1, 1], vec![-1, 0, -1])] {
            let (lt, ut) = (t(&lo), t(&up));
            let mut st = CandidateStream::new(Arc::new(lt.clone()), Arc::new(ut.clone()), None).unwrap();
            let mut n = 0;
            while st.advance() {
                let c = st.current();
                let nb = c.matching.len();
                let mut comps: Vec<(Vec<usize>, Vec<usize>)> = vec![(vec![], vec![]); nb];
                let mut extra = Vec::new();
                for (i, f) in c.lower.fate.iter().enumerate() {
                    match f {
                        Fate::Block(b) => comps[*b as usize].0.push(i),
                        Fate::Vanish => extra.push((vec![i], vec![])),
                    }
                }
                for (j, f) in c.upper.fate.iter().enumerate() {
                    match f {
                        Fate::Block(b) => {
                            let lower_block = c.matching.iter().position(|&m| m == *b).unwrap();
                            comps[lower_block].1.push(j)
                        }
                        Fate::Vanish => extra.push((vec![], vec![j])),
                    }
                }
                comps.extend(extra);
                let (r, _) = candidate_from_components(&lt, &ut, &comps).unwrap();
                assert_eq!(r.singularities, c.singularities());
                n += 1;
            }
            assert!(n > 0);
        }
    }

    #[test]
    fn bad_components_are_refused() {
        let (lt, ut) = (t(&[-1, -1]), t(&[-1]));
        assert!(candidate_from_components(&lt, &ut, &[(vec![0], vec![0])]).is_err()); // contour 1 in none
        assert!(candidate_from_components(&lt, &ut, &[(vec![0, 1, 1], vec![0])]).is_err()); // twice
        assert!(candidate_from_components(&lt, &ut, &[(vec![0, 1], vec![])]).is_err()); // one side only
        assert!(candidate_from_components(&lt, &ut, &[(vec![0, 5], vec![0])]).is_err()); // no such contour
        assert!(candidate_from_components(&lt, &ut, &[(vec![0, 1], vec![0])]).is_ok());
    }
}
