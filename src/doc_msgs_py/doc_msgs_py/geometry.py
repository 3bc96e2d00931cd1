"""Plane geometry the scenario's validity needs (pure numpy): which points a polygon contains.

The planner's and agents' obstacle distances (doc_planner.obstacles) use the same rule, so a
scenario accepted here and the obstacle mask the planner builds agree on what is inside.
"""
from __future__ import annotations

import numpy as np


def inside_polygon(points, vertices) -> np.ndarray:
    """(N,) even–odd rule: a ray from each point toward +x crosses the boundary an odd number of
    times iff the point is inside."""
    vertices = np.asarray(vertices, float)
    return inside_polygons(points, vertices, np.roll(vertices, -1, axis=0), np.array([0]))[:, 0]


def inside_polygons(points, a, b, edge_start) -> np.ndarray:
    """(N, P) even–odd rule for P polygons packed as edges ``a[e] → b[e]`` (E, 2), polygon p's edges
    from ``edge_start[p]`` to the next start: which polygons contain each point."""
    points = np.atleast_2d(np.asarray(points, float))
    px, py = points[:, 0:1], points[:, 1:2]                 # (N, 1) against (E,) edges
    straddles = (a[:, 1] > py) != (b[:, 1] > py)
    with np.errstate(divide='ignore', invalid='ignore'):
        x_cross = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    crossings = (straddles & (px < x_cross)).astype(np.int64)
    return np.add.reduceat(crossings, edge_start, axis=1) % 2 == 1
