"""Ground truth from meshes (SPEC §8) on analytic shapes made by marching cubes."""

import numpy as np
import pytest

from toposlice.evaluation import slice_mesh

measure = pytest.importorskip("skimage.measure")


def implicit_mesh(fn, lo=-2.0, hi=2.0, n=72):
    g = np.linspace(lo, hi, n)
    x, y, z = np.meshgrid(g, g, g, indexing="ij")
    verts, faces, _, _ = measure.marching_cubes(fn(x, y, z), 0.0, spacing=(g[1] - g[0],) * 3)
    return verts + lo, faces


def torus(x, y, z, R=1.0, r=0.4):
    return (np.sqrt(x**2 + y**2) - R) ** 2 + z**2 - r**2


def spheres(x, y, z):
    return np.minimum((x + 0.9) ** 2 + y**2 + z**2 - 0.5**2, (x - 0.9) ** 2 + y**2 + z**2 - 0.6**2)


def segment_distance(p, a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    ab = b - a
    t = np.clip(((p[..., 0] - a[0]) * ab[0] + (p[..., 1] - a[1]) * ab[1] + (p[..., 2] - a[2]) * ab[2]) / ab.dot(ab), 0, 1)
    d = p - (a + t[..., None] * ab)
    return np.sqrt((d**2).sum(-1))


def y_tube(x, y, z):
    p = np.stack([x, y, z], -1)
    d = np.minimum(segment_distance(p, (0, 0, -1.6), (0, 0, 0)),
                   np.minimum(segment_distance(p, (0, 0, 0), (0.9, 0, 1.5)), segment_distance(p, (0, 0, 0), (-0.9, 0, 1.5))))
    return d - 0.3


def test_torus_cut_flat():
    v, f = implicit_mesh(torus)
    ms = slice_mesh(v, f, axis=2, heights=[-0.3, -0.1, 0.1, 0.3])
    assert [len(c) for c in ms.contours] == [2, 2, 2, 2]
    st = ms.stack()
    assert all(sorted(s.contour_tree()) == [-1, 0] for s in st)  # a ring: outer contour and its hole
    for t in ms.truths:
        assert t.in_model
        assert len(t.components) == 2 and all(len(a) == 1 and len(b) == 1 for a, b in t.components)
        assert t.singularities == 0


def test_torus_cut_upright():
    v, f = implicit_mesh(torus)
    ms = slice_mesh(v, f, axis=0, heights=[-1.2, -1.05, -0.3, 0.3, 1.2])
    assert [len(c) for c in ms.contours] == [1, 1, 2, 2, 1]
    t01, t12, t23, t34 = ms.truths
    assert t01.in_model and t01.components == frozenset({((0,), (0,))})
    assert t12.in_model and t12.components == frozenset({((0,), (0, 1))})  # the ring splits in two tubes
    assert len(t23.components) == 2 and t23.in_model
    assert t34.in_model and len(t34.components) == 1 and len(next(iter(t34.components))[0]) == 2


def test_torus_whole_in_one_slab_is_outside_the_model():
    v, f = implicit_mesh(torus)
    ms = slice_mesh(v, f, axis=0, heights=[-1.3, 1.3])
    (t,) = ms.truths
    assert not t.in_model and "genus 1" in t.reason


def test_two_spheres():
    v, f = implicit_mesh(spheres)
    ms = slice_mesh(v, f, axis=0, heights=[-1.2, -0.6, 0.6, 1.2])
    assert [len(c) for c in ms.contours] == [1, 1, 1, 1]
    t0, t1, t2 = ms.truths
    assert t0.components == frozenset({((0,), (0,))}) and t0.in_model
    assert t1.components == frozenset({((0,), ()), ((), (0,))}) and t1.in_model  # a cap each, no link
    assert t1.singularities == 2
    # a sphere entirely between two planes touches neither
    ms = slice_mesh(v, f, axis=0, heights=[-1.5, 0.0])
    assert not ms.truths[0].in_model and "touches no plane" in ms.truths[0].reason


def test_y_shaped_tube_branches():
    v, f = implicit_mesh(y_tube)
    ms = slice_mesh(v, f, axis=2, heights=[-1.0, -0.4, 0.9, 1.3])
    assert [len(c) for c in ms.contours] == [1, 1, 2, 2]
    t0, t1, t2 = ms.truths
    assert t0.components == frozenset({((0,), (0,))})
    assert t1.components == frozenset({((0,), (0, 1))}) and t1.in_model and t1.singularities == 1
    assert t2.components == frozenset({((0,), (0,)), ((1,), (1,))}) or t2.components == frozenset({((0,), (1,)), ((1,), (0,))})
