"""KDE (5.6)–(5.10), its prediction (5.1) and the plan field, against independent references:
scipy.stats pdfs, finite differences, the advection PDE, scipy's RegularGridInterpolator."""
import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator
from scipy.stats import multivariate_normal

from doc_planner.kde import kde, kde_on_grid, predict_centres
from doc_planner.plan_field import PlanField


def scipy_kde(points, centres, h):
    return sum(multivariate_normal(mean=c, cov=h * h * np.eye(2)).pdf(points) for c in centres) / len(centres)


def test_kde_density_matches_scipy_and_integrates_to_one():
    rng = np.random.default_rng(0)
    centres = rng.normal(5.0, 1.0, (30, 2))
    probe = rng.uniform(0, 10, (50, 2))
    density, _ = kde(probe, centres, 0.6)
    np.testing.assert_allclose(density, scipy_kde(probe, centres, 0.6), rtol=1e-12)
    x = np.linspace(-2, 12, 141)
    grid, _ = kde_on_grid(x, x, centres, 0.6)
    assert grid.shape == (141, 141)
    assert abs(grid.sum() * (x[1] - x[0]) ** 2 - 1.0) < 1e-6
    np.testing.assert_allclose(grid[40, 70], scipy_kde([[x[70], x[40]]], centres, 0.6), rtol=1e-12)


def test_kde_gradient_matches_finite_differences():
    rng = np.random.default_rng(1)
    centres = rng.normal(0.0, 1.0, (20, 2))
    probe = rng.normal(0.0, 1.5, (15, 2))
    _, grad = kde(probe, centres, 0.5)
    eps = 1e-6
    for k in range(2):
        step = np.zeros(2)
        step[k] = eps
        fd = (scipy_kde(probe + step, centres, 0.5) - scipy_kde(probe - step, centres, 0.5)) / (2 * eps)
        np.testing.assert_allclose(grad[:, k], fd, rtol=1e-6, atol=1e-9)


def test_batched_masked_kde_equals_separate_sets():
    rng = np.random.default_rng(2)
    sets = [rng.normal(0, 1, (n, 2)) for n in (3, 7, 1)]
    pts = rng.normal(0, 1, (3, 1, 2))
    padded = np.zeros((3, 7, 2))
    mask = np.zeros((3, 7), bool)
    for i, s in enumerate(sets):
        padded[i, :len(s)] = s
        mask[i, :len(s)] = True
    padded[~mask] = 1e3                                      # padding must not matter
    dens, grad = kde(pts, padded, 0.4, mask)
    for i, s in enumerate(sets):
        np.testing.assert_allclose(dens[i, 0], scipy_kde(pts[i], s, 0.4)[()], rtol=1e-12)


def test_prediction_is_the_exact_advection_solution():
    # One kernel moving with velocity u: ℘(x, t) = K(x − x0 − u t) solves ∂℘/∂t + u·∇℘ = 0 (3.5).
    centre, theta, speed = np.array([[1.0, 2.0]]), 0.7, 1.3
    u = speed * np.array([np.cos(theta), np.sin(theta)])
    x = np.array([[1.5, 2.4], [0.2, 1.1]])
    h = 0.5

    def density(t):
        return kde(x, predict_centres(centre, theta, speed, t), h)[0]

    t, dt = 0.4, 1e-6
    dpdt = (density(t + dt) - density(t - dt)) / (2 * dt)
    _, grad = kde(x, predict_centres(centre, theta, speed, t), h)
    np.testing.assert_allclose(dpdt, -grad @ u, rtol=1e-6)
    # and is a rigid translation: ℘(x, t) = ℘(x − u t, 0)
    np.testing.assert_allclose(density(t), scipy_kde(x - u * t, centre, h), rtol=1e-12)


def make_plan(rng, k=4, ny=7, nx=9, uniform=True):
    times = np.cumsum(rng.uniform(0.5, 1.5, k))
    x = np.linspace(0.0, 8.0, nx) if uniform else np.r_[0.0, np.sort(rng.uniform(0.5, 7.5, nx - 2)), 8.0]
    y = np.linspace(-1.0, 5.0, ny)
    return PlanField(times, x, y, rng.uniform(0.0, 1.0, (k, ny, nx)))


@pytest.mark.parametrize('uniform', [True, False])
def test_plan_field_matches_regular_grid_interpolator(uniform):
    rng = np.random.default_rng(3)
    plan = make_plan(rng, uniform=uniform)
    rgi = RegularGridInterpolator((plan.times, plan.y, plan.x), plan.density)
    pts = np.column_stack([rng.uniform(0, 8, 200), rng.uniform(-1, 5, 200)])
    for t in (plan.times[0], 0.5 * (plan.times[1] + plan.times[2]), plan.times[-1], *rng.uniform(
            plan.times[0], plan.times[-1], 3)):
        expected = rgi(np.column_stack([np.full(200, t), pts[:, 1], pts[:, 0]]))
        np.testing.assert_allclose(plan.value(pts, t), expected, rtol=1e-12, atol=1e-14)
    tt = rng.uniform(plan.times[0], plan.times[-1], 200)                        # per-point times
    np.testing.assert_allclose(plan.value(pts, tt), rgi(np.column_stack([tt, pts[:, 1], pts[:, 0]])),
                               rtol=1e-12, atol=1e-14)


def test_plan_field_clamps_time_and_space():
    rng = np.random.default_rng(4)
    plan = make_plan(rng)
    rgi = RegularGridInterpolator((plan.times, plan.y, plan.x), plan.density)
    p = np.array([[3.3, 2.2]])
    np.testing.assert_allclose(plan.value(p, plan.times[0] - 5), rgi([[plan.times[0], 2.2, 3.3]]))
    np.testing.assert_allclose(plan.value(p, plan.times[-1] + 5), rgi([[plan.times[-1], 2.2, 3.3]]))
    outside = np.array([[-3.0, 2.2], [20.0, 9.0]])
    clamped = np.array([[2.2, 0.0], [5.0, 8.0]])                 # (y, x) order for the interpolator
    t = plan.times[1]
    value, grad = plan.value_and_gradient(outside, t)
    np.testing.assert_allclose(value, rgi(np.column_stack([[t, t], clamped])))
    assert grad[0, 0] == 0.0 and np.all(grad[1] == 0.0)


def test_plan_field_gradient_matches_finite_differences():
    rng = np.random.default_rng(5)
    plan = make_plan(rng)
    rgi = RegularGridInterpolator((plan.times, plan.y, plan.x), plan.density)
    # Points strictly inside cells (the bilinear gradient jumps across cell edges).
    ix, iy = rng.integers(0, 8, 30), rng.integers(0, 6, 30)
    pts = np.column_stack([plan.x[ix] + rng.uniform(0.2, 0.8, 30) * 1.0,
                           plan.y[iy] + rng.uniform(0.2, 0.8, 30) * 1.0])
    t = 0.3 * plan.times[1] + 0.7 * plan.times[2]
    _, grad = plan.value_and_gradient(pts, t)
    eps = 1e-6
    for k, col in ((0, 2), (1, 1)):
        q = np.column_stack([np.full(30, t), pts[:, 1], pts[:, 0]])
        up, dn = q.copy(), q.copy()
        up[:, col] += eps
        dn[:, col] -= eps
        np.testing.assert_allclose(grad[:, k], (rgi(up) - rgi(dn)) / (2 * eps), rtol=1e-6, atol=1e-8)


def test_plan_field_rejects_inconsistent_shapes():
    with pytest.raises(ValueError):
        PlanField(np.arange(3.0), np.arange(4.0), np.arange(5.0), np.zeros((3, 4, 5)))
    with pytest.raises(ValueError):
        PlanField(np.array([0.0, 0.0]), np.arange(4.0), np.arange(5.0), np.zeros((2, 5, 4)))


def test_plan_control_is_piecewise_constant_in_time_and_bilinear_in_space():
    rng = np.random.default_rng(6)
    plan = make_plan(rng)
    k = plan.times.size - 1
    # An affine field per interval: bilinear interpolation reproduces it exactly between cell centres.
    coef = rng.normal(size=(k, 2, 3))
    yy, xx = np.meshgrid(plan.y, plan.x, indexing='ij')
    velocity = np.stack([[c[0] + c[1] * xx + c[2] * yy for c in per] for per in coef])
    field = PlanField(plan.times, plan.x, plan.y, plan.density, velocity=velocity)
    pts = np.column_stack([rng.uniform(plan.x[0], plan.x[-1], 50), rng.uniform(plan.y[0], plan.y[-1], 50)])
    for interval in range(k):
        for t in (plan.times[interval], 0.5 * (plan.times[interval] + plan.times[interval + 1])):
            expected = np.stack([coef[interval, d, 0] + coef[interval, d, 1] * pts[:, 0]
                                 + coef[interval, d, 2] * pts[:, 1] for d in range(2)], axis=1)
            np.testing.assert_allclose(field.control(pts, t), expected, rtol=1e-12, atol=1e-12)
    # Outside the horizon the plan holds a frame: no control.
    assert not field.control(pts, plan.times[-1]).any() and not field.control(pts, plan.times[0] - 1).any()
    # Outside the rectangle of cell centres the position is clamped.
    corner = np.array([[plan.x[0] - 5.0, plan.y[-1] + 5.0]])
    np.testing.assert_allclose(field.control(corner, plan.times[0]), velocity[0][:, -1, 0][None])
    with pytest.raises(ValueError, match='velocity'):
        PlanField(plan.times, plan.x, plan.y, plan.density, velocity=velocity[:-1])
    with pytest.raises(ValueError, match='no velocity'):
        plan.control(pts, plan.times[0])
