"""From a validated Scenario (SI) to a solved plan: problem set-up in scenario units, solve, back to SI.

The optimiser works in the scenario's own units (e.g. km and h) because the paper's cost weights
(w_d = 20, w_e = 1, ...) are stated in them; J and its terms are reported in those units. What
leaves this module (plan.npz, the /doc/plan message) is SI.
"""
from __future__ import annotations

import resource
import time
from dataclasses import dataclass

import numpy as np

from doc_msgs_py.scenario import GMMSpec, Scenario
from doc_msgs_py.units import scaled_gmm, scaled_obstacles

from .cost_registry import build_terms, check_method
from .costs import KLTerm, kl_divergence
from .currents import current_velocity
from .gmm import gmm_density
from .grid import Grid
from .plan_io import plan_diagnostics
from .problem import DOCProblem, PlanResult


@dataclass(frozen=True)
class ScaledScenario:
    """The pieces of a scenario expressed in its own units (length L, time T)."""

    grid: Grid
    times: np.ndarray
    initial_density: np.ndarray
    goal_density: np.ndarray | None
    L: float
    T: float


def density_on_grid(grid: Grid, spec: GMMSpec) -> np.ndarray:
    """A GMM on the cell centres, zero in obstacle cells, renormalised to integrate to 1 on the grid."""
    p = gmm_density(grid.centres(), spec.weights, spec.means, spec.covs).reshape(grid.shape)
    p[grid.obstacle_mask()] = 0.0
    return p / grid.integrate(p)


def scale_scenario(scenario: Scenario) -> ScaledScenario:
    L, T = scenario.units.length, scenario.units.time
    x_min, x_max, y_min, y_max = (v / L for v in scenario.workspace)
    grid = Grid(x_min, x_max, y_min, y_max, scenario.nx, scenario.ny, scaled_obstacles(scenario))
    times = np.linspace(0.0, scenario.time.horizon / T, scenario.time.frames)
    p0 = density_on_grid(grid, scaled_gmm(scenario.initial, L))
    goal = None if scenario.goal is None else density_on_grid(grid, scaled_gmm(scenario.goal, L))
    return ScaledScenario(grid, times, p0, goal, L, T)


def build_problem(scenario: Scenario, scaled: ScaledScenario | None = None) -> DOCProblem:
    """The DOCProblem of a scenario (navigation (7.3) or coverage (8.15)) in scenario units."""
    s = scaled or scale_scenario(scenario)
    L, T, grid = s.L, s.T, s.grid
    terms, mixture_terms = build_terms(scenario, s)     # the cost-term registry (doc_planner.cost_registry)
    currents = None
    if scenario.currents:
        flow = current_velocity(grid.centres() * L, scenario.currents) * T / L
        currents = flow.T.reshape(2, grid.ny, grid.nx)
    sigma = scenario.agents.noise_sigma * np.sqrt(T) / L
    return DOCProblem(grid=grid, times=s.times, initial_density=s.initial_density, terms=terms,
                      max_speed=scenario.agents.speed * T / L, diffusion=0.5 * sigma ** 2, currents=currents,
                      mixture_terms=mixture_terms)


def default_starts(scenario: Scenario) -> tuple:
    """The multi-start candidates (:mod:`doc_planner.multistart`): ``planner.starts`` if the scenario
    sets it, else all of them for coverage and the zero start alone for navigation."""
    from .multistart import START_NAMES
    given = scenario.planner.starts
    if given:
        return tuple(given)
    return START_NAMES if scenario.objective.type == 'coverage' else ('zero',)


def probe_iterations(scenario: Scenario) -> int:
    """Iterations each start gets before the best continues (``planner.start_iterations``, default
    a fifth of max_iter, at least 10)."""
    given = scenario.planner.start_iterations
    return int(given) if given else max(10, scenario.planner.max_iter // 5)


def iteration_budget(scenario: Scenario) -> int:
    """Most iterations :func:`solve_problem` runs with the default starts: max_iter + (n − 1)·probe
    (e.g. for a progress bar's total)."""
    n, max_iter = len(default_starts(scenario)), scenario.planner.max_iter
    return max_iter if n == 1 else max_iter + (n - 1) * min(probe_iterations(scenario), max_iter)


def _solver(scenario: Scenario, problem: DOCProblem, method: str):
    """(solve(start, max_iter, callback) -> PlanResult, how to continue from a result) for the method;
    ``start`` is a :func:`multistart.start_targets` entry (None: the method's default start)."""
    from . import multistart
    check_method(scenario, method)      # ScenarioError if a weighted term does not support the method
    pl = scenario.planner
    if method == 'indirect':
        from .indirect import IndirectObjective, solve_indirect

        def solve(start, max_iter, callback, x0=None):
            if start is not None:
                x0 = multistart.indirect_start(IndirectObjective(problem, pl.basis),
                                               multistart.start_paths(problem, start))
            return solve_indirect(problem, basis_size=pl.basis, max_iter=max_iter, tol=pl.tol,
                                  callback=callback, x0=x0)
        return solve, lambda result: dict(x0=result.x)
    if method == 'direct':
        from .direct import solve_direct

        def solve(start, max_iter, callback, guess=None):
            if start is not None:
                guess = multistart.direct_guess(problem, start, pl.components)
            return solve_direct(problem, components=pl.components, max_iter=max_iter, tol=pl.tol,
                                callback=callback, guess=guess)
        return solve, lambda result: dict(guess=np.asarray(result.x).reshape(problem.n_intervals, -1))
    raise ValueError(f"method must be 'indirect' or 'direct', got {method!r}")


def solve_problem(scenario: Scenario, problem: DOCProblem, method: str, callback=None,
                  starts=None, probe: int | None = None) -> PlanResult:
    """Solve from each start (default :func:`default_starts`) for ``probe`` iterations, continue the
    lowest J to the full ``planner.max_iter`` and return it; ``result.extra`` records ``start`` (the
    winner), ``starts`` ({name: J after its probe}) and ``starts_initial`` ({name: J before}).

    A race rather than full runs from every start: costs (max_iter + (n − 1)·probe) iterations.
    ``callback(iteration, J)`` counts iterations over all starts.
    """
    from .multistart import start_targets
    names = tuple(starts) if starts is not None else default_starts(scenario)
    solve, resume = _solver(scenario, problem, method)
    max_iter = scenario.planner.max_iter
    done = [0]

    def counted(offset):
        def report(iteration, J):
            done[0] = offset + iteration
            if callback is not None:
                callback(done[0], J)
        return report

    if len(names) == 1:
        targets = start_targets(problem, names)
        result = solve(targets[names[0]], max_iter, counted(0))
        result.extra.update(start=names[0], starts={names[0]: float(result.J)},
                            starts_initial={names[0]: float(result.extra.get('J_initial', np.nan))})
        return result
    probe = probe_iterations(scenario) if probe is None else int(probe)
    targets = start_targets(problem, names)
    runs = {}
    for name in names:
        runs[name] = solve(targets[name], min(probe, max_iter), counted(done[0]))
    winner = min(runs, key=lambda n: runs[n].J)
    best = runs[winner]
    left = max_iter - best.nit
    if left > 0 and not best.success:
        more = solve(None, left, counted(done[0]), **resume(best))
        if more.J <= best.J:
            more.nit += best.nit
            more.extra['J_initial'] = best.extra.get('J_initial', np.nan)
            best = more
    best.extra.update(start=winner, starts={n: float(r.J) for n, r in runs.items()},
                      starts_initial={n: float(r.extra.get('J_initial', np.nan)) for n, r in runs.items()},
                      start_iterations=probe)
    return best


def peak_memory_mb() -> float:
    """Peak resident set size of this process so far (Linux ru_maxrss is in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def solve_scenario(scenario: Scenario, method: str | None = None, callback=None):
    """Solve and return (plan arrays in SI for plan.npz, summary dict for plan.json)."""
    method = method or scenario.planner.method
    scaled = scale_scenario(scenario)
    problem = build_problem(scenario, scaled)
    started = time.perf_counter()
    result = solve_problem(scenario, problem, method, callback)
    wall = time.perf_counter() - started
    L, T, grid = scaled.L, scaled.T, scaled.grid
    arrays = {
        't': result.times * T,
        'x': grid.x * L,
        'y': grid.y * L,
        'density': result.density / L ** 2,
        'velocity': result.velocity * (L / T),
        'obstacle_mask': grid.obstacle_mask(),
    }
    summary = {
        'scenario': scenario.name, 'method': method, 'J': float(result.J),
        'cost_terms': {k: float(v) for k, v in result.terms.items()},
        'lagrangian': [float(v) for v in result.lagrangian],
        'iterations': int(result.nit), 'grad_norm': float(result.grad_norm), 'success': bool(result.success),
        'message': result.message, 'runtime_s': wall, 'peak_memory_mb': peak_memory_mb(),
        'units': {'length': scenario.units.length_name, 'time': scenario.units.time_name},
        'J_initial': float(result.extra.get('J_initial', float('nan'))),
        'start': result.extra['start'], 'starts': result.extra['starts'],
        'starts_initial': result.extra['starts_initial'],
    }
    summary.update(plan_diagnostics(problem, result, scenario.planner.max_iter))   # feasible, fv_mismatch, ...
    if scaled.goal_density is not None:
        goal = KLTerm(scaled.goal_density, grid.cell_area)   # its floor is the planner's
        kl = lambda p: float(kl_divergence(p, goal.g, grid.cell_area, goal.floor))  # noqa: E731
        summary['kl_goal_initial'] = kl(result.density[0])
        summary['kl_goal_final'] = kl(result.density[-1])
    return arrays, summary
