"""The ``navfn`` baseline's navigation function: geodesic distance to each robot's goal (no ROS).

A user who wants robots to reach goal samples of g around obstacles would not use sgd's straight
pull ‖s − q‖ (8.3), which stalls wherever an obstacle lies on the straight line and U_rep balances
it. ``navfn`` replaces it by D(q), the shortest-path distance to the goal through free space
(:mod:`doc_planner.geodesic`), computed once per goal at set-up on a grid over W; the robot steers
down U = w_a·D(q) + w_b·U_rep (:func:`doc_agents.control.navigation_potential`) with the same (7.5).
D has no local minimum in free space but the goal, so no robot is trapped behind a wall.

The grid (:func:`navigation_grid`): the planning grid refined until cells are at most ρ₀/4 (U_rep's
reach over four) and at least twice as fine, ≤ 256 cells per axis. A cell is free when its centre
is outside every obstacle, so the mask is exact to half a cell diagonal (ρ₀/11): well inside the
band where U_rep keeps robots off the walls, and the metric error of the grid graph (≤ 2.75 %)
dominates. ∇D is the upwind difference (toward the lower neighbour along each axis), so on a ridge
where two ways round an obstacle are equally long it still picks one side; at a robot it is
interpolated bilinearly over the reachable corners of its cell. Within two cells of the goal the
pull is the straight one, as sgd's (D's gradient is poorly resolved at its source).
"""
from __future__ import annotations

import numpy as np

from doc_planner.geodesic import grid_graph, point_distance_fields
from doc_planner.obstacles import obstacle_distance

from .baselines import BaselinePlan, geodesic_goal_assignment, sampled_goals
from .behaviours import PolicyBehaviour
from .control import goal_potential, navigation_potential

MAX_CELLS_PER_AXIS = 256


def navigation_grid(bounds, plan_cells: tuple, rho0: float, min_refine: int = 2) -> tuple:
    """(nx, ny) of the navigation grid over ``bounds``: the planning grid ``plan_cells`` = (nx, ny)
    refined by an integer factor ≥ ``min_refine`` until cells are ≤ ρ₀/4, capped per axis."""
    nx, ny = plan_cells
    cell = max((bounds[1] - bounds[0]) / nx, (bounds[3] - bounds[2]) / ny)
    factor = max(int(min_refine), int(np.ceil(cell / (0.25 * rho0) - 1e-9)))
    return min(nx * factor, MAX_CELLS_PER_AXIS), min(ny * factor, MAX_CELLS_PER_AXIS)


class NavigationField:
    """Geodesic distance fields over W for goal points, with their upwind gradients.

    ``bounds`` (x_min, x_max, y_min, y_max), ``cells`` (nx, ny), ``obstacles`` as for
    :func:`doc_planner.obstacles.obstacle_distance`. Fields of the goals handed to
    :meth:`register` are computed on first use and cached; :meth:`stacked` gathers those of several
    robots into one array for the vectorised per-step evaluation (:meth:`sample`). Deterministic:
every process computes the same fields and costs from the same goals.
    """

    def __init__(self, bounds, cells: tuple, obstacles=()):
        nx, ny = int(cells[0]), int(cells[1])
        self.dx, self.dy = (bounds[1] - bounds[0]) / nx, (bounds[3] - bounds[2]) / ny
        self.x = bounds[0] + (np.arange(nx) + 0.5) * self.dx
        self.y = bounds[2] + (np.arange(ny) + 0.5) * self.dy
        xx, yy = np.meshgrid(self.x, self.y)
        if obstacles is not None and len(obstacles):
            rho, _ = obstacle_distance(np.column_stack([xx.ravel(), yy.ravel()]), obstacles)
            self.free = (rho > 0.0).reshape(ny, nx)
        else:
            self.free = np.ones((ny, nx), bool)
        self.graph = grid_graph(self.free, self.dx, self.dy)
        self.near = 2.0 * max(self.dx, self.dy)      # straight pull inside this distance of the goal
        self._goals: dict = {}
        self._fields: dict = {}
        self._stacks: dict = {}

    def distance_fields(self, points) -> np.ndarray:
        """D (K, ny, nx) from each of ``points`` (K, 2)."""
        return point_distance_fields(self.free, self.x, self.y, points, self.graph)

    def cost_matrix(self, starts, goals) -> np.ndarray:
        """(N, M) geodesic distance from each start to each goal (bilinear in each goal's D; inf where
        no free path exists)."""
        starts = np.atleast_2d(np.asarray(starts, float))
        goals = np.atleast_2d(np.asarray(goals, float))
        out = np.empty((starts.shape[0], goals.shape[0]))
        for lo in range(0, goals.shape[0], 64):          # 64 fields at a time bounds the memory
            fields = self.distance_fields(goals[lo:lo + 64])[:, None]
            rows = np.repeat(np.arange(fields.shape[0]), starts.shape[0])
            value = self._bilinear(fields, rows, np.tile(starts, (fields.shape[0], 1)))[:, 0]
            out[:, lo:lo + fields.shape[0]] = value.reshape(fields.shape[0], starts.shape[0]).T
        return out

    def register(self, key, goal) -> None:
        """Remember ``goal`` (2,) under ``key`` (the robot id); its field is computed when first used."""
        self._goals[key] = np.asarray(goal, float).reshape(2)

    def field(self, key) -> np.ndarray:
        """(3, ny, nx): D and its upwind gradient (∂x, ∂y) for the goal registered as ``key``
        (computed on the first call: an agent calls it at set-up, not in its first step)."""
        if key not in self._fields:
            d = self.distance_fields(self._goals[key][None])[0]
            gx, gy = upwind_gradient(d, self.dx, self.dy)
            self._fields[key] = np.stack([d, gx, gy])
        return self._fields[key]

    def stacked(self, keys) -> np.ndarray:
        """(len(keys), 3, ny, nx) fields of ``keys``, cached per key tuple (a host's robots)."""
        keys = tuple(int(k) for k in keys)
        if keys not in self._stacks:
            self._stacks[keys] = np.stack([self.field(k) for k in keys])
        return self._stacks[keys]

    def sample(self, stack: np.ndarray, points) -> tuple:
        """D (N,) and unit descent direction −∇D/‖∇D‖ (N, 2) of field i of ``stack`` at point i
        (NaN where no corner of the point's cell is reachable)."""
        pts = np.atleast_2d(np.asarray(points, float))
        v = self._bilinear(stack, np.arange(pts.shape[0]), pts)
        g = v[:, 1:]
        norm = np.linalg.norm(g, axis=1, keepdims=True)
        unit = np.divide(-g, norm, out=np.full_like(g, np.nan), where=norm > 0)
        return v[:, 0], unit

    def _bilinear(self, fields: np.ndarray, rows, points) -> np.ndarray:
        """(N, C) bilinear interpolation of ``fields[rows[i]]`` (C, ny, nx) at ``points[i]``, weighted
        over the corners where D (channel 0) is finite; NaN where none is."""
        ny, nx = fields.shape[-2:]
        fx = np.clip((points[:, 0] - self.x[0]) / self.dx, 0.0, nx - 1.0)
        fy = np.clip((points[:, 1] - self.y[0]) / self.dy, 0.0, ny - 1.0)
        ix, iy = np.minimum(fx.astype(int), nx - 2), np.minimum(fy.astype(int), ny - 2)
        tx, ty = fx - ix, fy - iy
        total = np.zeros((points.shape[0], fields.shape[1]))
        weight = np.zeros(points.shape[0])
        for oy, ox, w in ((0, 0, (1 - tx) * (1 - ty)), (0, 1, tx * (1 - ty)), (1, 0, (1 - tx) * ty), (1, 1, tx * ty)):
            corner = fields[rows, :, iy + oy, ix + ox]               # (N, C)
            ok = np.isfinite(corner[:, 0])
            w = np.where(ok, w, 0.0)
            total += w[:, None] * np.where(ok[:, None], corner, 0.0)
            weight += w
        with np.errstate(invalid='ignore', divide='ignore'):
            return np.where(weight[:, None] > 0, total / weight[:, None], np.nan)


def upwind_gradient(d: np.ndarray, dx: float, dy: float) -> tuple:
    """∂D/∂x, ∂D/∂y (ny, nx) by upwind differences: along each axis the slope toward the neighbour
    with the lower D (0 at a minimum along that axis, on blocked cells, or beside only blocked ones)."""
    return _upwind_axis(d, dx, 1), _upwind_axis(d, dy, 0)


def _upwind_axis(d: np.ndarray, h: float, axis: int) -> np.ndarray:
    pad = np.pad(d, [(1, 1) if i == axis else (0, 0) for i in range(2)], constant_values=np.inf)
    n = d.shape[axis]
    with np.errstate(invalid='ignore'):
        fall_lo = d - np.take(pad, np.arange(0, n), axis=axis)       # > 0: D falls toward −h
        fall_hi = d - np.take(pad, np.arange(2, n + 2), axis=axis)   # > 0: D falls toward +h
    fall_lo = np.where(np.isfinite(fall_lo), fall_lo, -np.inf)
    fall_hi = np.where(np.isfinite(fall_hi), fall_hi, -np.inf)
    slope = np.where(fall_hi > fall_lo, -fall_hi, fall_lo) / h
    return np.where((np.maximum(fall_lo, fall_hi) > 0) & np.isfinite(d), slope, 0.0)


def _targets(ctx, poses) -> BaselinePlan:
    """navfn's goal builder: goal samples of g, Hungarian assignment on the geodesic start–goal
    distances, each goal's field registered under its robot's row."""
    if ctx.navigation_cells is None:
        raise ValueError(f'policy {ctx.policy!r} needs navigation_cells (the grid of its distance fields)')
    goals = sampled_goals(ctx)
    nav = NavigationField(ctx.bounds, ctx.navigation_cells, ctx.obstacles)
    goals = goals[geodesic_goal_assignment(poses[:, :2], goals, nav)]
    for i, g in enumerate(goals):
        nav.register(i, g)
    return BaselinePlan(ctx.policy, poses, goals, True, nav)


def _steer(points, goals, navigation, obstacles, w_a, w_b, eta, rho0):
    """navfn's controller: descent of D (``navigation`` = (field, stacked fields of these robots));
    the straight pull when no field was handed over."""
    if navigation is None:
        return goal_potential(points, goals, obstacles, w_a, w_b, eta, rho0)
    return navigation_potential(points, goals, *navigation, obstacles, w_a, w_b, eta, rho0)


NAVFN = PolicyBehaviour(_targets, _steer, needs_navigation=True)
