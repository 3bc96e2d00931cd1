"""Plane geometry the scenario's validity needs (pure numpy): which points a polygon contains.

The planner's and agents' obstacle distances (doc_planner.obstacles) use the same rule, so a
scenario accepted here and the obstacle mask the planner builds agree on what is inside.
"""
from __future__ import annotations

import numpy as np


def inside_polygon(points, vertices) -> np.ndarray:
    """(N,) even–odd rule: a ray from each point toward +x crosses the boundary an odd number of
    times iff the point is inside."""
    points, vertices = np.atleast_2d(np.asarray(points, float)), np.asarray(vertices, float)
    a, b = vertices, np.roll(vertices, -1, axis=0)
    px, py = points[:, 0:1], points[:, 1:2]                 # (N, 1) against (M,) edges
    straddles = (a[:, 1] > py) != (b[:, 1] > py)
    with np.errstate(divide='ignore', invalid='ignore'):
        x_cross = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return np.count_nonzero(straddles & (px < x_cross), axis=1) % 2 == 1
