"""The exact count and the enumeration against the brute-force reference (tests/oracle.py)."""

import random

import pytest

import toposlice
from toposlice import _core
import oracle

N_PAIRS = 300
MAX_CONTOURS = 6
ENUMERATE_UP_TO = 3000  # candidates compared one by one with the brute-force set


def _pairs():
    rng = random.Random(20261212)
    pairs = []
    while len(pairs) < N_PAIRS:
        a, b = oracle.random_tree(rng, MAX_CONTOURS), oracle.random_tree(rng, MAX_CONTOURS)
        pairs.append((a, b))
    return pairs


PAIRS = _pairs()


def test_pairs_are_mostly_nested():
    nested = sum(any(p >= 0 for p in a) or any(p >= 0 for p in b) for a, b in PAIRS)
    assert nested >= N_PAIRS // 2
    assert max(len(a) for a, _ in PAIRS) == MAX_CONTOURS


@pytest.mark.parametrize("k", range(0, N_PAIRS, 10))
def test_census_and_enumeration_match_brute_force(k):
    for lower, upper in PAIRS[k:k + 10]:
        brute, lt, ut = oracle.census(lower, upper, seed=k)
        assert toposlice.candidate_census(lower, upper) == brute, (lower, upper)
        assert toposlice.candidate_census(upper, lower) == brute  # symmetric
        assert toposlice.minimum_singularities(lower, upper) == next(iter(brute))
        lt_keys = {(tuple(sorted(e0)), blocks): tree for e0, blocks, tree in lt}
        ut_keys = {(tuple(sorted(e0)), blocks): tree for e0, blocks, tree in ut}
        m, n = len(lower), len(upper)
        for s, expected in brute.items():
            assert toposlice.count_candidates(lower, upper, singularities=s) == expected
            if expected > ENUMERATE_UP_TO:
                assert _core.stream_count(lower, upper, s)[0] == expected
                continue
            seen = set()
            for cand in toposlice.enumerate_candidates(lower, upper, singularities=s):
                assert cand.singularities == s
                # valid: both transforms are valid per the brute force, reduced trees agree
                lkey = (cand.lower_e0, cand.lower_blocks)
                ukey = (cand.upper_e0, cand.upper_blocks)
                assert lt_keys.get(_sorted_key(lkey)) is not None
                assert ut_keys.get(_sorted_key(ukey)) is not None
                # the matching is an isomorphism of the reduced trees
                mt = cand.matching
                assert sorted(mt) == list(range(len(mt)))
                for b, p in enumerate(cand.lower_tree):
                    assert cand.upper_tree[mt[b]] == (-1 if p < 0 else mt[p])
                key = oracle.key(cand.lower_e0, cand.lower_blocks, cand.upper_e0, cand.upper_blocks, mt)
                assert key not in seen, "duplicate candidate"
                seen.add(key)
            c = (m + n - s) // 2
            assert seen == set(oracle.candidates(lt, ut, c))


def _sorted_key(key):
    e0, blocks = key
    return tuple(sorted(e0)), tuple(sorted(blocks, key=min))


def test_reduced_trees_agree_with_the_literal_joins():
    rng = random.Random(5)
    for _ in range(40):
        lower = oracle.random_tree(rng, 5)
        upper = oracle.random_tree(rng, 5)
        _, lt, _ = oracle.census(lower, upper)
        trees = {(tuple(sorted(e0)), blocks): tree for e0, blocks, tree in lt}
        for s in toposlice.candidate_census(lower, upper):
            for cand in toposlice.enumerate_candidates(lower, upper, singularities=s):
                # relabel the candidate's reduced tree by blocks sorted by least member
                order = sorted(range(len(cand.lower_blocks)), key=lambda b: min(cand.lower_blocks[b]))
                pos = {b: i for i, b in enumerate(order)}
                relabelled = tuple(-1 if cand.lower_tree[b] < 0 else pos[cand.lower_tree[b]] for b in order)
                blocks = tuple(cand.lower_blocks[b] for b in order)
                assert trees[(cand.lower_e0, blocks)] == relabelled
