"""Closed-loop replanning (beyond the seed, `doc-swarm run --replan`): when to replan, and the
remaining-horizon problem built from the swarm's estimated density. Pure functions, no ROS.

The seed plans once, open loop, from ℘0. With robots lost or the swarm drifting off its plan, the
rest of the plan no longer starts where the swarm is. A replan solves the same DOC problem (7.3) /
(8.15) over the remaining horizon [t, T] from the estimate ℘̂(t) (the monitor's KDE (5.10) of the
surviving robots, on the plan grid) with the surviving N, through the planner's own problem
builder (:func:`doc_planner.planning.build_problem` with the frame times cut at t and ℘0 = ℘̂(t));
the published plan keeps the old frames before t and continues with the new ones (a new
plan_version).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .costs import KLTerm, kl_divergence

# Default trigger threshold on KL(℘̂‖℘*(t)) in bits; chosen (README "Faults"): 2.8 x the largest value
# a fault-free run showed at any tick (0.73 bits; quickstart and two generated scenarios, N = 10 and
# 24), so only a swarm that has left its plan replans.
DEFAULT_KL_THRESHOLD_BITS = 2.0
# A new first interval shorter than this fraction of the plan's interval is merged into the next
# one (a replan at t just before a frame time would otherwise leave a sliver interval).
MIN_FIRST_INTERVAL = 0.5


@dataclass(frozen=True)
class ReplanRule:
    """When a replan is due (:func:`replan_reason`).

    kl_threshold : bits; replan when KL(℘̂‖℘*(t)) exceeds it.
    min_gap      : sim s that must pass after a replan before the next one (None: one plan interval).
    """

    kl_threshold: float = DEFAULT_KL_THRESHOLD_BITS
    min_gap: float | None = None


def plan_kl(p_hat: np.ndarray, plan_frame: np.ndarray, cell_area: float) -> float:
    """KL(℘̂‖℘*(t)) in bits (7.2) with the planner's floor (:class:`~doc_planner.costs.KLTerm`);
    ``plan_frame`` is renormalised on the grid first (interpolated frames drift from mass 1)."""
    target = np.asarray(plan_frame, float)
    target = target / (target.sum() * cell_area)
    term = KLTerm(target, cell_area)
    return float(kl_divergence(np.asarray(p_hat, float), term.g, cell_area, term.floor))


def replan_reason(t: float, kl_bits: float, alive: int, planned_for: int, times: np.ndarray,
                  last_replan: float | None, rule: ReplanRule = ReplanRule()) -> str | None:
    """'robots_lost' (fewer robots alive than the current plan was made for), 'kl' (KL(℘̂‖℘*(t))
    above the threshold) or None. Never within ``rule.min_gap`` of the last replan, and never once
    less than one plan interval of the horizon [t_0, t_K] (``times``) remains: there is nothing
    left to plan."""
    times = np.asarray(times, float)
    dt = float(np.min(np.diff(times)))
    if times[-1] - t < dt:
        return None
    gap = dt if rule.min_gap is None else rule.min_gap
    if last_replan is not None and t - last_replan < gap:
        return None
    if alive < planned_for:
        return 'robots_lost'
    if kl_bits > rule.kl_threshold:
        return 'kl'
    return None


def remaining_times(times: np.ndarray, t: float) -> np.ndarray:
    """Frame times of the remaining horizon: t, then the plan's frame times after it; the first
    later frame is dropped when it is closer to t than MIN_FIRST_INTERVAL of an interval."""
    times = np.asarray(times, float)
    dt = float(np.min(np.diff(times)))
    later = times[times > t + MIN_FIRST_INTERVAL * dt]
    if later.size == 0:
        raise ValueError(f'nothing left to plan after t = {t:g} (horizon ends at {times[-1]:g})')
    return np.concatenate([[t], later])


def remaining_problem(scenario, scaled, t: float, p_hat: np.ndarray, alive: int):
    """(scenario with agents.count = alive, the DOCProblem over :func:`remaining_times` from
    ℘0 = ``p_hat``) in scenario units (t in the scenario's time unit, ``p_hat`` (ny, nx) in 1/L²,
    renormalised on the free cells). Built by :func:`doc_planner.planning.build_problem`, the one
    place problems are built: the remaining problem is the scenario's own with a later start."""
    from .planning import build_problem
    if alive < 1:
        raise ValueError('no robot left to plan for')
    grid = scaled.grid
    p0 = np.where(grid.obstacle_mask(), 0.0, np.maximum(np.asarray(p_hat, float), 0.0))
    mass = float(grid.integrate(p0))
    if not mass > 0:
        raise ValueError('the estimate has no mass on the free cells')
    survivors = dataclasses.replace(scenario, agents=dataclasses.replace(scenario.agents, count=int(alive)))
    cut = dataclasses.replace(scaled, times=remaining_times(scaled.times, t), initial_density=p0 / mass)
    return survivors, build_problem(survivors, cut)


def splice(old: dict, t_si: float, result, L: float, T: float) -> dict:
    """Plan arrays (SI, plan.npz keys) of the replanned plan: the old plan's frames before t and
    its control up to t (the interval [t_k, t) keeps the old control), then ``result`` (scenario
    units, its first frame at t)."""
    keep = np.asarray(old['t'], float) < t_si - 1e-9 * max(1.0, abs(t_si))
    k = int(keep.sum())
    if k == 0:
        raise ValueError('a replan starts after the plan does')
    return {
        't': np.concatenate([old['t'][:k], result.times * T]),
        'x': old['x'], 'y': old['y'],
        'density': np.concatenate([old['density'][:k], result.density / L ** 2]),
        'velocity': np.concatenate([old['velocity'][:k], result.velocity * (L / T)]),
        'obstacle_mask': old['obstacle_mask'],
    }


def replan(scenario, old: dict, t_si: float, p_hat_si: np.ndarray, alive: int, method: str,
           callback=None) -> tuple:
    """Solve the remaining-horizon problem from the estimate ℘̂(t) (SI, on the plan grid) and splice
    it onto ``old`` (SI plan arrays). Returns (arrays, summary): J and its terms are those of the
    remaining horizon."""
    from .planning import scale_scenario, solve_problem
    scaled = scale_scenario(scenario)
    L, T = scaled.L, scaled.T
    survivors, problem = remaining_problem(scenario, scaled, t_si / T, np.asarray(p_hat_si) * L ** 2, alive)
    result = solve_problem(survivors, problem, method, callback)
    summary = {'scenario': scenario.name, 'method': method, 'replanned_at_s': float(t_si),
               'planned_agents': int(alive), 'J_remaining': float(result.J),
               'cost_terms_remaining': {k: float(v) for k, v in result.terms.items()},
               'iterations': int(result.nit), 'success': bool(result.success), 'message': result.message}
    return splice(old, t_si, result, L, T), summary
