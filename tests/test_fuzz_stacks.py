"""Malformed stacks: a valid stack or a documented error, never a crash (hypothesis)."""

import json
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from toposlice.errors import ToposliceError
from toposlice.io.json_stack import loads
from toposlice.stack import ContourStack

coord = st.one_of(
    st.floats(-50, 50, allow_nan=False),
    st.sampled_from([0.0, 1.0, 1e-12, float("nan"), float("inf"), -float("inf")]),
    st.integers(-5, 5),
)
point = st.tuples(coord, coord)


@st.composite
def polygon(draw):
    kind = draw(st.sampled_from(["random", "circle", "degenerate", "duplicate", "bow"]))
    if kind == "random":
        return draw(st.lists(point, min_size=0, max_size=8))
    if kind == "circle":
        n = draw(st.integers(3, 12))
        cx, cy = draw(st.floats(-20, 20)), draw(st.floats(-20, 20))
        r = draw(st.floats(0.1, 15))
        pts = [(cx + r * math.cos(2 * math.pi * k / n), cy + r * math.sin(2 * math.pi * k / n)) for k in range(n)]
        if draw(st.booleans()):
            pts.append(pts[0])
        return pts
    if kind == "degenerate":
        x = draw(st.floats(-5, 5))
        return [(x, 0), (x + 1, 0), (x + 2, 0)]
    if kind == "duplicate":
        p = draw(point)
        return [p, p, p, draw(point)]
    return [(0, 0), (2, 2), (2, 0), (0, 2)]


slices = st.lists(st.tuples(st.one_of(st.floats(-10, 10), st.sampled_from([0.0, 1.0, float("nan")])),
                            st.lists(polygon(), max_size=4)), max_size=4)


def check_valid(stack: ContourStack):
    zs = stack.z
    assert np.all(np.diff(zs) > 0)
    for s in stack:
        tree = s.contour_tree()
        assert len(tree) == len(s.contours)
        for c in s.contours:
            assert c.ndim == 2 and c.shape[1] == 2 and len(c) >= 3 and np.isfinite(c).all()
        assert all(a > 0 for a in s.areas())
    for it in stack.interspaces:
        assert it.count() >= 1


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(slices)
def test_random_stacks(raw):
    try:
        stack = ContourStack.from_slices(raw, source={"path": "fuzz"})
    except BaseException as e:  # noqa: BLE001 - a PanicException is a BaseException
        assert isinstance(e, ToposliceError), f"{type(e).__name__}: {e}"
        assert str(e).startswith("fuzz")
        return
    check_valid(stack)


@settings(max_examples=200, deadline=None)
@given(slices, st.booleans())
def test_random_json_documents(raw, mangle):
    doc = {"format": "toposlice-contours", "version": 1, "units": "mm",
           "slices": [{"z": z, "contours": [[list(p) for p in c] for c in cs]} for z, cs in raw]}
    text = json.dumps(doc)
    if mangle:
        text = text[: len(text) // 2]
    try:
        stack = loads(text, path="fuzz.json")
    except BaseException as e:  # noqa: BLE001
        assert isinstance(e, ToposliceError), f"{type(e).__name__}: {e}"
        assert str(e).startswith("fuzz.json")
        return
    check_valid(stack)


@settings(max_examples=150, deadline=None)
@given(st.lists(polygon(), min_size=1, max_size=3))
def test_keyhole_splitting_never_crashes(contours):
    try:
        stack = ContourStack.from_slices([(0.0, contours)], source={"path": "fuzz"}, split_keyholes=True)
    except BaseException as e:  # noqa: BLE001
        assert isinstance(e, ToposliceError), f"{type(e).__name__}: {e}"
        return
    check_valid(stack)
