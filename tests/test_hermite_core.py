"""The core's interpolating refinement (``_core.hermite_bands``) against the numpy reference
(``tests/hermite_reference.py``): the same vertices, faces and crossings, bit for bit, on
the blocks of real structures and of random stacks."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import toposlice
from toposlice.mesh import pipeline as P
from toposlice.mesh.smoothing import _hermite_bands, smooth, tangents
from toposlice.stack import ContourStack

from conftest import circle, shared_file
from hermite_reference import reference_hermite_bands, reference_tangent_sums


def blocks_of(stack):
    """Per block of the unsmoothed build: (vertices, faces, fixed, tangents, pairs)."""
    r = toposlice.reconstruct(stack, smoothing="none")
    state = r._session["state"]
    lay = state.layout
    T = tangents(lay.points, lay.n, [P.block_tangent_sums(lay, b) for b in state.blocks])
    for blk in state.blocks:
        if len(blk.faces) == 0:
            continue
        ids, n_fixed, v, f = P.compact(lay, blk)
        fixed = np.zeros(len(v), dtype=bool)
        fixed[:n_fixed] = True
        yield v, f, fixed, T[ids[:n_fixed]], blk.pairs


def same(a, b):
    assert np.array_equal(a[0], b[0])
    assert np.array_equal(a[1], b[1])
    if a[2] is None or b[2] is None:
        assert a[2] is None and b[2] is None
    else:
        assert [tuple(map(int, p)) for p in a[2]] == [tuple(map(int, p)) for p in b[2]]


def check_stack(stack):
    n = 0
    for v, f, fixed, T, pairs in blocks_of(stack):
        same(_hermite_bands(v, f, fixed, base_pairs=pairs, T=T), reference_hermite_bands(v, f, fixed, base_pairs=pairs, T=T))
        n += 1
    return n


def test_the_core_sums_the_tangents_as_the_reference_does():
    from toposlice.mesh.smoothing import tangent_sums

    stack = toposlice.load(shared_file("rtstruct", "dicompyler-breast-rtss.dcm"), structure="Heart")
    r = toposlice.reconstruct(stack, smoothing="none")
    state = r._session["state"]
    lay = state.layout
    n = 0
    for blk in state.blocks:
        if len(blk.faces) == 0:
            continue
        ids, n_fixed, v, f = P.compact(lay, blk)
        for a, b in zip(tangent_sums(v, f, n_fixed), reference_tangent_sums(v, f, n_fixed)):
            assert a.shape == b.shape and np.array_equal(a, b)  # bit for bit
        n += 1
    assert n > 10
    # no faces, and a vertex id past the vertices, are handled
    empty = tangent_sums(np.zeros((0, 3)), np.zeros((0, 3), np.int64), 0)
    assert all(len(x) == 0 for x in empty)
    with pytest.raises(toposlice.ToposliceError):
        tangent_sums(np.zeros((2, 3)), np.array([[0, 1, 5]]), 2)


def test_the_core_refines_the_lt_lung_as_the_reference_does():
    stack = toposlice.load(shared_file("rtstruct", "dicompyler-breast-rtss.dcm"), structure="Lt Lung")
    assert check_stack(stack) > 50


@settings(max_examples=15, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 3), st.floats(-2, 2), st.floats(1.5, 3.5)), min_size=3, max_size=5))
def test_the_core_refines_random_stacks_as_the_reference_does(layout):
    slices = [(3.0 * k, [circle(10 * j + dx, 0.5 * dx, r * (1 + 0.1 * j), n=12 + 3 * j) for j in range(m)])
              for k, (m, dx, r) in enumerate(layout)]
    check_stack(ContourStack.from_slices(slices))


def test_smooth_takes_fixed_vertices_anywhere():
    """The public ``smooth`` numbers the fixed vertices first for the core and back: the same
    surface as with them first."""
    stack = ContourStack.from_slices([(0.0, [circle(0, 0, 4)]), (3.0, [circle(1, 0, 4)]), (6.0, [circle(0, 0, 3)])])
    r = toposlice.reconstruct(stack, smoothing="none")
    v, f = r.vertices, r.faces
    fixed = np.zeros(len(v), dtype=bool)
    fixed[: sum(len(c) for s in stack.slices for c in s.contours)] = True
    sv, sf = smooth(v, f, fixed)
    perm = np.random.default_rng(0).permutation(len(v))
    inv = np.empty_like(perm)
    inv[perm] = np.arange(len(v))
    pv, pf = smooth(v[perm], inv[f], fixed[perm])
    assert len(pv) == len(sv) and len(pf) == len(sf)
    assert np.allclose(pv[inv], sv[: len(v)])
    assert np.isclose(toposlice.mesh.check.mesh_volume(pv, pf), toposlice.mesh.check.mesh_volume(sv, sf))
    with pytest.raises(toposlice.ArgumentError, match="one flag per vertex"):
        smooth(v, f, fixed[:-1])
