"""Topology of interspaces: contour trees, transforms, candidates (SPEC §2–5)."""

from .candidates import (
    Candidate,
    SingularPoint,
    candidate_census,
    count_candidates,
    enumerate_candidates,
    minimum_singularities,
)
from .trees import as_parent_list

__all__ = [
    "Candidate",
    "SingularPoint",
    "as_parent_list",
    "candidate_census",
    "count_candidates",
    "enumerate_candidates",
    "minimum_singularities",
]
