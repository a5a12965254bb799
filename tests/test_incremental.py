"""Issue 11, item 4: changing the choice of one interspace (or the whole topology) rebuilds only
what the change touches, and the result equals a full rebuild with the same choices: the same
vertices, faces and report."""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import shared_file
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_reconstruct_property import stacks

import toposlice
from toposlice.errors import ArgumentError, OutOfRangeError, ToposliceError
from toposlice.mesh.check import check_mesh
from toposlice.stack import ContourStack


def same(a, b):
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)
    assert a.report == b.report
    assert a.choices == b.choices and a.smoothing == b.smoothing and (a.joins, a.end_caps) == (b.joins, b.end_caps)


def alternatives(stack, limit):
    """(interspace, second-best candidate) for the interspaces that have one."""
    out = []
    for it in stack.interspaces:
        r = it.ranked(2)
        if len(r.candidates) > 1:
            out.append((it.index, r.candidates[1]))
        if len(out) >= limit:
            break
    return out


@pytest.mark.parametrize("smoothing", ["interpolating", "none"])
def test_rechoose_on_lt_lung_equals_a_full_rebuild(smoothing):
    st_ = toposlice.load(shared_file("rtstruct", "dicompyler-breast-rtss.dcm"), structure="Lt Lung")
    r = toposlice.reconstruct(st_, smoothing=smoothing)
    alts = alternatives(st_, 3)
    assert alts
    for i, cand in alts:
        r2 = r.rechoose(i, cand)
        assert r2.choices[i] == cand and r2.choices[:i] == r.choices[:i]
        same(r2, toposlice.reconstruct(st_, r2.choices, smoothing=smoothing))
        # and back: the first surface again
        same(r2.rechoose(i, r.choices[i]), r)
        check = check_mesh(r2.vertices, r2.faces)
        assert check.ok and check.self_intersections == r2.report.self_intersections


def test_with_topology_file_equals_a_full_rebuild(tmp_path):
    from toposlice.topology.topology_file import save_topology

    st_ = toposlice.load(shared_file("rtstruct", "dicompyler-breast-rtss.dcm"), structure="Heart")
    base = toposlice.reconstruct(st_)
    choices = list(base.choices)
    for i, cand in alternatives(st_, 2):
        choices[i] = cand
    path = tmp_path / "heart.topo.json"
    save_topology(path, choices)
    same(base.with_topology(path), toposlice.reconstruct(st_, path))


def test_rechoose_refuses_bad_arguments():
    from toposlice.demo import sample_stacks

    st_ = sample_stacks()["ring"]
    r = toposlice.reconstruct(st_)
    with pytest.raises(OutOfRangeError, match="interspace must be"):
        r.rechoose(len(r.choices), r.choices[0])
    with pytest.raises(ArgumentError, match="Candidate"):
        r.rechoose(0, "best")
    other = ContourStack.from_slices([(0.0, [[[0, 0], [1, 0], [1, 1]], [[3, 0], [4, 0], [4, 1]]]),
                                      (1.0, [[[0, 0], [4, 0], [4, 1]]])])
    with pytest.raises(ArgumentError, match="not a candidate of this interspace"):
        r.rechoose(0, other.interspaces[0].ranked(1).best)


@settings(max_examples=int(os.environ.get("TOPOSLICE_PROPERTY_EXAMPLES", "40")) // 2, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(stacks(), st.sampled_from(["none", "interpolating"]), st.sampled_from(["morph", "bridge"]), st.data())
def test_random_rechoose_equals_a_full_rebuild(raw, smoothing, joins, data):
    stack = ContourStack.from_slices(raw)
    try:
        r = toposlice.reconstruct(stack, smoothing=smoothing, joins=joins)
    except ToposliceError:
        return
    i = data.draw(st.integers(0, len(stack.interspaces) - 1))
    cands = stack.interspaces[i].ranked(4).candidates
    cand = data.draw(st.sampled_from(cands))
    try:
        full = toposlice.reconstruct(stack, [*r.choices[:i], cand, *r.choices[i + 1:]], smoothing=smoothing,
                                     joins=joins)
    except ToposliceError as e:
        with pytest.raises(type(e)):
            r.rechoose(i, cand)
        return
    same(r.rechoose(i, cand), full)
