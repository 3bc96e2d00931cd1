"""The stochastic-gradient baseline's goal density for coverage (seed 8.3, Fig. 8.14).

"The goal states are sampled from a time-invariant goal sensor PDF that minimizes the cost
function (8.15) over only the instant in time t = T_f and without the dynamic constraints."
So: minimise the planner's own Lagrangian L(℘, u = 0) at the last frame (the same cost terms as the
DOC plan — coverage, obstacles; the energy term vanishes with u = 0) over densities ℘ ≥ 0 with
∫℘ = 1 that are zero in obstacle cells. ℘ = softmax(θ)/cell_area over the free cells makes the
constraints hold by construction; L-BFGS-B (scipy.optimize) minimises over θ with the analytic
gradient dL/dθ_j = s_j (g_j − Σ_i s_i g_i)/A, s = softmax(θ), g = dL/d℘ of the cost terms.

It runs to convergence (scipy's own criteria: projected gradient ≤ ``tol`` or relative decrease of
L ≤ 2.2e-9): the iteration cap :data:`MAX_ITER` is far above what the seed's examples need, and the
result carries scipy's ``success``/``message``/``nit`` to goal_density.json and .npz. 30 stored
correction pairs instead of scipy's 10: the softmax makes low-mass cells weakly curved, and with 10
the closed-form test problem stopped 3e-4 (relative) from the Gibbs density, with 30 at 7e-5.
"""
from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import minimize
from scipy.special import softmax

from .problem import DOCProblem, lagrangian

GOAL_DENSITY_ARRAYS = ('x', 'y', 'density')
MAX_ITER = 5000   # a cap, not a budget: see the module docstring


@dataclass(frozen=True)
class StaticGoal:
    """Result of :func:`static_goal_density`, in the problem's units: ``density`` (ny, nx),
    L at the frame (``value``) and at the start (``initial_value``), like scipy's OptimizeResult."""
    density: np.ndarray
    value: float
    initial_value: float
    frame: int
    nit: int
    success: bool
    message: str
    runtime_s: float

    @property
    def iterations(self) -> int:
        return self.nit


def static_goal_density(problem: DOCProblem, frame: int = -1, max_iter: int = MAX_ITER,
                        tol: float = 1e-9) -> StaticGoal:
    """Density minimising L(℘, 0) of ``problem.terms`` at ``frame`` (default the last, t = T_f).

    Starts from the uniform density on the free cells.
    """
    grid = problem.grid
    k = int(frame) % problem.times.size
    free = ~grid.obstacle_mask()
    area = grid.cell_area
    u0 = np.zeros((2,) + grid.shape)

    def density(weights):
        p = np.zeros(grid.shape)
        p[free] = weights / area
        return p

    def fun(theta):
        s = softmax(theta)
        value, _, d_p, _ = lagrangian(problem.terms, k, density(s), u0)
        g = d_p[free]
        return value, s * (g - s @ g) / area

    theta0 = np.zeros(int(free.sum()))
    initial = fun(theta0)[0]
    started = time.perf_counter()
    res = minimize(fun, theta0, jac=True, method='L-BFGS-B', options={'maxiter': max_iter, 'gtol': tol, 'maxcor': 30})
    return StaticGoal(density(softmax(res.x)), float(res.fun), float(initial), k, int(res.nit), bool(res.success),
                      str(res.message), time.perf_counter() - started)


def scenario_static_goal(scenario, max_iter: int = MAX_ITER) -> tuple:
    """(arrays in SI for :func:`save_goal_density`, summary) of a coverage scenario."""
    from .planning import build_problem, scale_scenario
    scaled = scale_scenario(scenario)
    result = static_goal_density(build_problem(scenario, scaled), max_iter=max_iter)
    L = scaled.L
    arrays = {'x': scaled.grid.x * L, 'y': scaled.grid.y * L, 'density': result.density / L ** 2}
    summary = {'L_final_frame': result.value, 'L_uniform': result.initial_value, 'iterations': result.nit,
               'success': result.success, 'message': result.message, 'runtime_s': result.runtime_s}
    return arrays, summary


def write_static_goal(scenario, out_dir) -> tuple:
    """Compute the static goal of a coverage scenario and write OUT/goal_density.npz (+ .json summary);
    returns (npz path, summary). Used by `doc-swarm plan --static-goal` and by the launcher."""
    arrays, summary = scenario_static_goal(scenario)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'goal_density.json').write_text(json.dumps(summary, indent=2) + '\n')
    return save_goal_density(out / 'goal_density.npz', arrays, summary), summary


def describe(summary: dict) -> str:
    state = 'converged' if summary['success'] else f'NOT converged ({summary["message"]})'
    return (f'static goal density (8.3): L(T_f) {summary["L_uniform"]:.4g} (uniform) -> '
            f'{summary["L_final_frame"]:.4g}, {summary["iterations"]} iterations, {state}, '
            f'{summary["runtime_s"]:.1f} s')


GOAL_DENSITY_STATUS = ('success', 'iterations', 'message')


def save_goal_density(path, arrays: dict, summary: dict | None = None) -> Path:
    """Write the arrays ``GOAL_DENSITY_ARRAYS`` (SI) and, from a :func:`scenario_static_goal`
    ``summary``, the optimiser's status ``GOAL_DENSITY_STATUS`` (success, iterations, message)."""
    path = Path(path)
    status = {k: np.asarray(summary[k]) for k in GOAL_DENSITY_STATUS if k in (summary or {})}
    np.savez_compressed(path, **{k: np.asarray(arrays[k], float) for k in GOAL_DENSITY_ARRAYS}, **status)
    return path


def load_goal_density(path) -> tuple:
    """(x (nx,), y (ny,), density (ny, nx)) in SI from a goal-density file; clear error otherwise."""
    try:
        with np.load(Path(path)) as data:
            missing = [k for k in GOAL_DENSITY_ARRAYS if k not in data.files]
            if missing:
                raise ValueError(f'{path}: not a goal-density file, missing arrays {missing}')
            x, y, d = (np.asarray(data[k], float) for k in GOAL_DENSITY_ARRAYS)
    except OSError as exc:
        raise ValueError(f'{path}: cannot read goal density ({exc})') from exc
    if d.shape != (y.size, x.size) or not np.isfinite(d).all() or d.min() < 0 or not d.sum() > 0:
        raise ValueError(f'{path}: goal density must be finite, >= 0, not all 0, shaped (len(y), len(x))')
    return x, y, d
