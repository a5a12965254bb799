"""Random stacks reconstruct to a closed manifold with the predicted topology, or a documented
error (hypothesis). ``TOPOSLICE_PROPERTY_EXAMPLES=400`` runs more examples than CI's 40."""

import os

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from toposlice.errors import InternalError, ToposliceError
from toposlice.mesh.reconstruct import reconstruct
from toposlice.stack import ContourStack
from toposlice.topology.stack_topology import surface_summary

from conftest import circle



@st.composite
def stacks(draw):
    n_slices = draw(st.integers(2, 6))
    slices = []
    for k in range(n_slices):
        contours = []
        for cell in range(draw(st.integers(1, 3))):
            cx = 12.0 * cell + draw(st.floats(-1.5, 1.5))
            cy = draw(st.floats(-1.5, 1.5))
            r = draw(st.floats(2.0, 4.5))
            contours.append(circle(cx, cy, r, draw(st.integers(6, 30))))
            if draw(st.booleans()) and draw(st.booleans()):
                contours.append(circle(cx, cy, r * draw(st.floats(0.2, 0.6)), draw(st.integers(5, 20))))
        slices.append((2.0 * k, contours))
    return slices


@settings(max_examples=int(os.environ.get("TOPOSLICE_PROPERTY_EXAMPLES", "40")), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(stacks(), st.sampled_from(["none", "interpolating"]), st.sampled_from(["morph", "bridge"]))
def test_random_stacks_reconstruct(raw, smoothing, joins):
    from toposlice.mesh.check import check_mesh
    from toposlice.topology.stack_topology import end_regions

    stack = ContourStack.from_slices(raw)
    try:
        r = reconstruct(stack, smoothing=smoothing, joins=joins)
    except InternalError:
        raise
    except ToposliceError:
        return
    assert r.report.ok
    # (another way than asked is used, with a warning, when the asked one cannot make the topology)
    assert (r.joins, r.end_caps) == (joins, "smooth") or r.warnings
    regions = end_regions(stack, "regions" if (r.joins == "morph" or r.end_caps == "flat") else "contours")
    k, _, g = surface_summary([len(s) for s in stack.slices], [c.components for c in r.choices], regions)
    assert (r.report.components, r.report.genus) == (k, g)
    full = check_mesh(r.vertices, r.faces)  # the final mesh itself, checked from scratch
    assert full.ok and (full.components, full.genus) == (k, g)
    assert full.self_intersections == r.report.self_intersections
    assert r.volume > 0
