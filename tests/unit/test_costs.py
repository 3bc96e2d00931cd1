"""Cost terms (doc_planner.costs) and the Lagrangian / time quadrature (doc_planner.problem)."""
import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.special import rel_entr

from doc_planner.costs import EnergyTerm, KLTerm, ObstacleTerm, kl_divergence, navigation_terms
from doc_planner.grid import Grid
from doc_planner.problem import CostTerm, DOCProblem, lagrangian, total_cost

GRID = Grid(0.0, 4.0, 0.0, 3.0, 8, 6, (SimpleNamespace(center=np.array([2.0, 1.5]), radius=0.5),))


def normalised(field, grid=GRID):
    return field / grid.integrate(field)


def central_difference(fun, x, eps):
    grad = np.zeros_like(x)
    for idx in np.ndindex(x.shape):
        bump = np.zeros_like(x)
        bump[idx] = eps
        grad[idx] = (fun(x + bump) - fun(x - bump)) / (2 * eps)
    return grad


def test_kl_divergence_matches_scipy_rel_entr_in_bits():
    rng = np.random.default_rng(0)
    p = normalised(rng.uniform(size=GRID.shape) * (rng.uniform(size=GRID.shape) > 0.3))   # with exact zeros
    g = normalised(rng.uniform(0.1, 1.0, GRID.shape))
    expected = rel_entr(p, g).sum() * GRID.cell_area / math.log(2.0)
    # a floor far below the density scale leaves the sum unchanged to round-off
    assert kl_divergence(p, g, GRID.cell_area, floor=1e-300) == pytest.approx(expected, rel=1e-12)
    assert expected > 0.05


def test_kl_floor_conventions():
    rng = np.random.default_rng(1)
    g = normalised(rng.uniform(size=GRID.shape) * (rng.uniform(size=GRID.shape) > 0.5))   # zeros in g
    assert kl_divergence(g, g, GRID.cell_area, floor=1e-8) == 0.0          # D(g||g) = 0 exactly, 0 log 0 = 0
    # mass where g = 0 costs log2(p/eps) per unit mass: a smaller floor costs more
    p = normalised(np.where(g == 0, 1.0, 0.0))
    assert kl_divergence(p, g, GRID.cell_area, 1e-12) > kl_divergence(p, g, GRID.cell_area, 1e-6) > 10.0
    frames = np.stack([p, g, p])
    np.testing.assert_allclose(kl_divergence(frames, g, GRID.cell_area, 1e-6),
                               [kl_divergence(f, g, GRID.cell_area, 1e-6) for f in frames])
    with pytest.raises(ValueError):
        kl_divergence(p, g, GRID.cell_area, 0.0)


def term_cases():
    rng = np.random.default_rng(2)
    g = normalised(rng.uniform(0.0, 1.0, GRID.shape))
    return [KLTerm(g, GRID.cell_area, floor=1e-3, weight=2.0),
            ObstacleTerm.from_grid(GRID, eta=1.0, rho0=1.0, weight=0.1),
            EnergyTerm(GRID.cell_area, (1.0, 3.0), weight=1.5)]


@pytest.mark.parametrize('term', term_cases(), ids=lambda t: t.name)
def test_term_gradients_match_finite_differences(term):
    assert isinstance(term, CostTerm)
    rng = np.random.default_rng(3)
    p = rng.uniform(0.05, 1.0, GRID.shape)     # strictly positive: central differences stay in p > 0
    u = rng.normal(size=(2,) + GRID.shape)
    value, grad_p, grad_u = term.value_and_grad(0, p, u)
    fd_p = central_difference(lambda q: term.value_and_grad(0, q, u)[0], p, 1e-6)
    fd_u = central_difference(lambda w: term.value_and_grad(0, p, w)[0], u, 1e-6)
    np.testing.assert_allclose(grad_p, fd_p, rtol=1e-6, atol=1e-9 * np.abs(fd_p).max())
    np.testing.assert_allclose(grad_u, fd_u, rtol=1e-6, atol=1e-9 * max(np.abs(fd_u).max(), 1.0))
    assert np.abs(fd_p).max() > 0


def test_kl_gradient_is_finite_and_one_sided_correct_at_zero_density():
    rng = np.random.default_rng(4)
    g = normalised(rng.uniform(0.2, 1.0, GRID.shape))
    term = KLTerm(g, GRID.cell_area, floor=1e-4)
    p = rng.uniform(0.1, 1.0, GRID.shape)
    p[2, 3] = 0.0
    u = np.zeros((2,) + GRID.shape)
    _, grad_p, _ = term.value_and_grad(0, p, u)
    assert np.all(np.isfinite(grad_p))
    eps = 1e-9
    bumped = p.copy()
    bumped[2, 3] = eps
    forward = (term.value_and_grad(0, bumped, u)[0] - term.value_and_grad(0, p, u)[0]) / eps
    assert grad_p[2, 3] == pytest.approx(forward, rel=1e-4)


def test_obstacle_potential_vanishes_beyond_rho0_and_grows_toward_obstacle():
    term = ObstacleTerm.from_grid(GRID, eta=2.0, rho0=0.8)
    distance = np.hypot(GRID.x[None, :] - 2.0, GRID.y[:, None] - 1.5) - 0.5    # circle, computed directly
    assert np.all(term.u_rep_field[distance > 0.8] == 0.0)
    near = (distance > 0) & (distance < 0.8)
    assert near.any() and np.all(term.u_rep_field[near] > 0)
    order = np.argsort(distance[near])
    assert np.all(np.diff(term.u_rep_field[near][order]) <= 1e-12)


def test_energy_of_uniform_speed_is_speed_squared_times_mass():
    p = normalised(np.ones(GRID.shape))
    u = np.zeros((2,) + GRID.shape)
    u[0], u[1] = 0.3, -0.4
    value, _, _ = EnergyTerm(GRID.cell_area, (2.0, 1.0)).value_and_grad(0, p, u)
    assert value == pytest.approx(2.0 * 0.09 + 1.0 * 0.16, rel=1e-12)


def simple_problem(times, terms):
    p0 = normalised(np.where(GRID.obstacle_mask(), 0.0, 1.0))
    return DOCProblem(GRID, times, p0, terms, max_speed=1.0)


def test_total_cost_uses_right_end_rule_and_splits_terms():
    times = np.array([0.0, 0.5, 2.0, 2.25])
    constant_potential = ObstacleTerm(np.full(GRID.shape, 3.0), GRID.cell_area, weight=0.5, name='flat')
    energy = EnergyTerm(GRID.cell_area, (1.0, 1.0), weight=2.0)
    problem = simple_problem(times, [constant_potential, energy])
    density = np.broadcast_to(problem.initial_density, (4,) + GRID.shape)
    speeds = np.array([1.0, 2.0, 3.0])                # interval k moves at speed k+1 in x
    velocity = np.zeros((3, 2) + GRID.shape)
    velocity[:, 0] = speeds[:, None, None]
    J, terms, lag = total_cost(problem, density, velocity)
    dts = np.diff(times)
    # L = 0.5·3·mass + 2·speed²·mass with mass 1; frame k is charged with the speed of interval k−1
    assert lag[0] == pytest.approx(1.5 + 2.0 * speeds[0] ** 2)
    np.testing.assert_allclose(lag[1:], 1.5 + 2.0 * speeds ** 2)
    assert terms['flat'] == pytest.approx(1.5 * 2.25)
    assert terms['energy'] == pytest.approx(2.0 * float(np.sum(dts * speeds ** 2)))
    assert J == pytest.approx(sum(terms.values()))


def test_lagrangian_sums_weighted_terms_and_gradients():
    terms = term_cases()
    rng = np.random.default_rng(5)
    p = rng.uniform(0.1, 1.0, GRID.shape)
    u = rng.normal(size=(2,) + GRID.shape)
    L, per_term, d_p, d_u = lagrangian(terms, 0, p, u)
    assert L == pytest.approx(sum(per_term.values()))
    fd_p = central_difference(lambda q: lagrangian(terms, 0, q, u)[0], p, 1e-6)
    np.testing.assert_allclose(d_p, fd_p, rtol=1e-6, atol=1e-9 * np.abs(fd_p).max())
    assert set(per_term) == {'kl', 'obstacle', 'energy'}


def test_navigation_terms_and_problem_validation():
    g = normalised(np.where(GRID.obstacle_mask(), 0.0, 1.0))
    names = [t.name for t in navigation_terms(GRID, g, 20.0, 0.1, 1.0)]
    assert names == ['kl', 'obstacle', 'energy']
    assert [t.name for t in navigation_terms(GRID, g, 20.0, 0.0, 1.0)] == ['kl', 'energy']
    with pytest.raises(ValueError, match='integrates'):
        DOCProblem(GRID, [0.0, 1.0], 2 * g, [], max_speed=1.0)
    with pytest.raises(ValueError, match='obstacle'):
        DOCProblem(GRID, [0.0, 1.0], normalised(np.ones(GRID.shape)), [], max_speed=1.0)
    with pytest.raises(ValueError, match='increasing'):
        DOCProblem(GRID, [0.0, 0.0], g, [], max_speed=1.0)


def test_zero_weights_stay_zero_in_the_scenario_problem():
    """A weight of 0 in the scenario removes the term (no `or 1.0` default anywhere in planning)."""
    import dataclasses
    from doc_planner.planning import build_problem, solve_problem
    from doc_msgs_py.scenario_files import load_named_scenario
    base = load_named_scenario('quickstart')
    small = dataclasses.replace(base, nx=8, ny=8, time=dataclasses.replace(base.time, plan_dt=base.time.horizon / 3),
                                planner=dataclasses.replace(base.planner, components=3, max_iter=1))
    terms = {}
    for w in (0.0, 5.0):
        objective = dataclasses.replace(small.objective, formation_edge=2000.0,
                                        weights={**small.objective.weights, 'formation': w, 'energy': 0.0})
        s = dataclasses.replace(small, objective=objective)
        problem = build_problem(s)
        assert 'energy' not in {t.name for t in problem.terms}
        terms[w] = solve_problem(s, problem, 'direct').terms
    assert 'formation' not in terms[0.0] or terms[0.0]['formation'] == 0.0
    assert terms[5.0]['formation'] > 0.0
