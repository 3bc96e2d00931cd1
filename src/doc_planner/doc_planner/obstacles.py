"""Obstacle geometry: exact distance ρ(x) to the obstacle set (5.4) and the repulsive potential (5.3).

Pure numpy; used by the planner on grid cell centres and by agents at their own position.
Obstacles are the typed objects of :mod:`doc_msgs_py.scenario` (``PolygonObstacle``,
``CircleObstacle``); anything with the same attributes works.
"""
from __future__ import annotations

import numpy as np

from doc_msgs_py.geometry import inside_polygon


def _polygon_signed_distance(points: np.ndarray, vertices: np.ndarray):
    """Signed distance (negative inside) and its gradient from ``points`` (N, 2) to one polygon."""
    a = vertices
    b = np.roll(vertices, -1, axis=0)
    ab = b - a                                            # (M, 2) edges
    ap = points[:, None, :] - a[None, :, :]               # (N, M, 2)
    t = np.clip(np.einsum('nmk,mk->nm', ap, ab) / np.einsum('mk,mk->m', ab, ab), 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]           # nearest point on each edge
    diff = points[:, None, :] - nearest
    dist = np.linalg.norm(diff, axis=2)
    k = np.argmin(dist, axis=1)
    rows = np.arange(points.shape[0])
    d = dist[rows, k]
    direction = diff[rows, k] / np.maximum(d, 1e-300)[:, None]
    inside = inside_polygon(points, vertices)
    sign = np.where(inside, -1.0, 1.0)
    # Inside, the nearest boundary point lies outward, opposite to diff: the gradient of the
    # signed distance always points away from the obstacle.
    return sign * d, sign[:, None] * direction


def _circle_signed_distance(points: np.ndarray, center: np.ndarray, radius: float):
    diff = points - center[None, :]
    r = np.linalg.norm(diff, axis=1)
    direction = diff / np.maximum(r, 1e-300)[:, None]
    direction[r == 0.0] = (1.0, 0.0)
    return r - radius, direction


def obstacle_distance(points, obstacles):
    """Signed Euclidean distance ρ(x) to the nearest obstacle (5.4) and ∇ρ.

    ``points``: (N, 2). Returns ``(rho, grad)`` with rho (N,) — positive outside every obstacle,
    negative inside one (minus the depth), ``+inf`` when there are no obstacles — and grad (N, 2),
    the unit vector pointing away from the nearest obstacle (zero without obstacles).
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    rho = np.full(pts.shape[0], np.inf)
    grad = np.zeros_like(pts)
    for obstacle in obstacles:
        if hasattr(obstacle, 'radius'):
            d, g = _circle_signed_distance(pts, np.asarray(obstacle.center, float), float(obstacle.radius))
        else:
            d, g = _polygon_signed_distance(pts, np.asarray(obstacle.points, float))
        closer = d < rho
        rho[closer] = d[closer]
        grad[closer] = g[closer]
    return rho, grad


def inside_obstacles(points, obstacles) -> np.ndarray:
    """Boolean (N,): True where a point lies inside (or on) any obstacle."""
    rho, _ = obstacle_distance(points, obstacles)
    return rho <= 0.0


def repulsive_potential(rho, eta: float, rho0: float) -> np.ndarray:
    """U_rep (5.3): ½η(1/ρ − 1/ρ₀)² for ρ ≤ ρ₀, 0 beyond.

    ρ ≤ 0 (on or inside an obstacle) is clamped to ``rho_floor = 1e-3·ρ₀`` so the value stays
    finite; the cost of being inside is then the (large) potential at the floor.
    """
    r = np.maximum(np.asarray(rho, dtype=float), 1e-3 * rho0)
    return np.where(r <= rho0, 0.5 * eta * (1.0 / r - 1.0 / rho0) ** 2, 0.0)


def repulsive_potential_slope(rho, eta: float, rho0: float) -> np.ndarray:
    """dU_rep/dρ of (5.3): −η(1/ρ − 1/ρ₀)/ρ² for ρ ≤ ρ₀, 0 beyond (same floor as the potential)."""
    r = np.maximum(np.asarray(rho, dtype=float), 1e-3 * rho0)
    return np.where(r <= rho0, -eta * (1.0 / r - 1.0 / rho0) / r ** 2, 0.0)
