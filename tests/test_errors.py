"""Bad input gets a typed error with a clear message; nothing else escapes (no panic)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import toposlice
from toposlice import _core
from toposlice.errors import (
    InfeasibleSingularitiesError,
    InternalError,
    InvalidTreeError,
    ToposliceError,
)


@pytest.mark.parametrize(
    "tree, words",
    [
        ([-1, 5], ["lower slice", "contour 1", "parent 5", "out of range"]),
        ([1, 0], ["lower slice", "cycle", "0 -> 1 -> 0"]),
        ([0], ["own parent"]),
        ([-1, 2, 3, 1], ["cycle", "1 -> 2 -> 3 -> 1"]),
        ([-2, -1], ["contour 0", "parent -2"]),
        (-3, ["cannot be negative"]),
        (True, ["expected a number of contours"]),
        ("3", ["expected a number of contours"]),
        ([-1, 0.5], ["entry 1", "not an integer"]),
        ([[-1, -1]], ["one-dimensional"]),
        ([-1, None], ["entry 1"]),
    ],
)
def test_invalid_trees(tree, words):
    with pytest.raises(InvalidTreeError) as e:
        toposlice.count_candidates(tree, 2)
    for w in words:
        assert w in str(e.value)
    assert isinstance(e.value, ToposliceError) and isinstance(e.value, ValueError)


def test_upper_side_is_named():
    with pytest.raises(InvalidTreeError, match="upper slice"):
        toposlice.candidate_census(2, [-1, 7])


def test_numpy_parent_lists_are_accepted():
    assert toposlice.count_candidates(np.array([-1, -1, -1, 2]), np.int64(3)) == 12
    assert toposlice.count_candidates(np.array([-1.0, 0.0]), 2) == 6
    assert toposlice.count_candidates([], 0) == 1


@pytest.mark.parametrize("s, words", [(4, ["parity", "6 + 7 = 13", "odd"]), (15, ["out of range"]),
                                      (-1, ["negative"]), (2.5, ["integer"]), (True, ["integer"])])
def test_infeasible_singularities(s, words):
    with pytest.raises(InfeasibleSingularitiesError) as e:
        toposlice.count_candidates(6, 7, singularities=s)
    for w in words:
        assert w in str(e.value)
    with pytest.raises(InfeasibleSingularitiesError):
        toposlice.enumerate_candidates(6, 7, singularities=s)


def test_below_minimum_is_infeasible():
    # minimum for [-1, 0] against 2 flat is 2
    with pytest.raises(InfeasibleSingularitiesError, match="feasible values are 2 and 4"):
        toposlice.count_candidates([-1, 0], 2, singularities=0)


def test_enumerate_validates_at_the_call():
    with pytest.raises(InvalidTreeError):
        toposlice.enumerate_candidates([-1, 9], 1)  # no next() needed


def test_a_panic_in_the_core_becomes_internal_error():
    with pytest.raises(InternalError, match="deliberate panic"):
        _core._panic_for_test()


trees = st.one_of(
    st.integers(-3, 9),
    st.lists(st.integers(-3, 8), max_size=7),
    st.lists(st.one_of(st.integers(-2, 6), st.floats(allow_nan=True), st.none(), st.booleans()), max_size=5),
)


@settings(max_examples=300, deadline=None)
@given(lower=trees, upper=trees, s=st.one_of(st.none(), st.integers(-3, 20)))
def test_fuzz_valid_result_or_documented_error(lower, upper, s):
    try:
        k = toposlice.count_candidates(lower, upper, singularities=s)
    except BaseException as e:  # noqa: BLE001 - a PanicException is a BaseException
        assert isinstance(e, ToposliceError), f"{type(e).__name__}: {e}"
        assert str(e)
        return
    assert isinstance(k, int) and k >= 0
    census = toposlice.candidate_census(lower, upper)
    if s is None:
        assert k == census[min(census)]
    else:
        assert k == census.get(s, 0)


@settings(max_examples=150, deadline=None)
@given(lower=st.lists(st.integers(-1, 6), max_size=7), upper=st.lists(st.integers(-1, 6), max_size=7))
def test_fuzz_enumeration_never_crashes(lower, upper):
    try:
        it = toposlice.enumerate_candidates(lower, upper)
        for _, cand in zip(range(50), it):
            assert cand.singularities == toposlice.minimum_singularities(lower, upper)
    except BaseException as e:  # noqa: BLE001
        assert isinstance(e, InvalidTreeError), f"{type(e).__name__}: {e}"


def test_huge_integers_are_errors_not_overflows():
    with pytest.raises(InvalidTreeError, match="out of range"):
        toposlice.count_candidates([2**70], 1)
    with pytest.raises(InfeasibleSingularitiesError, match="out of range"):
        toposlice.count_candidates(2, 2, singularities=2**70)


def test_the_core_stub_names_every_function_of_the_extension():
    """``_core.pyi`` (shipped for type checkers) declares every public name of ``_core``."""
    import ast
    import pathlib

    from toposlice import _core

    stub = ast.parse((pathlib.Path(_core.__file__).parent / "_core.pyi").read_text())
    declared = set()
    for node in stub.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            declared.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            declared.add(node.target.id)
        elif isinstance(node, ast.Assign):
            declared.update(t.id for t in node.targets if isinstance(t, ast.Name))
    public = {n for n in dir(_core) if not n.startswith("_")}
    assert public - declared == set()
