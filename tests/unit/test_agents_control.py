"""Dynamics (7.1)/(7.8) and control laws (5.1)–(5.5), (7.5), 8.3: analytic solutions, Monte Carlo
and finite differences as references."""
from types import SimpleNamespace

import numpy as np
import pytest

from doc_agents.control import (default_eta_doc, default_eta_goal, feedforward_velocity, heading_error,
                                integrator_velocity, repulsive_field, slide_along_obstacles, speed_command,
                                turn_rate)
from doc_agents.core import NeighbourKernels, Repulsion, doc_potential, goal_potential
from doc_agents.dynamics import clip_to_workspace, integrator_step, unicycle_step, wrap_angle
from doc_planner.plan_field import PlanField

SQUARE = SimpleNamespace(points=np.array([[4.0, 4.0], [6.0, 4.0], [6.0, 6.0], [4.0, 6.0]]))
DISC = SimpleNamespace(center=np.array([8.0, 2.0]), radius=1.0)


# -- dynamics -------------------------------------------------------------------------------------
def test_wrap_angle_range():
    a = np.array([-np.pi, np.pi, 3 * np.pi, -3 * np.pi, 0.0, 2 * np.pi, -0.1, 7.0])
    w = wrap_angle(a)
    assert np.all((w > -np.pi) & (w <= np.pi))
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    assert w[0] == np.pi and w[1] == np.pi


def test_unicycle_follows_the_analytic_circle():
    v, omega, theta0 = 0.7, 0.3, 0.4
    q0 = np.array([[1.0, -2.0, theta0]])
    centre = q0[0, :2] + v / omega * np.array([-np.sin(theta0), np.cos(theta0)])
    for t, steps in ((2.0, 1), (5.0, 7), (11.0, 100)):           # exact for any step size
        q = q0
        for _ in range(steps):
            q = unicycle_step(q, v, omega, t / steps)
        th = theta0 + omega * t
        expected = centre + v / omega * np.array([np.sin(th), -np.cos(th)])
        np.testing.assert_allclose(q[0, :2], expected, atol=1e-12)
        assert abs(q[0, 2] - wrap_angle(th)) < 1e-12


def test_unicycle_straight_line_and_currents():
    q = np.array([[0.0, 0.0, np.pi / 3], [1.0, 1.0, -2.0]])
    out = unicycle_step(q, np.array([2.0, 0.0]), 0.0, 0.5, drift=lambda p: np.tile([0.1, -0.2], (len(p), 1)))
    np.testing.assert_allclose(out[0, :2], [np.cos(np.pi / 3) + 0.05, np.sin(np.pi / 3) - 0.1], atol=1e-14)
    np.testing.assert_allclose(out[1, :2], [1.05, 0.9], atol=1e-14)


def test_single_integrator_noise_statistics():
    rng = np.random.default_rng(0)
    n, dt, sigma = 40000, 0.25, 0.8
    x = integrator_step(np.zeros((n, 2)), np.tile([1.0, -2.0], (n, 1)), dt, sigma, rng)
    np.testing.assert_allclose(x.mean(axis=0), [0.25, -0.5], atol=4 * sigma * np.sqrt(dt / n))
    np.testing.assert_allclose(x.var(axis=0), sigma ** 2 * dt, rtol=0.03)
    assert abs(np.corrcoef(x.T)[0, 1]) < 0.03
    with pytest.raises(ValueError):
        integrator_step(np.zeros((1, 2)), np.zeros((1, 2)), dt, sigma, None)


def test_clip_to_workspace():
    p = clip_to_workspace(np.array([[-1.0, 5.0], [3.0, 20.0]]), (0, 10, 0, 16))
    np.testing.assert_array_equal(p, [[0.0, 5.0], [3.0, 16.0]])


# -- heading law (7.5) ----------------------------------------------------------------------------
def test_heading_error_takes_the_short_way_across_pi():
    assert heading_error(np.pi - 0.1, -np.pi + 0.1) == pytest.approx(0.2)
    assert heading_error(-np.pi + 0.1, np.pi - 0.1) == pytest.approx(-0.2)
    assert heading_error(0.0, np.pi) == pytest.approx(np.pi)         # the (−π, π] edge
    rng = np.random.default_rng(1)
    a, b = rng.uniform(-10, 10, 500), rng.uniform(-10, 10, 500)
    e = heading_error(a, b)
    # brute force: the smallest-magnitude representative of b − a + 2πk
    k = np.arange(-5, 6)
    cand = (b - a)[:, None] + 2 * np.pi * k[None, :]
    np.testing.assert_allclose(np.abs(e), np.abs(cand).min(axis=1), atol=1e-12)


def test_turn_rate_saturates_and_is_proportional_below_the_limit():
    theta = np.array([0.0, 0.0, np.pi - 0.05, 1.0, 1.0])
    direction = np.array([[0.0, 1.0], [1.0, 0.01], [-1.0, -0.5], [0.0, 0.0], [np.cos(0.99), np.sin(0.99)]])
    omega = turn_rate(theta, direction, max_turn_rate=2.0, dt=0.1)
    assert omega[0] == 2.0                                       # +π/2 in one step needs 15.7 rad/s
    assert omega[1] == pytest.approx(np.arctan2(0.01, 1.0) / 0.1)
    assert omega[2] == 2.0                                       # short way: counter-clockwise over π
    assert omega[3] == 0.0                                       # flat potential: keep heading
    assert omega[4] == pytest.approx(-0.1, rel=1e-9)
    assert np.all(np.abs(turn_rate(theta, -direction, 2.0, 0.1)) <= 2.0)


def test_speed_and_integrator_commands():
    assert speed_command(0.5) == 0.5
    np.testing.assert_allclose(speed_command(0.5, np.array([0.0, 1.0, 3.0]), slow_radius=2.0), [0, 0.25, 0.5])
    vel = integrator_velocity(np.array([[3.0, 4.0], [0.0, 0.0]]), 2.0)
    np.testing.assert_allclose(vel, [[1.2, 1.6], [0.0, 0.0]])


# -- potentials -----------------------------------------------------------------------------------
def plan_and_kernels(rng):
    x = np.linspace(0.25, 11.75, 24)
    xx, yy = np.meshgrid(x, x)
    frames = np.stack([np.exp(-((xx - c) ** 2 + (yy - 7) ** 2) / 4.0) / (4 * np.pi) for c in (2.0, 9.0)])
    plan = PlanField(np.array([0.0, 10.0]), x, x, frames)
    return plan, rng.uniform(1.0, 11.0, (1, 25, 2))


def finite_difference(f, points, eps=1e-6):
    grad = np.zeros_like(points)
    for k in range(2):
        step = np.zeros(2)
        step[k] = eps
        grad[:, k] = (f(points + step) - f(points - step)) / (2 * eps)
    return grad


def test_doc_potential_gradient_matches_finite_differences_and_descends():
    rng = np.random.default_rng(2)
    plan, centres = plan_and_kernels(rng)
    obstacles = (SQUARE, DISC)
    rho0, eta = 1.2, default_eta_doc(plan.max_density, 1.2)
    # Points inside plan cells, some within ρ0 of the square (edge region) and of the disc.
    pts = np.array([[4.9, 3.37], [3.4, 5.1], [6.6, 4.8], [8.1, 3.6], [2.2, 8.8], [10.1, 7.3]])

    kernels, repulsion = NeighbourKernels(centres, np.ones((1, 25), bool), 0.8), Repulsion(obstacles, eta, rho0)

    def u(p):
        return np.array([doc_potential(q[None], kernels, plan, 4.2, repulsion, 1.0, 1.0)[0][0] for q in p])

    grads = np.array([doc_potential(q[None], kernels, plan, 4.2, repulsion, 1.0, 1.0)[1][0] for q in pts])
    np.testing.assert_allclose(grads, finite_difference(u, pts), rtol=1e-5, atol=1e-12)
    step = 1e-4 / np.linalg.norm(grads, axis=1, keepdims=True)
    assert np.all(u(pts - step * grads) < u(pts))


def test_goal_potential_gradient_matches_finite_differences():
    rng = np.random.default_rng(3)
    pts = np.array([[4.5, 3.3], [7.0, 1.5], [1.0, 1.0], [6.8, 6.9]])
    goals = rng.uniform(0, 10, (4, 2))
    eta = default_eta_goal(1.5)

    def u(p):
        return goal_potential(p, goals, (SQUARE, DISC), 1.0, 2.5, eta, 1.5)[0]

    np.testing.assert_allclose(goal_potential(pts, goals, (SQUARE, DISC), 1.0, 2.5, eta, 1.5)[1],
                               finite_difference(u, pts), rtol=1e-5, atol=1e-10)


def test_repulsive_field_around_a_disc_analytic():
    # ρ = |x − c| − R for a disc, so U_rep and ∇U_rep have closed forms along the radius.
    eta, rho0 = 0.3, 2.0
    r = np.array([1.5, 2.0, 2.9, 3.5])
    pts = DISC.center + np.column_stack([r, np.zeros(4)])
    value, grad = repulsive_field(pts, (DISC,), eta, rho0)
    rho = r - DISC.radius
    expected = np.where(rho <= rho0, 0.5 * eta * (1 / rho - 1 / rho0) ** 2, 0.0)
    np.testing.assert_allclose(value, expected, rtol=1e-12)
    np.testing.assert_allclose(grad[:, 1], 0.0, atol=1e-15)
    fd = (repulsive_field(pts + [1e-6, 0], (DISC,), eta, rho0)[0]
          - repulsive_field(pts - [1e-6, 0], (DISC,), eta, rho0)[0]) / 2e-6
    np.testing.assert_allclose(grad[:3, 0], fd[:3], rtol=1e-5)
    assert grad[3, 0] == 0.0 and np.all(grad[:3, 0] < 0)       # pushes outward, nothing beyond ρ0
    assert np.all(repulsive_field(pts, (), eta, rho0)[1] == 0)


def test_functional_attraction_is_the_gradient_of_the_global_mismatch():
    # F(x_i) = ∫ ½(℘̂ − ℘*)² dy with agent i's own kernel at x_i, integrated on a fine grid with scipy
    # pdfs; its finite-difference gradient × N must match the closed form (no obstacles).
    from scipy.stats import multivariate_normal

    from doc_agents.core import functional_attraction_gradient
    h, n = 0.6, 6
    rng = np.random.default_rng(4)
    others = rng.uniform(3.0, 7.0, (n - 1, 2))
    axis = np.arange(0.025, 10.0, 0.05)
    xx, yy = np.meshgrid(axis, axis)
    grid = np.column_stack([xx.ravel(), yy.ravel()])
    star = multivariate_normal(mean=[5.5, 4.5], cov=1.2 * np.eye(2)).pdf(grid)
    plan = PlanField(np.array([0.0, 1.0]), axis, axis, np.stack([star.reshape(xx.shape)] * 2))
    base = sum(multivariate_normal(mean=c, cov=h * h * np.eye(2)).pdf(grid) for c in others)

    def mismatch(xi):
        hat = (base + multivariate_normal(mean=xi, cov=h * h * np.eye(2)).pdf(grid)) / n
        return 0.5 * ((hat - star) ** 2).sum() * 0.05 ** 2

    for xi in (np.array([4.2, 5.1]), np.array([6.3, 3.9])):
        fd = np.array([(mismatch(xi + e) - mismatch(xi - e)) / 2e-4 for e in (np.array([1e-4, 0]),
                                                                              np.array([0, 1e-4]))])
        centres = np.concatenate([others, xi[None]])[None]
        grad = functional_attraction_gradient(xi[None], NeighbourKernels(centres, np.ones((1, n), bool), h),
                                              plan.smoothed(h), 0.5, Repulsion((), 1.0, 1.0), 1.0, 1.0)
        # discretisation (0.05 grid, filtered plan) limits agreement to ~1e-3 of the vector's size
        np.testing.assert_allclose(grad[0], n * fd, rtol=0, atol=2e-3 * np.linalg.norm(n * fd))


def test_feedforward_velocity_adds_a_fixed_share_of_the_speed_along_the_descent():
    plan_u = np.array([[1.0, 0.0], [0.0, 0.5], [0.3, 0.3]])
    direction = np.array([[0.0, -7.0], [3.0, 4.0], [0.0, 0.0]])        # −∇U, any scale; last is flat
    got = feedforward_velocity(plan_u, direction, np.array([2.0, 1.0, 1.0]), 0.25)
    np.testing.assert_allclose(got, [[1.0, -0.5], [0.15, 0.7], [0.3, 0.3]])


def test_slide_along_obstacles_drops_only_the_approach_inside_the_reach():
    away = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.6, 0.8]])   # ∇ρ: unit, away from the wall
    velocity = np.array([[-2.0, 1.0], [-2.0, 1.0], [0.5, 0.5], [-0.6, -0.8]])
    rho = np.array([0.5, 1.5, 0.2, 0.1])
    got = slide_along_obstacles(velocity, rho, away, rho0=1.0)
    # inside the reach and approaching: tangential part only; beyond it, or moving away: unchanged
    np.testing.assert_allclose(got, [[0.0, 1.0], [-2.0, 1.0], [0.5, 0.5], [0.0, 0.0]], atol=1e-15)
