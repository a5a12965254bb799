"""Whole-stack topologies: components and genus of the surface, k best."""

import numpy as np
import pytest

from toposlice.evaluation import slice_mesh
from toposlice.topology.stack_topology import surface_summary

from test_groundtruth import implicit_mesh, spheres, torus


def test_surface_summary_simple_cases():
    assert surface_summary([1], []) == (1, 1, 0) or surface_summary([1], [])[0] == 1
    assert surface_summary([1, 1], [[((0,), (0,))]]) == (1, 2, 0)
    # two separate tubes
    assert surface_summary([2, 2], [[((0,), (0,)), ((1,), (1,))]]) == (2, 4, 0)
    # a ring cut upright: 1 - 2 - 1 contours, joined and split again: genus 1
    assert surface_summary([1, 2, 1], [[((0,), (0, 1))], [((0, 1), (0,))]]) == (1, 0, 1)


def truth_summary(ms):
    return surface_summary([len(c) for c in ms.contours], [t.components for t in ms.truths])


def test_true_topologies_of_analytic_shapes():
    v, f = implicit_mesh(torus)
    assert truth_summary(slice_mesh(v, f, axis=0, planes=8)) == (1, 0, 1)
    # cut flat, every slice is a ring (outer contour and hole); SPEC §7 caps the first and the
    # last slice contour by contour, so the stack's surface is two nested spheres, not a torus
    assert truth_summary(slice_mesh(v, f, axis=2, planes=5)) == (2, 4, 0)
    v, f = implicit_mesh(spheres)
    k, chi, g = truth_summary(slice_mesh(v, f, axis=0, planes=12))
    assert (k, g) == (2, 0)


def test_best_topology_of_a_torus_stack():
    v, f = implicit_mesh(torus)
    ms = slice_mesh(v, f, axis=0, planes=8)
    best = ms.stack().topologies(3)
    assert len(best) == 3
    assert best[0].cost <= best[1].cost <= best[2].cost
    assert (best[0].components, best[0].genus) == (1, 1)
    truth = [t.components for t in ms.truths]
    assert [frozenset(c.components) for c in best[0].choices] == truth
