"""The paper's Tables 1 and 2 (Owada, Shinagawa, Nielsen 2003), as published.

Each row is ``(id, upper contours, lower contours, singular points, candidates, correct id)``;
the paper writes the contours as "upper-lower".
"""

from __future__ import annotations

__all__ = ["PELVIS", "BRONCHUS", "TABLES"]

PELVIS: tuple[tuple[int, int, int, int, int, int], ...] = (
    (0, 0, 3, 3, 1, 0), (1, 3, 6, 3, 2100, 35), (2, 6, 3, 3, 2100, 63), (3, 3, 3, 0, 6, 0),
    (4, 3, 3, 0, 6, 0), (5, 3, 4, 1, 60, 2), (6, 4, 3, 1, 60, 1), (7, 3, 3, 0, 6, 0),
    (8, 3, 5, 2, 390, 5), (9, 5, 5, 0, 120, 0), (10, 5, 4, 1, 360, 0), (11, 4, 6, 2, 3360, 36),
    (12, 6, 4, 2, 3360, 14), (13, 4, 4, 0, 24, 0), (14, 4, 2, 2, 50, 0), (15, 2, 2, 0, 2, 0),
    (16, 2, 0, 2, 1, 0),
)

BRONCHUS: tuple[tuple[int, int, int, int, int, int], ...] = (
    (0, 0, 3, 3, 1, 0), (1, 3, 4, 1, 60, 11), (2, 4, 5, 1, 360, 3), (3, 5, 5, 2, 5400, 8),
    (4, 5, 7, 4, 378000, 7), (5, 7, 8, 1, 181440, 2), (6, 8, 7, 1, 181440, 0),
    (7, 7, 7, 0, 5040, 0), (8, 7, 6, 3, 670320, 0), (9, 6, 6, 2, 52920, 1), (10, 6, 6, 0, 720, 0),
    (11, 6, 6, 0, 720, 0), (12, 6, 5, 1, 2520, 0), (13, 5, 5, 0, 120, 0), (14, 5, 5, 0, 120, 0),
    (15, 5, 3, 2, 390, 0), (16, 3, 2, 1, 12, 0), (17, 2, 2, 0, 2, 0), (18, 2, 2, 0, 2, 0),
    (19, 2, 2, 0, 2, 0), (20, 2, 2, 0, 2, 0), (21, 2, 0, 2, 1, 0),
)

TABLES = {"Table 1 (pelvis)": PELVIS, "Table 2 (bronchus)": BRONCHUS}
