"""Numerical optimality check in the spirit of Fig. 7.4: perturbing the optimum never lowers J.

A test helper (tests/unit/test_indirect.py checks the indirect solutions with it); no package code uses it.

The seed (4.23 and 7.2.1) calls a solution optimal "if any perturbations only increase the value
of J". :func:`check_optimality` samples random unit directions d in the optimiser's variable
space and evaluates J(x* ± step·d) (clipped into the bounds, if any). It is method-agnostic: it
only needs a function x -> J (or x -> (J, grad)) and the bounds of x.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import Bounds


def _objective_value_and_grad(objective_of_x, x):
    out = objective_of_x(x)
    if isinstance(out, tuple):
        return float(out[0]), np.asarray(out[1], float)
    return float(out), None


def projected_gradient(x: np.ndarray, grad: np.ndarray, bounds=None) -> np.ndarray:
    """x − clip(x − ∇J, lb, ub): zero at a KKT point of a box-constrained problem (L-BFGS-B's pg).

    ``bounds``: None, a ``scipy.optimize.Bounds``, or a sequence of (lo, hi) pairs with None for
    unbounded (the two forms ``scipy.optimize.minimize`` accepts).
    """
    lower, upper = _bounds_arrays(bounds, x.size)
    return x - np.clip(x - grad, lower, upper)


def _bounds_arrays(bounds, n):
    if bounds is None:
        return np.full(n, -np.inf), np.full(n, np.inf)
    if isinstance(bounds, Bounds):
        return np.broadcast_to(np.asarray(bounds.lb, float), (n,)), np.broadcast_to(np.asarray(bounds.ub, float), (n,))
    pairs = np.array([(-np.inf if lo is None else lo, np.inf if hi is None else hi) for lo, hi in bounds], float)
    return pairs[:, 0], pairs[:, 1]


def check_optimality(problem, result, objective_of_x, n_directions: int = 20, step: float = 1e-2,
                     rng=None, bounds=None, rel_tol: float = 1e-6, profile_points: int = 11) -> dict:
    """Perturb ``result.x`` along ``n_directions`` random unit directions by ±``step`` (2-norm in x).

    ``objective_of_x(x)`` returns J or (J, grad); ``bounds`` as in :func:`projected_gradient`. ``problem``
    is accepted for interface symmetry (the check is method-agnostic and does not need it).
    A perturbation "lowers J" if ΔJ < −tolerance, tolerance = ``rel_tol``·max(|J*|, 1). Choose
    ``step`` large enough that the curvature term dominates the residual first-order term of a
    solver stopped at a finite gradient tolerance; that term's bound |pg|₂·step is reported as
    first_order_bound so a failure can be told apart from an unconverged solve.

    Returns dict: J_star, projected_grad_norm (∞-norm; NaN if the objective gives no gradient),
    first_order_bound, min_delta_J, max_delta_J, tolerance, passed (min_delta_J ≥ −tolerance),
    delta_J (2·n,) for +d then −d per direction, directional_slopes (n,) central differences
    (J₊−J₋)/(2·step), and a Fig 7.4-style line profile along the first direction: profile_steps,
    profile_delta_J.
    """
    rng = np.random.default_rng(rng)
    x_star = np.asarray(result.x, float).ravel()
    lower, upper = _bounds_arrays(bounds, x_star.size)
    J_star, grad = _objective_value_and_grad(objective_of_x, x_star)
    if grad is not None:
        pg = projected_gradient(x_star, grad, Bounds(lower, upper))
        pg_inf, pg_two = float(np.abs(pg).max()), float(np.linalg.norm(pg))
    else:
        pg_inf = pg_two = float('nan')

    def J_at(x):
        return _objective_value_and_grad(objective_of_x, np.clip(x, lower, upper))[0]

    directions = rng.standard_normal((n_directions, x_star.size))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    plus = np.array([J_at(x_star + step * d) for d in directions]) - J_star
    minus = np.array([J_at(x_star - step * d) for d in directions]) - J_star
    delta = np.column_stack([plus, minus]).ravel()
    tolerance = rel_tol * max(abs(J_star), 1.0)
    profile_steps = np.linspace(-step, step, profile_points) if profile_points and n_directions else np.empty(0)
    profile = np.array([J_at(x_star + c * directions[0]) - J_star for c in profile_steps])
    lowest = float(delta.min()) if delta.size else float('nan')
    return dict(
        J_star=J_star, projected_grad_norm=pg_inf, first_order_bound=pg_two * step,
        min_delta_J=lowest, max_delta_J=float(delta.max()) if delta.size else float('nan'),
        tolerance=float(tolerance), passed=bool(delta.size == 0 or lowest >= -tolerance), delta_J=delta,
        directional_slopes=(plus - minus) / (2.0 * step), profile_steps=profile_steps, profile_delta_J=profile)
