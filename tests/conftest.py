import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

# SPEC §6: (upper, lower, singular points, candidates) of the paper's Tables 1 and 2.
TABLE_ROWS = [
    (0, 3, 3, 1), (3, 6, 3, 2100), (6, 3, 3, 2100), (3, 3, 0, 6), (3, 4, 1, 60), (4, 3, 1, 60),
    (3, 5, 2, 390), (5, 5, 0, 120), (5, 4, 1, 360), (4, 6, 2, 3360), (6, 4, 2, 3360),
    (4, 4, 0, 24), (4, 2, 2, 50), (2, 2, 0, 2), (2, 0, 2, 1), (4, 5, 1, 360), (5, 5, 2, 5400),
    (5, 7, 4, 378000), (7, 8, 1, 181440), (8, 7, 1, 181440), (7, 7, 0, 5040),
    (7, 6, 3, 670320), (6, 6, 2, 52920), (6, 6, 0, 720), (6, 5, 1, 2520), (5, 3, 2, 390),
    (3, 2, 1, 12),
]


@pytest.fixture(scope="session")
def table_rows():
    return TABLE_ROWS

import pathlib

SHARED = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data"


def shared_file(*parts) -> pathlib.Path:
    """A file of ../shared/data, or skip the test with a clear reason where it is absent."""
    p = SHARED.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"shared test data not found at {p} (it is beside the repository in CI)")
    return p


def square(x, y, s):
    return [[x, y], [x + s, y], [x + s, y + s], [x, y + s]]


def circle(cx, cy, r, n=12):
    """A regular n-gon of radius r around (cx, cy), counter-clockwise: (n, 2) float64."""
    import numpy as np

    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[cx + r * np.cos(t), cy + r * np.sin(t)]
