"""Obstacle geometry: exact distance ρ(x) to the obstacle set (5.4) and the repulsive potential (5.3).

Pure numpy; used by the planner on grid cell centres and by agents at their own position.
Obstacles are the typed objects of :mod:`doc_msgs_py.scenario` (``PolygonObstacle``,
``CircleObstacle``); anything with the same attributes works.
"""
from __future__ import annotations

import numpy as np

from doc_msgs_py.geometry import inside_polygons


class ObstacleSet(tuple):
    """The scenario's obstacles (a tuple of them, iterated and tested for emptiness as one) with
    their geometry packed once: every polygon's edges in one array, every circle in another, so
    :func:`obstacle_distance` handles the whole set in a few vectorised operations instead of a
    dozen per obstacle — it is evaluated at every control substep (README "Scale")."""

    def __new__(cls, obstacles=()):
        if isinstance(obstacles, ObstacleSet):
            return obstacles
        self = super().__new__(cls, obstacles)
        polygons = [np.asarray(o.points, float) for o in self if not hasattr(o, 'radius')]
        is_circle = np.array([hasattr(o, 'radius') for o in self], bool)
        # column of each obstacle, in scenario order, in [circle distances | polygon distances]
        self.columns = np.where(is_circle, np.cumsum(is_circle) - 1, is_circle.sum() + np.cumsum(~is_circle) - 1)
        self.edge_start = np.cumsum([0] + [len(v) for v in polygons[:-1]]).astype(int)[:len(polygons)]
        self.a = np.concatenate(polygons) if polygons else np.zeros((0, 2))
        self.b = np.concatenate([np.roll(v, -1, axis=0) for v in polygons]) if polygons else np.zeros((0, 2))
        self.ab = self.b - self.a                                            # (E, 2) edges
        self.ab2 = np.einsum('mk,mk->m', self.ab, self.ab)
        self.edge_polygon = np.repeat(np.arange(len(polygons)), [len(v) for v in polygons])
        self.centers = np.array([o.center for o in self if hasattr(o, 'radius')], float).reshape(-1, 2)
        self.radii = np.array([o.radius for o in self if hasattr(o, 'radius')], float)
        # each obstacle's bounding box (scenario order): ρ ≥ the distance to it, the cheap test of ``within``
        corners = [(np.asarray(o.center, float) - o.radius, np.asarray(o.center, float) + o.radius)
                   if hasattr(o, 'radius') else (np.min(o.points, axis=0), np.max(o.points, axis=0)) for o in self]
        self.box_low = np.array([lo for lo, _ in corners], float).reshape(-1, 2)
        self.box_high = np.array([hi for _, hi in corners], float).reshape(-1, 2)
        return self


def _polygons_signed_distance(points: np.ndarray, obstacles: ObstacleSet):
    """Signed distance (negative inside) (N, P) and its gradient (N, P, 2) from ``points`` (N, 2) to
    each of the set's P polygons: the nearest point on the polygon's edges, the sign by the even–odd
    rule (:func:`doc_msgs_py.geometry.inside_polygons`)."""
    a, ab = obstacles.a, obstacles.ab
    ap = points[:, None, :] - a[None, :, :]                                  # (N, E, 2)
    t = np.clip(np.einsum('nmk,mk->nm', ap, ab) / obstacles.ab2, 0.0, 1.0)
    diff = points[:, None, :] - (a[None] + t[..., None] * ab[None])          # from the nearest point on each edge
    dist = np.sqrt(np.einsum('nmk,nmk->nm', diff, diff))
    start = obstacles.edge_start
    nearest = np.minimum.reduceat(dist, start, axis=1)                      # (N, P)
    # the first edge of each polygon at its minimum (argmin's tie rule)
    at_min = dist == nearest[:, obstacles.edge_polygon]
    edge_index = np.where(at_min, np.arange(dist.shape[1]), dist.shape[1])
    k = np.minimum.reduceat(edge_index, start, axis=1)                      # (N, P) edge indices
    rows = np.arange(points.shape[0])[:, None]
    direction = diff[rows, k] / np.maximum(nearest, 1e-300)[..., None]
    sign = np.where(inside_polygons(points, a, obstacles.b, start), -1.0, 1.0)
    # Inside, the nearest boundary point lies outward, opposite to diff: the gradient of the
    # signed distance always points away from the obstacle.
    return sign * nearest, sign[..., None] * direction


def _circles_signed_distance(points: np.ndarray, centers: np.ndarray, radii: np.ndarray):
    """(N, C) signed distances to C circles and (N, C, 2) unit vectors away from their centres."""
    diff = points[:, None, :] - centers[None]
    r = np.sqrt(np.einsum('nck,nck->nc', diff, diff))
    direction = diff / np.maximum(r, 1e-300)[..., None]
    direction[r == 0.0] = (1.0, 0.0)
    return r - radii, direction


def obstacle_distance(points, obstacles, within: float = np.inf):
    """Signed Euclidean distance ρ(x) to the nearest obstacle (5.4) and ∇ρ.

    ``points``: (N, 2); ``obstacles``: a sequence of obstacles or, packed once for repeated calls,
    an :class:`ObstacleSet`. Returns ``(rho, grad)`` with rho (N,) — positive outside every
    obstacle, negative inside one (minus the depth), ``+inf`` when there are no obstacles — and grad
    (N, 2), the unit vector pointing away from the nearest obstacle (zero without obstacles). Ties
    go to the obstacle listed first.

    ``within``: the caller needs ρ only where ρ ≤ ``within`` (the repulsion's reach ρ₀): points
    provably farther (from every obstacle's bounding box) get ρ = +inf and ∇ρ = 0
    without the exact computation — the agents' control evaluates ρ at every substep, mostly far
    from every obstacle.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    obstacles = ObstacleSet(obstacles)
    if not obstacles:
        return np.full(pts.shape[0], np.inf), np.zeros_like(pts)
    if within < np.inf:
        outside = np.maximum(obstacles.box_low[None] - pts[:, None, :], pts[:, None, :] - obstacles.box_high[None])
        gap = np.maximum(outside, 0.0)
        near = np.flatnonzero(np.einsum('nok,nok->no', gap, gap).min(axis=1) <= within * within)   # box distance²
        if near.size < pts.shape[0]:
            rho, grad = np.full(pts.shape[0], np.inf), np.zeros_like(pts)
            if near.size:
                rho[near], grad[near] = obstacle_distance(pts[near], obstacles)
            return rho, grad
    parts = []
    if len(obstacles.radii):
        parts.append(_circles_signed_distance(pts, obstacles.centers, obstacles.radii))
    if len(obstacles.edge_start):
        parts.append(_polygons_signed_distance(pts, obstacles))
    d = np.concatenate([p[0] for p in parts], axis=1)[:, obstacles.columns]      # scenario order
    g = np.concatenate([p[1] for p in parts], axis=1)[:, obstacles.columns]
    k = np.argmin(d, axis=1)                                                     # the first nearest
    rows = np.arange(pts.shape[0])
    return d[rows, k], g[rows, k]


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
