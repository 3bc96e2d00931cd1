"""Multi-start for the DOC optimisers: initial controls that head for the obvious alternatives.

Beyond the paper. Both optimisers are local: on a coverage problem started with the sensors far
from the tracks, the zero control's gradient is nearly flat (P_s of ℘0 is tiny and so is its
derivative), and the optimiser can stop at a plan worse than simple alternatives it could have
reached. Each candidate start is a set of particle paths (K+1, n, 2) sampled from ℘0 — a plan
described by where its mass goes — turned into the method's variables by the method (for the
indirect method: :func:`indirect_start`, a least-squares fit of the control coefficients α).

* ``zero``: no particle paths; the method's own default (zero control for indirect).
* ``static_goal``: the mass of ℘0 heads straight for the static optimum of seed 8.3 (the density
  minimising L(℘, u = 0) at T_f, :mod:`doc_planner.static_goal`) — or, for navigation, for the
  goal density g — along a squared-distance optimal assignment of samples (straight lines at
  :data:`PATH_SPEED_FRACTION` of v_max, holding once arrived): :func:`transport_paths`.
* ``target_path``: ℘0 translated rigidly, its mean pursuing the targets' mean position
  E[x_T0 | W] + v_T (t − t0) E[e_θ] (:func:`target_mean_path`, :func:`pursuit_paths`).

Obstacles are ignored by the paths (the FV scheme's closed faces stop the mass; the optimiser
takes over from there): the starts only have to be better places to begin a local search.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from doc_msgs_py.scenario_schema import PLANNER_STARTS

PATH_SPEED_FRACTION = 0.9   # of v_max: |u| = 0.9 V needs |w| ≈ 1.2 under the saturation of (6.9)
SAMPLES = 256               # particles per start: the assignment is O(n³), 256 takes ~10 ms
# A start needs the static optimum's shape, not its last digit: 300 L-BFGS-B iterations leave L(T_f)
# within 0.3 % of the converged value on both seed 8.3 examples (measured: ch8_coverage_obstacles
# −0.6465 vs −0.6478 after 999 iterations, 30 s vs 352 s on the loaded machine).
STATIC_GOAL_ITERATIONS = 300


def sample_density(grid, density: np.ndarray, n: int = SAMPLES) -> np.ndarray:
    """n cell centres drawn by systematic resampling of the cell masses (deterministic), (n, 2)."""
    mass = np.maximum(np.asarray(density, float), 0.0).ravel()
    cdf = np.cumsum(mass) / mass.sum()
    idx = np.minimum(np.searchsorted(cdf, (np.arange(n) + 0.5) / n), mass.size - 1)
    return grid.centres()[idx]


def transport_paths(grid, times, source: np.ndarray, target: np.ndarray, speed: float,
                    n: int = SAMPLES) -> np.ndarray:
    """Particles of ``source`` moving straight to their partners in ``target`` at ``speed``, (K+1, n, 2).

    Partners by the optimal assignment for squared distance (a discrete W2 transport plan: the
    straight paths do not cross); a particle holds once it has arrived.
    """
    a, b = sample_density(grid, source, n), sample_density(grid, target, n)
    _, order = linear_sum_assignment(((a[:, None] - b[None]) ** 2).sum(-1))
    d = b[order] - a
    length = np.linalg.norm(d, axis=1)
    travelled = np.minimum(speed * (np.asarray(times, float) - times[0])[:, None], length[None])
    unit = d / np.maximum(length, 1e-300)[:, None]
    return a[None] + travelled[..., None] * unit[None]


def target_mean_path(coverage, times) -> np.ndarray:
    """Mean target position over time, (K+1, 2): E[x_T0 | W] + v_T (t − t0) E[e_θ] (seed 8.2 target
    model) from a :class:`doc_planner.coverage.TrackCoverage`'s own origin weights and heading nodes."""
    grid = coverage.grid
    xs = grid.x_min + (np.arange(coverage.fine_shape[1]) + 0.5) * coverage.hx
    ys = grid.y_min + (np.arange(coverage.fine_shape[0]) + 0.5) * coverage.hy
    w = coverage.origin_weights
    origin = np.array([(w.sum(0) * xs).sum(), (w.sum(1) * ys).sum()])
    heading = coverage.theta_weights @ np.column_stack([np.cos(coverage.theta), np.sin(coverage.theta)])
    return origin[None] + coverage.speed * (np.asarray(times, float) - coverage.t0)[:, None] * heading[None]


def pursuit_paths(grid, times, source: np.ndarray, path: np.ndarray, speed: float,
                  n: int = SAMPLES) -> np.ndarray:
    """Particles of ``source`` translated together, their mean moving toward ``path[k+1]`` by at most
    speed·dt per interval (pure pursuit), (K+1, n, 2)."""
    a = sample_density(grid, source, n)
    centre = [a.mean(0)]
    for k, dt in enumerate(np.diff(times)):          # K intervals, a handful of 2-vectors
        step = path[k + 1] - centre[-1]
        dist = np.linalg.norm(step)
        centre.append(centre[-1] + step * min(1.0, speed * dt / max(dist, 1e-300)))
    shift = np.array(centre) - centre[0]
    return a[None] + shift[:, None]


def inverse_saturation(v: np.ndarray, power: int) -> np.ndarray:
    """w with V·w/(1 + |w|^P)^(1/P) = v·V, i.e. w = v/(1 − |v|^P)^(1/P); v (…, 2) in units of V, |v| < 1."""
    r = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / (1.0 - r ** power) ** (1.0 / power)


def indirect_start(objective, paths: np.ndarray, ridge: float = 1e-3) -> np.ndarray:
    """Control coefficients x = α/V of :class:`doc_planner.indirect.IndirectObjective` whose field
    matches the particles' velocities: per interval, ridge least squares of Σ_m φ_m(x_i) α_m ≈ w_i at
    the particles' start, mid and end positions (φ at the cell containing the point)."""
    from .indirect import SATURATION_POWER
    prob = objective.problem
    dts = np.diff(prob.times)
    basis = objective.basis
    x = np.zeros(objective.shape_x)
    for k in range(objective.n_intervals):           # K small least-squares problems
        v = (paths[k + 1] - paths[k]) / (dts[k] * prob.max_speed)
        v *= np.minimum(1.0, 0.95 / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-300))
        w = inverse_saturation(v, SATURATION_POWER)
        pts = np.concatenate([paths[k], 0.5 * (paths[k] + paths[k + 1]), paths[k + 1]])
        iy, ix = prob.grid.cell_index(pts)
        phi = basis[iy * prob.grid.nx + ix].toarray()
        target = np.tile(w, (3, 1))
        lhs = phi.T @ phi + ridge * len(pts) * np.eye(phi.shape[1])
        x[k] = np.linalg.solve(lhs, phi.T @ target).T
    return x.ravel()


# ---------------------------------------------------------------- candidate starts per method

START_NAMES = PLANNER_STARTS          # the scenario schema's list (planner.starts)


def start_targets(problem, names, goal_density: np.ndarray | None = None) -> dict:
    """What each named start heads for: name -> None (``zero``), ('density', ℘) (``static_goal``:
    ``goal_density``, else the KL term's goal g, else the static optimum of seed 8.3 computed here)
    or ('path', (K+1, 2)) (``target_path``, coverage problems only)."""
    unknown = [n for n in names if n not in START_NAMES]
    if unknown:
        raise ValueError(f'unknown start {unknown}; known: {START_NAMES}')
    coverage = next((t.coverage for t in problem.terms if t.name == 'coverage'), None)
    out = {}
    for name in names:
        if name == 'zero':
            out[name] = None
        elif name == 'static_goal':
            if goal_density is None:      # navigation: the KL term's g
                goal_density = next((t.g for t in problem.terms if t.name == 'kl'), None)
            if goal_density is None:      # coverage: the static optimum of seed 8.3
                from .static_goal import static_goal_density
                goal_density = static_goal_density(problem, max_iter=STATIC_GOAL_ITERATIONS).density
            out[name] = ('density', goal_density)
        elif coverage is not None:
            out[name] = ('path', target_mean_path(coverage, problem.times))
        else:
            raise ValueError("start 'target_path' needs a coverage objective")
    return out


def start_paths(problem, target) -> np.ndarray:
    """Particle paths (K+1, n, 2) of a :func:`start_targets` entry at PATH_SPEED_FRACTION·v_max."""
    kind, value = target
    speed = PATH_SPEED_FRACTION * problem.max_speed
    if kind == 'density':
        return transport_paths(problem.grid, problem.times, problem.initial_density, value, speed)
    return pursuit_paths(problem.grid, problem.times, problem.initial_density, value, speed)


def direct_guess(problem, target, components: int):
    """A z-component mixture for :func:`doc_planner.direct.solve_direct`'s ``guess`` (its frames blend
    from the ℘0 fit toward it at 0.8·v_max): the EM fit of the goal density, or of ℘0 translated to
    where :func:`pursuit_paths` ends."""
    from .gmm import GMM, fit_gmm
    grid = problem.grid
    kind, value = target
    if kind == 'density':
        return fit_gmm(grid.centres(), np.ravel(value) * grid.cell_area, components)
    fit = fit_gmm(grid.centres(), np.ravel(problem.initial_density) * grid.cell_area, components)
    shift = start_paths(problem, target)[-1].mean(0) - sample_density(grid, problem.initial_density).mean(0)
    return GMM(fit.weights, fit.means + shift, fit.covs)
