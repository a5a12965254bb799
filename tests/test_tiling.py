"""The optimal band tiling (issue 5 groundwork)."""


import numpy as np
import pytest

from toposlice.mesh import tile


def circle(r, n, phase=0.0, c=(0.0, 0.0)):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False) + phase
    return np.c_[c[0] + r * np.cos(t), c[1] + r * np.sin(t)]


def tri_area(v, f):
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def brute_min_area(p, zp, q, zq):
    """Every monotone path of every start, by dynamic programming (independent of the core)."""
    m, n = len(p), len(q)
    P = np.c_[p, np.full(m, zp)]
    Q = np.c_[q, np.full(n, zq)]

    def area(a, b, c):
        return 0.5 * np.linalg.norm(np.cross(b - a, c - a))

    best = np.inf
    for j in range(n):
        d = np.full((m + 1, n + 1), np.inf)
        d[0, 0] = 0
        for i in range(m + 1):
            for k in range(n + 1):
                if i > 0:
                    d[i, k] = min(d[i, k], d[i - 1, k] + area(P[(i - 1) % m], P[i % m], Q[(j + k) % n]))
                if k > 0:
                    d[i, k] = min(d[i, k], d[i, k - 1] + area(P[i % m], Q[(j + k - 1) % n], Q[(j + k) % n]))
        best = min(best, d[m, n])
    return best


@pytest.mark.parametrize("m,n,seed", [(5, 7, 1), (8, 3, 2), (6, 6, 3), (11, 4, 4), (3, 9, 5)])
def test_band_is_optimal_and_well_formed(m, n, seed):
    rng = np.random.default_rng(seed)
    p = circle(5, m) * (0.8 + 0.4 * rng.random((m, 1)))
    q = circle(4, n, phase=rng.random()) * (0.8 + 0.4 * rng.random((n, 1))) + [1.0, 0.5]
    band = tile(p, 0.0, q, 2.0)
    assert band.faces.shape == (m + n, 3)
    assert band.area == pytest.approx(tri_area(band.vertices, band.faces).sum())
    assert band.area == pytest.approx(brute_min_area(p, 0.0, q, 2.0), rel=1e-12)
    # every contour edge once, every span shared by two triangles in opposite directions
    edges = {}
    for f in band.faces:
        for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
            edges[(a, b)] = edges.get((a, b), 0) + 1
    assert all(v == 1 for v in edges.values())
    for a, b in edges:
        if (a < m) != (b < m):  # a span
            assert (b, a) in edges
    lower_edges = sum(1 for a, b in edges if a < m and b < m)
    upper_edges = sum(1 for a, b in edges if a >= m and b >= m)
    assert (lower_edges, upper_edges) == (m, n)


def test_band_faces_outward():
    band = tile(circle(5, 40), 0.0, circle(5, 30, 0.1), 1.0)
    v, f = band.vertices, band.faces
    nrm = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    centre = v[f].mean(axis=1)
    assert np.all((nrm[:, :2] * centre[:, :2]).sum(axis=1) > 0)
    # the band of a cylinder approximates its lateral area
    assert band.area == pytest.approx(2 * np.pi * 5 * 1.0, rel=0.02)
