"""The slices cleaned in one core call (``toposlice.stack._clean_in_core``) are the slices the
interpreter's path (``_build_slice``) makes, to the last bit: on every structure of the
shared structure sets, on random stacks (touching, pinched, nearly flat, clockwise, with
repeated points, off their planes) and wherever the core declines a slice (the interpreter's
path then names what is wrong, as before)."""

import pathlib

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import toposlice.stack as stack_mod
from conftest import SHARED, circle
from toposlice.errors import ToposliceError
from toposlice.stack import ContourStack


def interpreted(monkeypatch):
    """A context in which every slice goes through ``_build_slice``."""
    monkeypatch.setattr(stack_mod, "_clean_in_core", lambda *a, **k: None)


def same_slices(a: ContourStack, b: ContourStack) -> None:
    assert len(a.slices) == len(b.slices)
    for s, t in zip(a.slices, b.slices):
        assert s.z == t.z
        assert s.origin == t.origin
        assert tuple(s._parents) == tuple(t._parents)
        assert len(s.contours) == len(t.contours)
        for c, d in zip(s.contours, t.contours):
            assert c.dtype == d.dtype == np.float64 and c.shape == d.shape
            assert c.tobytes() == d.tobytes()
            assert not c.flags.writeable


def both(monkeypatch, build):
    """``build()`` with the core's path, then with the interpreter's only: both stacks, or both
    errors' messages."""
    def run():
        try:
            return build(), None
        except ToposliceError as e:
            return None, f"{type(e).__name__}: {e}"

    fast = run()
    with monkeypatch.context() as m:
        interpreted(m)
        slow = run()
    return fast, slow


RTSTRUCTS = sorted((SHARED / "rtstruct").glob("*.dcm")) if (SHARED / "rtstruct").exists() else []


@pytest.mark.skipif(not RTSTRUCTS, reason=f"shared test data not found at {SHARED} (it is beside the repository in CI)")
@pytest.mark.parametrize("path", RTSTRUCTS, ids=lambda p: p.name)
def test_every_shared_structure_is_cleaned_as_the_interpreter_cleans_it(monkeypatch, path):
    import toposlice

    from toposlice.io.rtstruct import list_structures

    names = [s.name for s in list_structures(path)]
    assert names
    for name in names:
        (a, ea), (b, eb) = both(monkeypatch, lambda: toposlice.load(path, structure=name))
        assert ea == eb  # (the same stack, or the same error: the ibsi phantom's GTV is refused)
        if a is not None:
            same_slices(a, b)


def test_slices_the_core_declines_get_the_interpreters_messages(monkeypatch):
    sq = lambda x, y, s: np.array([[x, y], [x + s, y], [x + s, y + s], [x, y + s]], float)
    bow = np.array([[0, 0], [2, 2], [2, 0], [0, 2]], float)  # crosses itself
    keyhole = np.array([[0, 0], [4, 0], [4, 4], [2, 4], [2, 3], [3, 3], [3, 1], [1, 1], [1, 3], [2, 3], [2, 4],
                        [0, 4]], float)  # a hole joined to its outer contour by a channel
    cases = [
        [(0.0, [sq(0, 0, 2)]), (1.0, [bow])],
        [(0.0, [sq(0, 0, 2), sq(2, 0, 2)]), (1.0, [sq(0, 0, 4)])],  # two squares sharing an edge
        [(0.0, [sq(0, 0, 2), sq(2, 2, 2)]), (1.0, [sq(0, 0, 4)])],  # sharing a corner point
        [(0.0, [sq(0, 0, 2)[::-1]]), (1.0, [np.array([[0, 0], [1, 1e-13], [2, 0]], float)])],  # flat
        [(0.0, [np.array([[0, 0], [0, 0], [1, 0], [1, 1], [1, 1], [0, 0]], float)]), (1.0, [sq(0, 0, 1)])],
        [(0.0, [keyhole]), (1.0, [sq(0, 0, 4)])],
        [(0.0, [np.c_[sq(0, 0, 2), [0.0, 0, 0, 0.1]]]), (1.0, [sq(0, 0, 2)])],  # off its plane
        [(0.0, [sq(0, 0, 2), sq(0, 0, 2)]), (1.0, [sq(0, 0, 2)])],  # coincide
        [(0.0, [np.array([[0, 0], [np.nan, 0], [1, 1]], float)]), (1.0, [sq(0, 0, 2)])],
        # a corner shared to within a tenth of the tolerance (moved apart by separate_touching)
        [(0.0, [sq(0, 0, 2), sq(2 + 1e-10, 2 - 1e-10, 2)]), (1.0, [sq(0, 0, 4)])],
        [(0.0, [sq(0, 0, 2), sq(2 + 3e-9, 2, 2)]), (1.0, [sq(0, 0, 4)])],
    ]
    for slices in cases:
        for keyholes in (False, True):
            (a, ea), (b, eb) = both(monkeypatch, lambda: ContourStack.from_slices(slices, split_keyholes=keyholes))
            assert ea == eb
            if a is not None:
                same_slices(a, b)


@st.composite
def jagged_slices(draw):
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    slices = []
    for k in range(draw(st.integers(1, 4))):
        contours = []
        for _ in range(draw(st.integers(0, 4))):
            n = int(rng.integers(3, 40))
            c = circle(rng.uniform(-30, 30), rng.uniform(-30, 30), rng.uniform(0.01, 20), n)
            c = c * rng.uniform(0.6, 1.0, size=(n, 1)) if rng.random() < 0.5 else c
            if rng.random() < 0.3:
                c = c[::-1]
            if rng.random() < 0.2:  # repeated points
                c = np.repeat(c, rng.integers(1, 3, size=n), axis=0)
            if rng.random() < 0.2:  # on a coarse grid: shared points and touching
                c = np.round(c)
            if rng.random() < 0.2:
                c = np.c_[c, np.full(len(c), float(k)) + rng.choice([0.0, 1e-7, 1e-3])]
            contours.append(c)
        if contours and len({c.shape[1] for c in contours}) > 1:
            contours = [c[:, :2] for c in contours]
        slices.append((float(k), contours))
    return slices


@settings(max_examples=150, deadline=None)
@given(jagged_slices(), st.booleans())
def test_random_stacks_are_cleaned_as_the_interpreter_cleans_them(slices, keyholes):
    with pytest.MonkeyPatch.context() as mp:
        (a, ea), (b, eb) = both(mp, lambda: ContourStack.from_slices(slices, split_keyholes=keyholes))
    assert ea == eb
    if a is not None:
        same_slices(a, b)
