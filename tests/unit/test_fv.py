"""Finite-volume transport (doc_planner.fv): conservation, positivity, obstacles, convergence, adjoint."""
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from doc_planner import fv
from doc_planner.grid import Grid


def random_obstacles(rng, n_circles=2):
    circles = [SimpleNamespace(center=rng.uniform(2.0, 8.0, 2), radius=rng.uniform(0.6, 1.3)) for _ in range(n_circles)]
    corner = rng.uniform(1.0, 7.0, 2)
    square = SimpleNamespace(points=corner + np.array([[0.0, 0.0], [1.5, 0.0], [1.5, 1.2], [0.0, 1.2]]))
    return tuple(circles) + (square,)


def random_free_density(grid, rng):
    density = rng.uniform(0.0, 1.0, grid.shape) * ~grid.obstacle_mask()
    return density / grid.integrate(density)


@pytest.mark.parametrize('seed, diffusion', [(0, 0.0), (1, 0.03), (2, 0.2)])
def test_long_random_run_conserves_mass_positivity_and_empty_obstacles(seed, diffusion):
    rng = np.random.default_rng(seed)
    grid = Grid(0.0, 10.0, 0.0, 9.0, 24, 20, random_obstacles(rng))
    mask = grid.obstacle_mask()
    assert 0 < mask.sum() < mask.size - 50
    p0 = random_free_density(grid, rng)
    n_intervals = 200
    velocities = rng.normal(0.0, 1.5, (n_intervals, 2) + grid.shape)   # rough, cell-by-cell random
    densities = fv.propagate(grid, p0, velocities, np.linspace(0.0, 60.0, n_intervals + 1), diffusion)
    mass = grid.integrate(densities)
    assert np.max(np.abs(mass - 1.0)) < 1e-12
    assert densities.min() >= 0.0
    assert np.all(densities[:, mask] == 0.0)
    # the flow really moved mass around (not a trivially frozen state)
    assert np.abs(densities[-1] - p0).sum() * grid.cell_area > 0.3


def test_no_flux_through_obstacle_faces_even_with_flow_into_them():
    wall = SimpleNamespace(points=np.array([[4.0, -1.0], [6.0, -1.0], [6.0, 11.0], [4.0, 11.0]]))  # splits W in two
    grid = Grid(0.0, 10.0, 0.0, 10.0, 20, 20, (wall,))
    left = np.broadcast_to(grid.x[None, :] < 4.0, grid.shape)
    p0 = np.where(left, 1.0, 0.0)
    p0 /= grid.integrate(p0)
    push_right = np.zeros((30, 2) + grid.shape)
    push_right[:, 0] = 2.0
    densities = fv.propagate(grid, p0, push_right, np.linspace(0.0, 30.0, 31), diffusion=0.1)
    assert np.all(densities[:, ~left] == 0.0)      # nothing crossed the wall
    assert abs(grid.integrate(densities[-1]) - 1.0) < 1e-12
    # mass piled up against the wall: the column next to it holds most of it
    column = densities[-1][:, grid.x < 4.0][:, -1]
    assert column.sum() * grid.cell_area > 0.9


def test_operator_structure_upwind_difference_and_column_sums():
    rng = np.random.default_rng(3)
    grid = Grid(0.0, 6.0, 0.0, 4.0, 12, 8)
    layout = fv.FaceLayout.from_grid(grid)
    velocity = rng.normal(size=(2,) + grid.shape)
    A = fv.transport_operator(layout, velocity, diffusion=0.05).toarray()
    np.testing.assert_allclose(A.sum(axis=0), 0.0, atol=1e-12)
    off_diagonal = A - np.diag(np.diag(A))
    assert off_diagonal.min() >= 0.0

    # constant positive x-velocity, no diffusion: interior rows are the backward difference −a(p_i − p_{i−1})/dx
    a = 0.8
    uniform = np.zeros((2,) + grid.shape)
    uniform[0] = a
    p = rng.uniform(size=grid.shape)
    rate = (fv.transport_operator(layout, uniform) @ p.ravel()).reshape(grid.shape)
    backward = -a * np.diff(p, axis=1) / grid.dx
    np.testing.assert_allclose(rate[:, 1:-1], backward[:, :-1], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rate[:, 0], -a * p[:, 0] / grid.dx)              # wall: outflow only
    np.testing.assert_allclose(rate[:, -1], a * p[:, -2] / grid.dx)             # wall: inflow only


def test_speed_bound_is_tight_and_its_substeps_keep_every_step_entry_nonnegative():
    rng = np.random.default_rng(4)
    grid = Grid(0.0, 5.0, 0.0, 5.0, 15, 10)
    layout = fv.FaceLayout.from_grid(grid)
    speed, nu, dt = 1.3, 0.07, 2.0
    rate = fv.outflow_rate_bound(grid.dx, grid.dy, speed, speed, nu)
    n = fv.substep_count(rate, dt, cfl=1.0)
    observed = []
    for _ in range(20):
        # worst cases: fields at the bound with random signs, so some cells see −s, ·, +s neighbours
        velocity = speed * np.sign(rng.normal(size=(2,) + grid.shape))
        A = fv.transport_operator(layout, velocity, nu)
        observed.append(fv.max_outflow_rate(A))
        assert fv.step_matrix(A, dt / n).toarray().min() >= -1e-15
    assert max(observed) <= rate * (1 + 1e-12)
    assert max(observed) >= rate * (1 - 1e-12)       # the bound is attained: it is not loose


def test_pure_advection_of_gaussian_converges_first_order():
    mean0, sigma, velocity, horizon = np.array([3.0, 4.0]), 0.7, np.array([1.0, 0.5]), 3.0
    errors = []
    for n in (24, 48, 96, 192):
        grid = Grid(0.0, 12.0, 0.0, 12.0, n, n)
        p0 = multivariate_normal(mean0, sigma ** 2 * np.eye(2)).pdf(grid.centres()).reshape(grid.shape)
        field = np.broadcast_to(velocity[:, None, None], (1, 2) + grid.shape)
        final = fv.propagate(grid, p0, field, np.array([0.0, horizon]))[-1]
        exact = multivariate_normal(mean0 + velocity * horizon, sigma ** 2 * np.eye(2)).pdf(grid.centres())
        errors.append(grid.integrate(np.abs(final - exact.reshape(grid.shape))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 0.15
    assert np.all(orders > 0.6) and orders[-1] > 0.8, (errors, orders)


def test_pure_diffusion_of_gaussian_converges_second_order():
    mean, cov0, nu, horizon = np.array([0.3, -0.2]), 0.5 * np.eye(2), 0.1, 2.0
    errors = []
    for n in (16, 32, 64, 128):
        grid = Grid(-5.0, 5.0, -5.0, 5.0, n, n)
        p0 = multivariate_normal(mean, cov0).pdf(grid.centres()).reshape(grid.shape)
        final = fv.propagate(grid, p0, np.zeros((1, 2) + grid.shape), np.array([0.0, horizon]), diffusion=nu)[-1]
        exact = multivariate_normal(mean, cov0 + 2 * nu * horizon * np.eye(2)).pdf(grid.centres())
        errors.append(grid.integrate(np.abs(final - exact.reshape(grid.shape))))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert errors[-1] < 1e-3
    assert np.all(orders > 1.6) and orders[-1] > 1.9, (errors, orders)


def test_adjoint_and_velocity_sensitivity_match_finite_differences():
    rng = np.random.default_rng(5)
    grid = Grid(0.0, 4.0, 0.0, 3.0, 8, 6, (SimpleNamespace(center=np.array([2.0, 1.5]), radius=0.6),))
    layout = fv.FaceLayout.from_grid(grid)
    p = random_free_density(grid, rng).ravel()
    weights = rng.normal(size=p.size)
    velocity = rng.normal(size=(2,) + grid.shape)
    nu, dt, n = 0.05, 1.0, 7
    h = dt / n

    def functional(v):
        return weights @ fv.advance(p, fv.step_matrix(fv.transport_operator(layout, v, nu), h), n)

    step = fv.step_matrix(fv.transport_operator(layout, velocity, nu), h)
    states = fv.advance(p, step, n, keep_states=True)
    mus = fv.advance_adjoint(weights, step, n)
    grad_v = fv.transport_vjp(layout, velocity, states[:-1], mus[1:], h)

    # adjoint of the whole interval w.r.t. the initial density: the functional is linear in p
    e = rng.normal(size=p.size)
    lhs = weights @ fv.advance(p + e, step, n) - weights @ fv.advance(p, step, n)
    assert lhs == pytest.approx(mus[0] @ e, rel=1e-10)

    eps = 1e-6
    fd = np.zeros_like(velocity)
    for idx in np.ndindex(velocity.shape):
        bump = np.zeros_like(velocity)
        bump[idx] = eps
        fd[idx] = (functional(velocity + bump) - functional(velocity - bump)) / (2 * eps)
    assert np.linalg.norm(fd - grad_v) <= 1e-6 * np.linalg.norm(fd)
    assert np.linalg.norm(fd) > 1e-3
