"""ContourStack construction, validation and repairs (SPEC §1–2)."""

import numpy as np
import pytest

from conftest import square
from toposlice.errors import ContourError, ToposliceError
from toposlice.stack import ContourStack


def build(*slices, **kw):
    return ContourStack.from_slices(list(slices), source={"path": "in.json"}, **kw)


def test_trees_by_containment_and_orientation():
    st = build((0.0, [square(3, 3, 1), square(0, 0, 10), square(20, 0, 1), square(2, 2, 4)]))
    s = st.slices[0]
    assert s.contour_tree() == [3, -1, -1, 1]
    assert s.depths() == [3, 1, 1, 2]
    assert all(a > 0 for a in s.areas())  # stored counter-clockwise
    assert s.material_area() == pytest.approx(100 - 16 + 1 + 1)


def test_repairs_closing_point_duplicates_and_order():
    cw = [[0, 0], [0, 10], [10, 10], [10, 10], [10, 0], [0, 0]]
    st = build((5.0, [square(0, 0, 1)]), (1.0, [cw]))
    assert list(st.z) == [1.0, 5.0]
    c = st.slices[0].contours[0]
    assert c.shape == (4, 2) and not c.flags.writeable
    assert st.slices[0].areas()[0] == pytest.approx(100.0)


def test_near_touching_contours_are_fine():
    # a hole touching its outer contour at one point; two outer contours touching at a corner
    outer = square(0, 0, 10)
    hole = [[0, 5], [3, 3], [3, 7]]
    st = build((0.0, [outer, hole, square(10, 10, 2)]))
    assert st.slices[0].contour_tree() == [-1, 0, -1]


@pytest.mark.parametrize(
    "contours, words",
    [
        ([[[0, 0], [2, 2], [2, 0], [0, 2]]], ["contour 0", "intersects itself", "(1, 1)"]),
        ([square(0, 0, 2), square(1, 1, 2)], ["contour 0 and contour 1 cross"]),
        ([square(0, 0, 2), [[2, 0], [4, 0], [4, 2], [2, 2]]], ["overlap along an edge"]),
        ([square(0, 0, 2), square(0, 0, 2)], ["overlap"]),
        ([[[0, 0], [1, 0], [2, 0]]], ["zero area"]),
        ([[[0, 0], [1, 0], [1, 0]]], ["fewer than 3 distinct points"]),
        ([[[0, 0], [1, 0], [np.nan, 1]]], ["point 2", "non-finite"]),
        ([[[0, 0], [1, 0]]], ["fewer than 3"]),
        ([[[0, 0, 0], [1, 0, 0], [1, 1, 0.5]]], ["point 2 is off the slice's plane"]),
        ([[1, 2, 3]], ["shape"]),
        ([[[0, 0], [4, 0], [4, 4], [2, 2], [0, 4], [2, 2]]], ["contour 0", "itself"]),
    ],
)
def test_refused_contours_name_file_slice_and_contour(contours, words):
    with pytest.raises(ContourError) as e:
        build((0.0, contours))
    msg = str(e.value)
    assert msg.startswith("in.json: slice 0 (z = 0 mm)"), msg
    for w in words:
        assert w in msg, msg
    assert e.value.path == "in.json" and e.value.slice == 0


def test_two_slices_at_one_height_and_bad_heights():
    with pytest.raises(ContourError, match="same height z = 1"):
        build((1.0, [square(0, 0, 1)]), (1.0, [square(5, 5, 1)]))
    with pytest.raises(ContourError, match="non-finite height"):
        build((float("inf"), []))
    with pytest.raises(ContourError, match="not a number"):
        build(("a", []))


def test_keyholes_split_only_on_request():
    keyhole = [[0, 0], [10, 0], [10, 10], [0, 10], [0, 5], [2, 5], [2, 8], [8, 8], [8, 2], [2, 2], [2, 5], [0, 5]]
    with pytest.raises(ContourError, match="keyhole"):
        build((0.0, [keyhole]))
    st = build((0.0, [keyhole, square(20, 0, 1)]), split_keyholes=True)
    s = st.slices[0]
    assert len(s) == 3 and s.origin == (0, 0, 1)
    assert sorted(s.depths()) == [1, 1, 2]
    assert s.material_area() == pytest.approx(100 - 36 + 1)


def test_interspaces_count_candidates():
    st = build((0.0, [square(0, 0, 10), square(2, 2, 4)]), (1.0, [square(0, 0, 10)]), (2.0, []))
    its = st.interspaces
    assert [len(i.lower) for i in its] == [2, 1]
    assert its[0].minimum_singularities() == 1 and its[0].count() == 2
    assert its[1].count() == 1 and its[1].census() == {1: 1}
    assert st.interspace(-1).index == 1
    with pytest.raises(ToposliceError, match="does not exist"):
        st.interspace(2)
    assert next(its[0].candidates()).singularities == 1
