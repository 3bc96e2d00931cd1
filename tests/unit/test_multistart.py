"""Multi-start of the planner (doc_planner.multistart, planning.solve_problem): candidate starts that head
for the static optimum or the targets' mean path, checked against independent constructions, and a small
coverage problem on which the zero start stalls and the race keeps the better start."""
import numpy as np
import pytest

from doc_msgs_py.scenario import parse_scenario
from doc_planner import multistart as ms
from doc_planner.grid import Grid
from doc_planner.indirect import IndirectObjective, solve_indirect
from doc_planner.planning import build_problem, default_starts, iteration_budget, solve_problem
from doc_planner.problem import total_cost


def small_coverage(p0=(6.0, 6.0), max_iter=30, **planner):
    """8 × 8 km, 12 × 12 cells, 8 h; sensors 5.7 km from the targets' origin, which 0.5 km/h reaches in
    11 h: far enough that P_s(℘0) and its gradient vanish (measured: J of ℘0 held −1e-6)."""
    return parse_scenario({
        'name': 'small_coverage', 'units': {'length': 'km', 'time': 'h'},
        'workspace': {'x': [0, 8], 'y': [0, 8]}, 'grid': {'nx': 12, 'ny': 12},
        'time': {'horizon': 8.0, 'plan_dt': 1.0, 'control_dt': 0.001, 'tick': 0.05},
        'agents': {'count': 20, 'model': 'unicycle', 'speed': 0.5, 'max_turn_rate': 0.52, 'noise_sigma': 0.0,
                   'comm_radius': 3.0, 'kde_bandwidth': 0.6, 'lookahead': 0.05},
        'initial': {'gmm': [{'weight': 1.0, 'mean': list(p0), 'cov': [[0.4, 0], [0, 0.4]]}]},
        'objective': {'type': 'coverage', 'weights': {'coverage': 1.0, 'energy': 0.1},
                      'coverage': {'k': 2, 'sensor_range': 0.5,
                                   'target': {'gmm': [{'weight': 1.0, 'mean': [2.0, 2.0],
                                                       'cov': [[0.3, 0], [0, 0.3]]}]},
                                   'heading': {'intervals': [[0.0, 0.52]]}, 'target_speed': 0.2}},
        'planner': {'method': 'indirect', 'basis': 4, 'max_iter': max_iter, **planner},
        'seed': 1})


def test_sampling_keeps_the_mass_and_transport_moves_straight_at_the_speed_bound():
    grid = Grid(0.0, 8.0, 0.0, 6.0, 16, 12)
    xy = grid.centres()
    a = np.exp(-((xy - [2.0, 2.0]) ** 2).sum(1)).reshape(grid.shape)
    b = np.exp(-((xy - [6.0, 4.0]) ** 2).sum(1) / 0.5).reshape(grid.shape)
    pts = ms.sample_density(grid, a, 400)
    mean = (a.ravel()[:, None] * xy).sum(0) / a.sum()
    assert np.linalg.norm(pts.mean(0) - mean) < 0.05
    times = np.linspace(0.0, 10.0, 11)
    paths = ms.transport_paths(grid, times, a, b, speed=0.6, n=200)
    steps = np.linalg.norm(np.diff(paths, axis=0), axis=2)
    assert steps.max() <= 0.6 * 1.0 + 1e-12                               # never faster than the speed
    # every particle ends on a sample of b (all arrive: the longest route is < 6 km in 10 h)
    ends = paths[-1]
    targets = ms.sample_density(grid, b, 200)
    assert np.abs(np.sort(ends[:, 0]) - np.sort(targets[:, 0])).max() < 1e-12
    # straight: every position lies on the segment from start to end
    d = ends - paths[0]
    cross = d[None, :, 0] * (paths[..., 1] - paths[0][None, :, 1]) - d[None, :, 1] * (paths[..., 0] - paths[0][None, :, 0])
    assert np.abs(cross).max() < 1e-9
    # optimal for squared distance: no pair of particles gains by swapping partners (2-opt check)
    cost = ((paths[0][:, None] - ends[None]) ** 2).sum(-1)
    own = np.diag(cost)
    assert np.all(own[:, None] + own[None] <= cost + cost.T + 1e-9)


def test_target_mean_path_matches_a_monte_carlo_of_the_target_model():
    s = small_coverage()
    problem = build_problem(s)
    coverage = next(t.coverage for t in problem.terms if t.name == 'coverage')
    path = ms.target_mean_path(coverage, problem.times)
    rng = np.random.default_rng(3)
    origins = rng.multivariate_normal([2.0, 2.0], 0.3 * np.eye(2), 400_000)
    origins = origins[((origins >= 0) & (origins <= 8)).all(1)]                # targets start inside W
    theta = rng.uniform(0.0, 0.52, len(origins))
    for k in (0, 4, 8):
        pos = origins + 0.2 * problem.times[k] * np.column_stack([np.cos(theta), np.sin(theta)])
        assert np.linalg.norm(path[k] - pos.mean(0)) < 0.01, (k, path[k], pos.mean(0))


def test_indirect_start_reproduces_a_translation_at_the_particles():
    s = small_coverage(p0=(4.0, 4.0))
    problem = build_problem(s)
    objective = IndirectObjective(problem, 4)
    path = np.array([[4.0, 4.0]] + [[4.0 - 0.3 * k, 4.0 - 0.2 * k] for k in range(1, 9)])   # 0.36 km/h
    paths = ms.pursuit_paths(problem.grid, problem.times, problem.initial_density, path, speed=0.45)
    u = objective.control(ms.indirect_start(objective, paths))
    for k in (0, 3):
        iy, ix = problem.grid.cell_index(paths[k])
        at = u[k][:, iy, ix].T
        heavy = np.abs(paths[k] - [4.0 - 0.3 * k, 4.0 - 0.2 * k]).max(1) < 0.6   # the core of the cloud
        np.testing.assert_allclose(at[heavy].mean(0), [-0.3, -0.2], atol=0.03)


def test_defaults_coverage_all_starts_navigation_zero_only():
    from doc_msgs_py.scenario_files import load_named_scenario
    assert default_starts(small_coverage()) == ms.START_NAMES
    assert default_starts(load_named_scenario('quickstart')) == ('zero',)


def test_multistart_beats_a_stalled_zero_start_and_names_the_winner():
    s = small_coverage()
    problem = build_problem(s)
    zero = solve_indirect(problem, basis_size=4, max_iter=30)
    seen = []
    result = solve_problem(s, problem, 'indirect', callback=lambda i, J: seen.append(i))
    starts = result.extra['starts']
    assert seen == sorted(seen) and seen[-1] <= iteration_budget(s) == 30 + 2 * 10
    assert set(starts) == set(ms.START_NAMES)
    assert result.extra['start'] == min(starts, key=starts.get)
    assert result.J <= min(starts.values()) + 1e-12
    # measured 2026-12-16: zero start stops at once (|pg| < tol) with J ≈ 0; the others reach ≈ −1.5
    assert zero.J > -0.01
    assert result.J < zero.J - 1.0
    assert result.extra['start'] != 'zero'
    # the J reported is the J of the plan it returns (recomputed from its frames and control)
    J, _, _ = total_cost(problem, result.density, result.velocity)
    assert J == pytest.approx(result.J, rel=1e-9)
