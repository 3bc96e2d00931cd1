"""Indirect DOC (doc_planner.indirect) and the optimality check (tests/unit/optimality_check.py)."""
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from doc_planner.costs import kl_divergence, navigation_terms
from doc_planner.grid import Grid
from doc_planner.indirect import IndirectObjective, hat_basis, saturate, saturate_vjp, solve_indirect
from tests.unit.optimality_check import check_optimality, projected_gradient
from doc_planner.problem import DOCProblem, total_cost


def gaussian_on(grid, mean, cov):
    density = multivariate_normal(mean, cov).pdf(grid.centres()).reshape(grid.shape) * ~grid.obstacle_mask()
    return density / grid.integrate(density)


def test_hat_basis_is_partition_of_unity_and_reproduces_linear_fields():
    grid = Grid(-1.0, 3.0, 0.0, 2.0, 13, 7)
    phi = hat_basis(grid, (5, 4))
    assert phi.shape == (13 * 7, 20)
    np.testing.assert_allclose(np.asarray(phi.sum(axis=1)).ravel(), 1.0, atol=1e-14)
    nodes_x, nodes_y = np.meshgrid(np.linspace(-1.0, 3.0, 5), np.linspace(0.0, 2.0, 4))
    linear = lambda x, y: 0.7 * x - 1.3 * y + 0.2   # noqa: E731 — bilinear interpolation is exact on it
    centres = grid.centres()
    np.testing.assert_allclose(phi @ linear(nodes_x, nodes_y).ravel(), linear(centres[:, 0], centres[:, 1]), atol=1e-12)
    with pytest.raises(ValueError):
        hat_basis(grid, 1)


def test_saturation_bounds_speed_and_its_vjp_matches_finite_differences():
    rng = np.random.default_rng(0)
    w = 3.0 * rng.normal(size=(2, 4, 5))
    u, s = saturate(w, 0.7)
    assert np.linalg.norm(u, axis=0).max() < 0.7
    small, _ = saturate(1e-6 * w, 0.7)
    np.testing.assert_allclose(small, 0.7e-6 * w, rtol=1e-10)
    cot = rng.normal(size=w.shape)
    grad = saturate_vjp(w, s, cot, 0.7)
    eps = 1e-6
    fd = np.zeros_like(w)
    for idx in np.ndindex(w.shape):
        bump = np.zeros_like(w)
        bump[idx] = eps
        fd[idx] = ((saturate(w + bump, 0.7)[0] - saturate(w - bump, 0.7)[0]) * cot).sum() / (2 * eps)
    np.testing.assert_allclose(grad, fd, rtol=1e-7, atol=1e-10)


def small_problem(diffusion, with_currents, seed):
    rng = np.random.default_rng(seed)
    grid = Grid(0.0, 5.0, 0.0, 4.0, 10, 8, (SimpleNamespace(center=np.array([2.5, 2.0]), radius=0.7),))
    p0 = gaussian_on(grid, [1.2, 2.0], 0.5 * np.eye(2))
    goal = gaussian_on(grid, [4.0, 2.2], 0.4 * np.eye(2))
    currents = 0.3 * rng.normal(size=(2,) + grid.shape) if with_currents else None
    terms = navigation_terms(grid, goal, w_kl=5.0, w_obstacle=0.1, w_energy=1.0)
    return DOCProblem(grid, np.array([0.0, 0.7, 1.5, 2.5]), p0, terms, max_speed=0.8, diffusion=diffusion,
                      currents=currents)


@pytest.mark.parametrize('diffusion, with_currents, seed', [(0.0, False, 1), (0.04, True, 2)])
def test_adjoint_gradient_matches_central_finite_differences(diffusion, with_currents, seed):
    problem = small_problem(diffusion, with_currents, seed)
    objective = IndirectObjective(problem, basis_size=3)
    rng = np.random.default_rng(seed + 10)
    x = rng.normal(size=objective.size)
    J, grad = objective(x)
    eps = 1e-5
    fd = np.empty_like(x)
    for i in range(x.size):
        bump = np.zeros_like(x)
        bump[i] = eps
        J_plus = objective.evaluate(x + bump, gradient=False)['J']
        fd[i] = (J_plus - objective.evaluate(x - bump, gradient=False)['J']) / (2 * eps)
    rel = np.linalg.norm(fd - grad) / np.linalg.norm(fd)
    assert rel <= 1e-6, rel
    assert np.linalg.norm(fd) > 1.0


@pytest.fixture(scope='module')
def navigation():
    obstacles = (SimpleNamespace(center=np.array([5.0, 5.0]), radius=1.2),
                 SimpleNamespace(points=np.array([[2.0, 6.5], [4.0, 6.5], [4.0, 7.5], [2.0, 7.5]])))
    grid = Grid(0.0, 10.0, 0.0, 10.0, 20, 20, obstacles)
    p0 = gaussian_on(grid, [2.0, 2.0], 0.6 * np.eye(2))
    goal = gaussian_on(grid, [8.0, 8.0], 0.6 * np.eye(2))
    terms = navigation_terms(grid, goal, w_kl=20.0, w_obstacle=0.1, w_energy=1.0, eta=1.0, rho0=1.0)
    problem = DOCProblem(grid, np.linspace(0.0, 12.0, 13), p0, terms, max_speed=1.0)
    progress = []
    result = solve_indirect(problem, basis_size=6, max_iter=300, tol=1e-5,
                            callback=lambda it, J: progress.append((it, J)))
    return problem, result, progress


def test_navigation_reaches_goal_within_speed_bound(navigation):
    problem, result, progress = navigation
    grid = problem.grid
    kl = problem.terms[0]
    assert result.method == 'indirect'
    assert result.J < 0.5 * result.extra['J_initial']
    assert np.linalg.norm(result.velocity, axis=1).max() <= problem.max_speed      # strict, not just +1 %
    kl_start = kl_divergence(problem.initial_density, kl.g, grid.cell_area, kl.floor)
    kl_end = kl_divergence(result.density[-1], kl.g, grid.cell_area, kl.floor)
    assert kl_end <= 0.2 * kl_start, (kl_start, kl_end)
    np.testing.assert_allclose(grid.integrate(result.density), 1.0, atol=1e-12)
    assert result.density.min() >= 0.0
    assert np.all(result.density[:, grid.obstacle_mask()] == 0.0)
    # J, its split and L(t) agree with the problem's own quadrature of the delivered plan
    J, terms, lag = total_cost(problem, result.density, result.velocity)
    assert result.J == pytest.approx(J, rel=1e-12)
    assert sum(result.terms.values()) == pytest.approx(result.J, rel=1e-12)
    np.testing.assert_allclose(result.lagrangian, lag, rtol=1e-12)
    assert progress and progress[0][0] == 1 and len(progress) == result.nit
    assert progress[-1][1] == pytest.approx(result.J, rel=1e-9)


def test_navigation_solution_passes_perturbation_check(navigation):
    problem, result, _ = navigation
    objective = IndirectObjective(problem, basis_size=6)
    report = check_optimality(problem, result, objective, n_directions=12, step=1e-2, rng=0)
    assert report['passed'], report['min_delta_J']
    assert report['projected_grad_norm'] <= 1e-6 * result.J
    assert report['first_order_bound'] < report['tolerance']
    assert report['max_delta_J'] > 0.0
    # the line profile is lowest at the optimum (Fig 7.4)
    profile = report['profile_delta_J']
    assert profile[len(profile) // 2] == pytest.approx(0.0, abs=1e-9)
    assert profile.min() >= -report['tolerance']


def test_optimality_check_detects_a_non_optimum_and_respects_bounds():
    quadratic = lambda x: (float(np.sum((x - 1.0) ** 2)), 2.0 * (x - 1.0))   # noqa: E731
    off_optimum = SimpleNamespace(x=np.zeros(5))
    report = check_optimality(None, off_optimum, quadratic, n_directions=10, step=0.1, rng=1)
    assert not report['passed'] and report['min_delta_J'] < 0
    # the constrained optimum of the same quadratic on x <= 0 is x = 0: passes with bounds
    bounds = [(None, 0.0)] * 5
    report = check_optimality(None, off_optimum, quadratic, n_directions=10, step=0.1, rng=1, bounds=bounds)
    assert report['passed'] and report['projected_grad_norm'] == 0.0
    np.testing.assert_allclose(projected_gradient(np.zeros(2), np.array([-2.0, 3.0]), [(None, 0.0)] * 2), [0.0, 3.0])


def test_coverage_objective_through_the_indirect_method():
    """Ch. 8's objective (−w_s·P_s + energy) through the adjoint method: the plan moves the sensors
    onto the targets' tracks (P_s measured by the same TrackCoverage the term uses, before/after)."""
    from doc_planner.coverage import CoverageOptions, CoverageTerm, Sensing, TargetTracks
    from doc_planner.costs import EnergyTerm
    from doc_planner.gmm import gmm_density
    grid = Grid(0.0, 8.0, 0.0, 8.0, 16, 16)
    times = np.linspace(0.0, 10.0, 6)
    coverage = CoverageTerm(grid, times, TargetTracks(([1.0], [[2.0, 2.0]], [np.eye(2) * 0.5]), [[0.0, 0.6]], 0.2),
                            Sensing(0.5, 2, 20), options=CoverageOptions(subcells=2))
    p0 = gmm_density(grid.centres(), [1.0], [[5.5, 5.5]], [np.eye(2)]).reshape(grid.shape)
    p0 /= grid.integrate(p0)
    problem = DOCProblem(grid, times, p0, [coverage, EnergyTerm(grid.cell_area, (1.0, 1.0), 0.1)], 0.5)
    res = solve_indirect(problem, basis_size=4, max_iter=60)
    planned = coverage.coverage.probability_series(res.density)[1:].mean()
    static = coverage.coverage.probability_series(p0)[1:].mean()
    assert planned > static + 0.2, (planned, static)
    assert res.J < res.extra['J_initial'] and res.terms['coverage'] < 0
    assert np.sqrt((res.velocity ** 2).sum(1)).max() <= 0.5 * (1 + 1e-9)
