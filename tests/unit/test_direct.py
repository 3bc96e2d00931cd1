"""Direct DOC (6.1)-(6.8): continuity-flow control, analytic gradients, and small solves with checkable outcomes."""
import dataclasses
import time

import numpy as np
import pytest

from doc_msgs_py.scenario import PolygonObstacle
from doc_planner import fv
from doc_planner.costs import EnergyTerm, KLTerm, ObstacleTerm, kl_divergence, navigation_terms
from doc_planner.coverage import CoverageOptions, CoverageTerm, Sensing, TargetTracks
from doc_planner.direct import (ContinuityFlow, DirectObjective, FormationTerm, initial_guess, plan_mixtures,
                                solve_direct)
from doc_planner.gmm import gmm_density
from doc_planner.grid import Grid
from doc_planner.problem import DOCProblem

BLOCK = (PolygonObstacle(np.array([[4.0, 4.0], [6.0, 4.0], [6.0, 6.0], [4.0, 6.0]])),)


def _gaussian(grid, mean, var):
    p = gmm_density(grid.centres(), [1.0], [mean], [np.eye(2) * var]).reshape(grid.shape)
    p[grid.obstacle_mask()] = 0.0
    return p / grid.integrate(p)


def test_flow_recovers_a_uniform_translation():
    """A Gaussian translated by c·Δt is carried by u = c (the exact continuum solution)."""
    grid = Grid(0.0, 20.0, 0.0, 20.0, 60, 60)
    c, dt = np.array([0.6, -0.3]), 1.0
    p0, p1 = _gaussian(grid, [9.0, 11.0], 2.0), _gaussian(grid, [9.0 + c[0] * dt, 11.0 + c[1] * dt], 2.0)
    u = ContinuityFlow(grid).solve(p0, p1, dt)['u']
    mass = 0.5 * (p0 + p1) * grid.cell_area
    mean_u = (u * mass).sum((1, 2)) / mass.sum()
    np.testing.assert_allclose(mean_u, c, rtol=0.01)
    # Mass-weighted rms deviation: O(Δx² + |c|²Δt²) discretisation error, a few % of |c| here.
    rms = np.sqrt((((u - c[:, None, None]) ** 2).sum(0) * mass).sum())
    assert rms < 0.05 * np.linalg.norm(c)
    # The FV scheme of fv.py (an independent discretisation of (3.4)) driven by u lands near p1.
    moved = fv.propagate(grid, p0, u[None], np.array([0.0, dt]))[-1]
    assert np.abs(moved - p1).sum() < 0.2 * np.abs(p1 - p0).sum()


def test_flow_adjoint_matches_finite_differences_with_obstacle_currents_diffusion():
    rng = np.random.default_rng(0)
    grid = Grid(0.0, 10.0, 0.0, 10.0, 11, 9, BLOCK)
    flow = ContinuityFlow(grid, 0.2 * rng.normal(size=(2,) + grid.shape), diffusion=0.05)
    p0, p1 = _gaussian(grid, [2.5, 3.0], 1.5), _gaussian(grid, [7.0, 6.5], 1.0)
    g_u = rng.normal(size=(2,) + grid.shape)
    g_from, g_to = flow.vjp(flow.solve(p0, p1, 2.0), g_u)
    h = 1e-7
    for cell in [(1, 1), (4, 8), (7, 3)]:
        dp = np.zeros(grid.shape)
        dp[cell] = h
        for grad, pair in ((g_from, lambda d: (p0 + d, p1)), (g_to, lambda d: (p0, p1 + d))):
            plus = (g_u * flow.solve(*pair(dp), 2.0)['u']).sum()
            minus = (g_u * flow.solve(*pair(-dp), 2.0)['u']).sum()
            assert (plus - minus) / (2 * h) == pytest.approx(grad[cell], rel=1e-5, abs=1e-6)
    assert np.all(flow.solve(p0, p1, 2.0)['u'][:, grid.obstacle_mask()] == 0.0)


def _small_problem(mixture_terms=()):
    rng = np.random.default_rng(1)
    grid = Grid(0.0, 10.0, 0.0, 8.0, 12, 10, (PolygonObstacle(np.array([[4.0, 3.0], [6.0, 3.0], [6.0, 5.0], [4.0, 5.0]])),))
    times = np.linspace(0.0, 4.0, 4)
    terms = [KLTerm(_gaussian(grid, [8.0, 6.0], 1.0), grid.cell_area, weight=2.0),
             ObstacleTerm.from_grid(grid, 1.0, 1.0, 0.1), EnergyTerm(grid.cell_area, (1.0, 2.0), 1.0),
             CoverageTerm(grid, times, TargetTracks(([1.0], [[3.0, 3.0]], [np.eye(2)]), [[0.0, 0.5]], 0.3),
                          Sensing(0.5, 2, 20))]
    return DOCProblem(grid, times, _gaussian(grid, [2.0, 2.0], 1.5), terms, 1.5, diffusion=0.05,
                      currents=0.1 * rng.normal(size=(2,) + grid.shape), mixture_terms=mixture_terms), rng


@pytest.mark.parametrize('fv_penalty', [0.0, 50.0])
def test_objective_gradient_and_constraint_jacobian_match_finite_differences(fv_penalty):
    problem, rng = _small_problem([FormationTerm(2.0, 0.3)])
    floor = (0.5 * problem.grid.dx) ** 2
    objective = DirectObjective(problem, 2, floor, speed_blocks=2, fv_penalty=fv_penalty)
    x = initial_guess(problem, 2, floor).ravel() / objective.scale + 0.05 * rng.normal(size=objective.scale.size)
    _, grad = objective.objective(x)
    jac = objective.constraints_jacobian(x)
    h = 1e-6
    for i in rng.choice(x.size, size=12, replace=False):
        e = np.zeros_like(x)
        e[i] = h
        fd = (objective.objective(x + e)[0] - objective.objective(x - e)[0]) / (2 * h)
        assert fd == pytest.approx(grad[i], rel=1e-5, abs=1e-6)
        fd_c = (objective.constraints(x + e) - objective.constraints(x - e)) / (2 * h)
        np.testing.assert_allclose(jac[:, i], fd_c, rtol=1e-5, atol=1e-6)


def test_formation_term_value_and_gradient():
    term = FormationTerm(2.0)
    triangle = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, np.sqrt(3.0)]])
    assert term.value_and_grad(triangle)[0] == pytest.approx(0.0, abs=1e-12)
    means = np.array([[0.0, 0.0], [1.0, 0.2], [0.3, 3.0]])
    value, grad = term.value_and_grad(means)
    brute = sum(abs(np.linalg.norm(means[i] - means[j]) - 2.0) for i in range(3) for j in range(i + 1, 3))
    assert value == pytest.approx(brute, abs=3 * 2e-3 + 1e-9)   # smoothing costs ≤ ε = 2e-3 per pair
    h = 1e-6
    for idx in np.ndindex(means.shape):
        d = np.zeros_like(means)
        d[idx] = h
        assert (term.value_and_grad(means + d)[0] - term.value_and_grad(means - d)[0]) / (2 * h) == \
            pytest.approx(grad[idx], rel=1e-6, abs=1e-8)


def test_navigation_around_an_obstacle():
    grid = Grid(0.0, 10.0, 0.0, 10.0, 14, 14, BLOCK)
    goal = _gaussian(grid, [7.5, 7.5], 0.6)
    terms = navigation_terms(grid, goal, 20.0, 0.1, 1.0, eta=1.0, rho0=0.8)
    problem = DOCProblem(grid, np.linspace(0.0, 10.0, 7), _gaussian(grid, [2.5, 2.5], 0.6), terms, 1.2)
    calls = []
    started = time.perf_counter()
    res = solve_direct(problem, components=2, max_iter=60, callback=lambda i, J: calls.append((i, J)))
    assert time.perf_counter() - started < 45
    assert res.method == 'direct' and calls and calls[-1][0] == res.nit
    assert res.J < 0.7 * res.extra['J_initial']
    speed = np.sqrt((res.velocity ** 2).sum(1))
    assert speed.max() <= 1.01 * problem.max_speed
    assert res.extra['optimizer_feasible'] and res.extra['max_speed_raw'] <= 1.01 * problem.max_speed
    kl = lambda p: float(kl_divergence(p, goal, grid.cell_area, terms[0].floor))  # noqa: E731
    assert kl(res.density[-1]) <= 0.2 * kl(res.density[0])
    np.testing.assert_allclose(grid.integrate(res.density), 1.0, atol=1e-12)
    assert np.all(res.density[:, grid.obstacle_mask()] == 0.0)
    np.testing.assert_array_equal(res.density[0], problem.initial_density)
    assert res.J == pytest.approx(sum(res.terms.values()))
    assert res.velocity.shape == (6, 2) + grid.shape and res.lagrangian.shape == (7,)


def test_formation_holds_an_equilateral_triangle():
    grid = Grid(0.0, 10.0, 0.0, 10.0, 16, 16)
    start = ([1 / 3] * 3, [[3.0, 5.0], [4.0, 5.0], [3.6, 5.6]], [np.eye(2) * 0.4] * 3)
    p0 = gmm_density(grid.centres(), *start).reshape(grid.shape)
    problem = DOCProblem(grid, np.linspace(0.0, 6.0, 7), p0 / grid.integrate(p0),
                         [EnergyTerm(grid.cell_area, (1.0, 1.0), 0.1)], 1.0, mixture_terms=[FormationTerm(2.0, 5.0)])
    res = solve_direct(problem, initial_gmm=start, max_iter=80)
    means = plan_mixtures(res).means                     # (K, 3, 2)
    for frame in means[1:]:
        edges = [np.linalg.norm(frame[i] - frame[j]) for i, j in ((0, 1), (0, 2), (1, 2))]
        np.testing.assert_allclose(edges, 2.0, atol=0.05)
    assert res.terms['formation'] < 0.05 * res.extra['J_initial']
    assert np.sqrt((res.velocity ** 2).sum(1)).max() <= 1.01


def test_coverage_plan_improves_track_coverage_over_the_initial_deployment():
    grid = Grid(0.0, 8.0, 0.0, 8.0, 16, 16)
    times = np.linspace(0.0, 10.0, 6)
    coverage = CoverageTerm(grid, times, TargetTracks(([1.0], [[2.0, 2.0]], [np.eye(2) * 0.5]), [[0.0, 0.6]], 0.2),
                            Sensing(0.5, 2, 20), options=CoverageOptions(subcells=2))
    p0 = _gaussian(grid, [5.5, 5.5], 1.0)
    problem = DOCProblem(grid, times, p0, [coverage, EnergyTerm(grid.cell_area, (1.0, 1.0), 0.1)], 0.5)
    res = solve_direct(problem, components=2, max_iter=40)
    planned = coverage.coverage.probability_series(res.density)[1:].mean()
    static = coverage.coverage.probability_series(p0)[1:].mean()
    assert planned > static + 0.2
    assert res.J < res.extra['J_initial'] and res.terms['coverage'] < 0
    assert np.sqrt((res.velocity ** 2).sum(1)).max() <= 1.01 * 0.5


def _fv_frames(problem, velocity):
    """Independent forward run of the scheme (6.4) with fv.py's public step: ℘0 and the plan's control,
    substeps from the a-priori bound V + max|ν| per axis (the count the indirect method uses)."""
    layout = fv.FaceLayout.from_grid(problem.grid)
    cur = np.abs(problem.currents).reshape(2, -1).max(axis=1)
    rate = fv.outflow_rate_bound(problem.grid.dx, problem.grid.dy, problem.max_speed + cur[0],
                                 problem.max_speed + cur[1], problem.diffusion)
    frames = [problem.initial_density.ravel()]
    for k in range(problem.n_intervals):
        dt = problem.times[k + 1] - problem.times[k]
        n = fv.substep_count(rate, dt)
        step = fv.step_matrix(fv.transport_operator(layout, velocity[k] + problem.currents, problem.diffusion), dt / n)
        frames.append(fv.advance(frames[-1], step, n))
    return np.array(frames).reshape(problem.times.shape + problem.grid.shape)


@pytest.fixture(scope='module')
def small_solve():
    problem, _ = _small_problem()
    return problem, solve_direct(problem, components=2, max_iter=15)


def test_published_frames_are_the_fv_propagation_of_the_published_control(small_solve):
    problem, res = small_solve
    cell = problem.grid.cell_area
    frames = _fv_frames(problem, res.velocity)
    assert np.abs(frames - res.density).sum((1, 2)).max() * cell <= 1e-9
    np.testing.assert_allclose(res.density.sum((1, 2)) * cell, 1.0, atol=1e-12)
    assert np.sqrt((res.velocity ** 2).sum(1)).max() <= problem.max_speed * (1 + 1e-12)
    # J is the published frames' own, by the right-end rule (problem.py), recomputed term by term here.
    dts = np.diff(problem.times)
    J = sum(dts[k - 1] * t.weight * t.value_and_grad(k, res.density[k], res.velocity[k - 1])[0]
            for k in range(1, problem.n_intervals + 1) for t in problem.terms)
    assert res.J == pytest.approx(J, rel=1e-12)
    # fv_mismatch: L1 between the optimiser's GMM frames and the published ones, frames 1..K.
    gmm = res.extra['density_gmm']
    np.testing.assert_allclose(res.extra['fv_mismatch'], np.abs(gmm - res.density)[1:].sum((1, 2)) * cell, rtol=1e-12)
    assert res.extra['J_gmm'] == pytest.approx(sum(res.extra['terms_gmm'].values()))


def test_plan_diagnostics_flag_a_gmm_plan_as_infeasible_and_the_iteration_limit(small_solve):
    from doc_planner.plan_io import FEASIBILITY_L1, plan_diagnostics
    problem, res = small_solve
    cell = problem.grid.cell_area
    published = plan_diagnostics(problem, res, max_iter=15)
    assert published['feasible'] and published['fv_residual_max'] <= 1e-9
    assert published['stopped_at_iteration_limit'] and any('iteration limit' in w for w in published['warnings'])
    assert not plan_diagnostics(problem, res, max_iter=16)['stopped_at_iteration_limit']
    # The optimiser's own GMM frames with the published control: what the planner published before.
    gmm = dataclasses.replace(res, density=res.extra['density_gmm'])
    frames = _fv_frames(problem, res.velocity)
    first = np.abs(frames[1] - gmm.density[1]).sum() * cell       # interval 0 starts from ℘0 in both
    assert first > FEASIBILITY_L1
    diag = plan_diagnostics(problem, gmm, max_iter=15)
    assert not diag['feasible'] and diag['fv_residual'][0] == pytest.approx(first, rel=1e-9)
    assert any(w.startswith('infeasible') for w in diag['warnings'])


def test_one_iteration_reports_the_iteration_limit():
    from doc_planner.plan_io import plan_diagnostics
    problem, _ = _small_problem()
    res = solve_direct(problem, components=2, max_iter=1)
    diag = plan_diagnostics(problem, res, max_iter=1)
    assert res.nit == 1 and not res.success and diag['stopped_at_iteration_limit']
    assert diag['feasible'] and diag['fv_residual_max'] <= 1e-9      # published: the propagation, even so
    assert len(diag['fv_mismatch']) == problem.n_intervals and diag['fv_mismatch_max'] > 0.0
