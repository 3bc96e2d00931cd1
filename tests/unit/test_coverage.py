"""Probabilistic track coverage P_s (8.9)-(8.14): checked against a geometric Monte Carlo of sensors and
tracks (also on both examples of seed 8.3 at several sensor ranges), finite differences and scipy's
distributions."""
import numpy as np
import pytest
from scipy.stats import binom, multivariate_normal, poisson

from doc_planner.coverage import (CoverageOptions, CoverageTerm, Sensing, TargetTracks, TrackCoverage, cone_axis, detection_probability_binomial,
                                  detection_probability_poisson, heading_density, target_density,
                                  track_meets_disc)
from doc_planner.grid import Grid

GRID = Grid(0.0, 10.0, 0.0, 8.0, 20, 16)
TIMES = np.linspace(0.0, 10.0, 6)
TARGET = (np.array([0.4, 0.6]), np.array([[2.0, 3.0], [3.5, 2.0]]),
          np.array([[[1.0, 0.2], [0.2, 0.6]], [[0.5, 0.0], [0.0, 0.8]]]))
HEADINGS = np.array([[0.1, 0.6], [1.2, 1.5]])
SPEED, RANGE, N_SENSORS, K = 0.3, 0.5, 40, 2
TRACKS, SENSING = TargetTracks(TARGET, HEADINGS, SPEED), Sensing(RANGE, K, N_SENSORS)


def _densities():
    centres = GRID.centres()
    fields = {
        'uniform': np.ones(GRID.shape),
        'blob': multivariate_normal([5.0, 4.0], [[2.0, 0.5], [0.5, 1.0]]).pdf(centres).reshape(GRID.shape),
        'rough': np.random.default_rng(11).random(GRID.shape) ** 3,
    }
    return {name: f / GRID.integrate(f) for name, f in fields.items()}


def _monte_carlo(p, s0, rng, n_trials=40000, grid=GRID, target=TARGET, headings=HEADINGS, track_length=SPEED * 10.0,
                 r=RANGE, n_sensors=N_SENSORS, k=K, chunk=4000):
    """Independent estimate: draw a track and N sensors per trial, count sensors within r of the
    part [s0, ℓ] of the track; returns (fraction detected by ≥ k sensors, its standard error)."""
    w, m, c = (np.asarray(a, float) for a in target)
    chol = np.linalg.cholesky(c)
    heading_iv = np.asarray(headings, float)
    widths = heading_iv[:, 1] - heading_iv[:, 0]
    mass = (p * grid.cell_area).ravel()
    hits = 0
    for done in range(0, n_trials, chunk):            # chunks keep (trials, N) arrays small
        n = min(chunk, n_trials - done)
        origins = np.empty((0, 2))
        while len(origins) < n:                       # origins conditioned on the workspace
            comp = rng.choice(len(w), size=n, p=w / w.sum())
            pts = m[comp] + np.einsum('nij,nj->ni', chol[comp], rng.standard_normal((n, 2)))
            inside = ((pts[:, 0] >= grid.x_min) & (pts[:, 0] <= grid.x_max)
                      & (pts[:, 1] >= grid.y_min) & (pts[:, 1] <= grid.y_max))
            origins = np.vstack([origins, pts[inside]])
        origins = origins[:n]
        pick = rng.choice(len(widths), size=n, p=widths / widths.sum())
        theta = heading_iv[pick, 0] + rng.random(n) * widths[pick]
        e = np.column_stack([np.cos(theta), np.sin(theta)])
        start, end = origins + s0 * e, origins + track_length * e
        cell = rng.choice(mass.size, size=(n, n_sensors), p=mass / mass.sum())
        iy, ix = np.divmod(cell, grid.nx)
        sx = grid.x_min + (ix + rng.random(cell.shape)) * grid.dx
        sy = grid.y_min + (iy + rng.random(cell.shape)) * grid.dy
        seg = end - start
        t = (((sx - start[:, :1]) * seg[:, :1] + (sy - start[:, 1:]) * seg[:, 1:])
             / np.maximum((seg ** 2).sum(1), 1e-300)[:, None])
        t = np.clip(t, 0.0, 1.0)
        dist2 = (sx - start[:, :1] - t * seg[:, :1]) ** 2 + (sy - start[:, 1:] - t * seg[:, 1:]) ** 2
        hits += int(((dist2 <= r ** 2).sum(1) >= k).sum())
    frac = hits / n_trials
    return frac, np.sqrt(max(frac * (1 - frac), 1.0 / n_trials) / n_trials)


@pytest.fixture(scope='module')
def coverage():
    return TrackCoverage(GRID, TIMES, TRACKS, SENSING)


@pytest.mark.parametrize('name', ['uniform', 'blob', 'rough'])
@pytest.mark.parametrize('frame', [0, 3])
def test_ps_agrees_with_monte_carlo_of_sensors_and_tracks(coverage, name, frame):
    p = _densities()[name]
    mc, se = _monte_carlo(p, SPEED * TIMES[frame], np.random.default_rng(100 + frame))
    assert se < 0.003
    assert abs(coverage.probability(frame, p) - mc) < 0.02


def test_gradient_matches_finite_differences(coverage):
    p = _densities()['blob']
    value, grad = coverage.probability_and_grad(2, p)
    rng = np.random.default_rng(4)
    cells = [(rng.integers(GRID.ny), rng.integers(GRID.nx)) for _ in range(8)] + [(8, 10)]
    h = 1e-4 * p.max()
    for iy, ix in cells:
        dp = np.zeros_like(p)
        dp[iy, ix] = h
        fd = (coverage.probability(2, p + dp) - coverage.probability(2, p - dp)) / (2 * h)
        assert fd == pytest.approx(grad[iy, ix], rel=1e-5, abs=1e-9)
    assert np.abs(grad).max() > 0


def test_poisson_model_gradient_and_limit(coverage):
    poi = TrackCoverage(GRID, TIMES, TRACKS, SENSING, CoverageOptions(model='poisson'))
    p = _densities()['blob']
    value, grad = poi.probability_and_grad(0, p)
    h = 1e-4 * p.max()
    dp = np.zeros_like(p)
    dp[8, 10] = h
    fd = (poi.probability(0, p + dp) - poi.probability(0, p - dp)) / (2 * h)
    assert fd == pytest.approx(grad[8, 10], rel=1e-5)
    # Poisson limit of the binomial (8.14) vs (8.12): close for N = 40 and small q.
    assert abs(value - coverage.probability(0, p)) < 0.02


def test_detection_probabilities_match_scipy_and_their_derivatives():
    q = np.array([0.0, 1e-6, 0.003, 0.05, 0.4, 0.97, 1.0])
    for k in (1, 2, 3, 7):
        prob, slope = detection_probability_binomial(q, 50, k)
        np.testing.assert_allclose(prob, binom.sf(k - 1, 50, q), atol=1e-12)
        qi = q[1:-1]
        fd = (binom.sf(k - 1, 50, qi + 1e-7) - binom.sf(k - 1, 50, qi - 1e-7)) / 2e-7
        np.testing.assert_allclose(slope[1:-1], fd, rtol=1e-5, atol=1e-9)
        pprob, pslope = detection_probability_poisson(q, 50, k)
        np.testing.assert_allclose(pprob, poisson.sf(k - 1, 50 * q), atol=1e-12)
        fd = (poisson.sf(k - 1, 50 * (qi + 1e-8)) - poisson.sf(k - 1, 50 * (qi - 1e-8))) / 2e-8
        np.testing.assert_allclose(pslope[1:-1], fd, rtol=1e-5, atol=1e-7)


def test_cone_test_equals_point_to_segment_distance_in_every_quadrant():
    rng = np.random.default_rng(5)
    offsets = rng.uniform(-4.0, 4.0, size=(20000, 2))
    heading = rng.uniform(-np.pi, np.pi, size=20000)
    r, ell = 0.7, 2.5
    hit = track_meets_disc(offsets, heading, r, ell)
    e = np.column_stack([np.cos(heading), np.sin(heading)])
    t = np.clip((offsets * e).sum(1), 0.0, ell)
    brute = np.linalg.norm(offsets - t[:, None] * e, axis=1) <= r
    assert np.mean(hit != brute) < 1e-3          # disagreements only on the boundary (round-off)
    assert brute.sum() > 1000
    # γ must carry the quadrant: a sensor behind-left (third quadrant) is seen at heading 225°.
    assert cone_axis(np.array([-1.0, -1.0])) == pytest.approx(-3 * np.pi / 4)
    assert track_meets_disc(np.array([[-2.0, -2.0]]), np.array([-3 * np.pi / 4]), 0.3, 5.0)[0]
    assert not track_meets_disc(np.array([[-2.0, -2.0]]), np.array([np.pi / 4]), 0.3, 5.0)[0]


def test_heading_density_normalises_including_a_wrapping_interval():
    theta = np.linspace(0.0, 2 * np.pi, 400001)[:-1]
    for intervals in (HEADINGS, [[0.70, 1.43], [2.18, 2.53]], [[5.9, 6.6]]):
        integral = heading_density(theta, intervals).sum() * (2 * np.pi / theta.size)
        assert integral == pytest.approx(1.0, abs=1e-4)


def test_target_density_moves_with_the_mean_heading():
    grid = Grid(-5.0, 25.0, -5.0, 25.0, 150, 150)
    t, v, a, b = 20.0, 0.4, 0.2, 0.9
    f = target_density(grid.centres(), t, TARGET, [[a, b]], v, 0.0).reshape(grid.shape)
    assert grid.integrate(f) == pytest.approx(1.0, abs=1e-3)
    mean = (f[..., None] * grid.centres().reshape(grid.shape + (2,))).sum((0, 1)) * grid.cell_area
    w, m, _ = TARGET
    # E[x_T(t)] = E[x_T0] + v t E[e_θ], E[cos θ] = (sin b − sin a)/(b − a), E[sin θ] = (cos a − cos b)/(b − a)
    expected = w @ m + v * t * np.array([np.sin(b) - np.sin(a), np.cos(a) - np.cos(b)]) / (b - a)
    np.testing.assert_allclose(mean, expected, atol=0.02)


# The two examples of seed 8.3 on the planner's 30 × 30 grid of the 16 km ROI (km, h): (8.18)-(8.19)
# with N = 100, k = 2, and (8.20)-(8.21) with N = 250, k = 3; 3 km tracks (0.2 km/h over 15 h).
CH8_GRID = Grid(0.0, 16.0, 0.0, 16.0, 30, 30)
CH8 = {
    'first': (([0.5, 0.5], [[2.0, 2.0], [3.0, 4.0]], [np.eye(2), np.eye(2)]), [[0.0, 0.52]], 100, 2,
              ([3.0, 4.0], 1.5)),
    'second': (([0.2, 0.2, 0.6], [[10.0, 6.0], [10.0, 9.0], [12.5, 7.5]], [np.eye(2), 1.5 * np.eye(2), 3 * np.eye(2)]),
               [[0.70, 1.43], [2.18, 2.53]], 250, 3, ([10.5, 8.0], 2.0)),
}


def _ch8_density(kind, blob):
    if kind == 'uniform':
        return np.full(CH8_GRID.shape, 1.0 / 256.0)
    f = multivariate_normal(blob[0], blob[1] ** 2 * np.eye(2)).pdf(CH8_GRID.centres()).reshape(CH8_GRID.shape)
    return f / CH8_GRID.integrate(f)


@pytest.mark.parametrize('example, kind, r, frame, swarm', [
    ('first', 'uniform', 0.34, 0, None), ('first', 'uniform', 0.55, 0, None), ('first', 'uniform', 0.8, 0, None),
    ('first', 'blob', 0.55, 5, None), ('second', 'uniform', 0.34, 0, None), ('second', 'uniform', 0.55, 0, None),
    ('second', 'blob', 0.34, 0, None), ('second', 'blob', 0.55, 8, None), ('first', 'blob', 0.8, 0, (5, 1))])
def test_ps_of_the_paper_examples_agrees_with_monte_carlo_at_several_ranges(example, kind, r, frame, swarm):
    """P_s (8.14) of both seed 8.3 examples at r = 0.34-0.8 km (the README's inferred ranges and one
    beyond), uniform and clustered sensors, whole track and the part remaining at t_5 / t_8, against
    a Monte Carlo of sensors and tracks: within 4 standard errors + 0.004 (the quadrature's < 2e-4
    and the cell-averaged density). The cases span P_s ≈ 0.24-0.92, so a P_s that ignored r, N, k or
    the window would miss most of them; the last, 5 sensors of which 1 must see the track, is
    where the binomial (8.12) and its Poisson limit (8.14) differ by 0.037 (3× the tolerance)."""
    target, headings, n, k, blob = CH8[example]
    n, k = swarm or (n, k)
    p = _ch8_density(kind, blob)
    cov = TrackCoverage(CH8_GRID, np.arange(16.0), TargetTracks(target, headings, 0.2), Sensing(r, k, n))
    s0 = 0.2 * frame                                   # km of track already travelled at t_frame (h)
    mc, se = _monte_carlo(p, s0, np.random.default_rng(int(100 * r) + frame), n_trials=40000,
                          grid=CH8_GRID, target=target, headings=headings, track_length=3.0, r=r, n_sensors=n, k=k)
    assert se < 0.0026
    assert abs(cov.probability(frame, p) - mc) < 4 * se + 0.004, (cov.probability(frame, p), mc, se)


def test_remaining_window_decreases_and_full_window_is_constant_for_static_sensors():
    target, headings, n, k, _ = CH8['first']
    uniform = _ch8_density('uniform', None)
    cov = TrackCoverage(CH8_GRID, np.arange(16.0), TargetTracks(target, headings, 0.2), Sensing(0.55, k, n))
    series = cov.probability_series(uniform)
    assert np.all(np.diff(series) < 0)            # less track left to detect as time runs
    # At t_f only the track's end point is left: ≥ k of N uniform sensors within r of a point well
    # inside W, each with probability πr²/|W|.
    assert series[-1] == pytest.approx(binom.sf(k - 1, n, np.pi * 0.55 ** 2 / 256.0), rel=2e-3)
    full = TrackCoverage(CH8_GRID, np.arange(16.0), TargetTracks(target, headings, 0.2), Sensing(0.55, k, n),
                         CoverageOptions(window='full'))
    np.testing.assert_allclose(full.probability_series(uniform), series[0], rtol=1e-10)


def test_coverage_term_is_minus_ps():
    p = _densities()['blob']
    term = CoverageTerm(GRID, TIMES, TRACKS, SENSING, weight=2.0)
    value, g_p, g_u = term.value_and_grad(1, p, np.zeros((2,) + GRID.shape))
    ps, grad = term.coverage.probability_and_grad(1, p)
    assert value == -ps and term.weight == 2.0 and term.name == 'coverage'
    np.testing.assert_array_equal(g_p, -grad)
    assert not g_u.any()
