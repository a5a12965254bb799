"""Properties of the count and of candidates (hypothesis)."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

import toposlice
from toposlice import _core


@st.composite
def parent_lists(draw, max_size=7):
    n = draw(st.integers(0, max_size))
    raw = [draw(st.integers(-1, j - 1)) for j in range(n)]
    perm = draw(st.permutations(list(range(n))))
    out = [-1] * n
    for j, p in enumerate(raw):
        out[perm[j]] = -1 if p < 0 else perm[p]
    return out


@settings(max_examples=200, deadline=None)
@given(lower=parent_lists(), upper=parent_lists())
def test_census_is_symmetric_with_right_parity(lower, upper):
    census = toposlice.candidate_census(lower, upper)
    assert census == toposlice.candidate_census(upper, lower)
    m, n = len(lower), len(upper)
    assert all((s - m - n) % 2 == 0 and 0 <= s <= m + n for s in census)
    assert census[m + n] == 1  # everything vanishes: one candidate
    assert min(census) == toposlice.minimum_singularities(lower, upper)


@settings(max_examples=60, deadline=None)
@given(lower=parent_lists(6), upper=parent_lists(6))
def test_candidates_are_consistent(lower, upper):
    s = toposlice.minimum_singularities(lower, upper)
    n_stream = 0
    for cand in toposlice.enumerate_candidates(lower, upper):
        n_stream += 1
        if n_stream > 300:
            break
        # components partition the contours of both slices
        lo = sorted(j for c in cand.components for j in c[0])
        up = sorted(j for c in cand.components for j in c[1])
        assert lo == list(range(len(lower))) and up == list(range(len(upper)))
        assert cand.singularities == s == len(lower) + len(upper) - 2 * len(cand.matching)
        # e0 sets are closed under descendants
        for e0, parents in ((cand.lower_e0, lower), (cand.upper_e0, upper)):
            assert all(parents[j] < 0 or parents[j] not in e0 or j in e0 for j in range(len(parents)))
            assert all(parents[j] not in e0 for j in range(len(parents)) if j not in e0)
        # one singular point per vanishing contour, one join less than each block's size
        kinds = [p.kind for p in cand.singular_points]
        assert kinds.count("e0") == len(cand.lower_e0) + len(cand.upper_e0)
        joins = sum(len(b) - 1 for b in cand.lower_blocks + cand.upper_blocks)
        assert kinds.count("e1_si") + kinds.count("e1_pc") == joins
    total = toposlice.count_candidates(lower, upper)
    if n_stream <= 300:
        assert n_stream == total
    assert _core.stream_count(lower, upper, None)[0] == total


def test_flat_closed_form_for_large_slices():
    def stirling2(n, k):
        return sum((-1) ** j * math.comb(k, j) * (k - j) ** n for j in range(k + 1)) // math.factorial(k)

    for m, n, c in [(40, 50, 40), (30, 30, 10), (100, 120, 100)]:
        expected = math.factorial(c) * stirling2(m + 1, c + 1) * stirling2(n + 1, c + 1)
        assert toposlice.count_candidates(m, n, singularities=m + n - 2 * c) == expected
    assert toposlice.count_candidates(300, 300) == math.factorial(300)


def test_nested_up_to_twelve_contours():
    chain = [j - 1 for j in range(12)]
    holes = [-1] + [0] * 11
    census = toposlice.candidate_census(chain, chain)
    assert census[0] == 1 and census[24] == 1
    assert toposlice.count_candidates(holes, holes) == math.factorial(11)
    # a nested slice against a flat one of any size goes through the star formula
    assert toposlice.count_candidates(holes, 40) > 0


@settings(max_examples=200, deadline=None)
@given(tree=parent_lists(6), data=st.data())
def test_joins_are_order_independent(tree, data):
    """SPEC §4.3: replaying a block partition's joins in any order gives the same outcome."""
    import random

    import oracle

    n = len(tree)

    def depth(j):
        return 0 if tree[j] < 0 else 1 + depth(tree[j])

    e0 = set()
    for j in sorted(range(n), key=depth):  # random E0 set closed under descendants (parents first)
        if (tree[j] >= 0 and tree[j] in e0) or data.draw(st.booleans(), label=f"e0 {j}") and data.draw(st.booleans()):
            e0.add(j)
    surv = [j for j in range(n) if j not in e0]
    k = data.draw(st.integers(1, max(1, len(surv))))
    block_of = {j: data.draw(st.integers(0, k - 1)) for j in surv}
    first = oracle.replay(tree, block_of)
    for seed in range(4):
        assert oracle.replay(tree, block_of, random.Random(seed)) == first
