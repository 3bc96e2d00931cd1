"""The sgd baseline's goal density for coverage (seed 8.3): min of L at T_f without dynamics."""
import numpy as np
import pytest

from doc_agents.swarm_setup import swarm_setup
from doc_planner.grid import Grid
from doc_planner.problem import DOCProblem
from doc_msgs_py.scenario_files import load_named_scenario
from doc_planner.coverage import CoverageTerm, Sensing, TargetTracks
from doc_planner.static_goal import (MAX_ITER, load_goal_density, save_goal_density, scenario_static_goal,
                                     static_goal_density, write_static_goal)
from doc_msgs_py.scenario import CircleObstacle


class PotentialPlusEntropy:
    """∫℘V + λ∫℘ln℘ — minimised over densities by the Gibbs density ∝ exp(−V/λ) (closed form)."""
    name, weight = 'test', 1.0

    def __init__(self, grid, V, lam):
        self.grid, self.V, self.lam = grid, V, lam

    def value_and_grad(self, k, p, u):
        a = self.grid.cell_area
        logp = np.log(np.maximum(p, 1e-300))
        value = float((p * self.V + self.lam * p * logp).sum() * a)
        return value, (self.V + self.lam * (logp + 1.0)) * a, np.zeros_like(u)


def test_matches_the_gibbs_density_and_keeps_obstacle_cells_empty():
    grid = Grid(0.0, 10.0, 0.0, 8.0, 20, 16, (CircleObstacle(np.array([3.0, 4.0]), 1.2),))
    xy = grid.centres()
    V = (0.3 * (xy[:, 0] - 6.0) ** 2 + 0.5 * (xy[:, 1] - 2.0) ** 2).reshape(grid.shape)
    p0 = np.where(grid.obstacle_mask(), 0.0, 1.0)
    p0 /= grid.integrate(p0)
    problem = DOCProblem(grid, np.array([0.0, 1.0]), p0, [PotentialPlusEntropy(grid, V, 2.0)], max_speed=1.0)
    result = static_goal_density(problem)
    gibbs = np.where(grid.obstacle_mask(), 0.0, np.exp(-V / 2.0))
    gibbs /= gibbs.sum() * grid.cell_area
    assert result.success
    assert np.abs(result.density - gibbs).max() < 1e-4 * gibbs.max()
    assert grid.integrate(result.density) == pytest.approx(1.0, abs=1e-12)
    assert np.all(result.density[grid.obstacle_mask()] == 0.0)
    assert result.value < result.initial_value


def test_coverage_goal_sits_where_the_targets_end():
    """ch8_coverage: the optimum of L(T_f) is centred on the targets' final positions, which a direct
    Monte Carlo of the seed's target model gives (x_T0 ~ (8.18), θ ~ U[0, 0.52], 0.2 km/h for 15 h)."""
    scenario = load_named_scenario('ch8_coverage')
    arrays, summary = scenario_static_goal(scenario, max_iter=150)
    assert summary['L_final_frame'] < summary['L_uniform'] - 0.5      # coverage of the final positions
    rng = np.random.default_rng(0)
    n = 200_000
    means = np.array([[2.0, 2.0], [3.0, 4.0]])
    origins = means[rng.integers(0, 2, n)] + rng.standard_normal((n, 2))
    theta = rng.uniform(0.0, 0.52, n)
    final = origins + 3.0 * np.column_stack([np.cos(theta), np.sin(theta)])
    final = final[(origins >= 0).all(1) & (origins <= 16).all(1)]        # targets start inside W
    w = arrays['density'] / arrays['density'].sum()
    xx, yy = np.meshgrid(arrays['x'] / 1000.0, arrays['y'] / 1000.0)
    centre = np.array([(w * xx).sum(), (w * yy).sum()])
    assert np.linalg.norm(centre - final.mean(0)) < 0.5, (centre, final.mean(0))


def _final_point_detections(densities, grid, n_sensors, k, r, track_length, n=20000, seed=0):
    """Monte Carlo of L at T_f for the 'remaining' window (only the targets' final points are left):
    per trial one target (origin ~ N((2, 2), 0.3 I) | W, θ ~ U[0, 0.52]) and N sensors from the
    density (cell ∝ mass, uniform inside it); detected when ≥ k sensors lie within r of the final
    point. The same draws for every density (common random numbers). Returns [(P, hits (n,))]."""
    rng = np.random.default_rng(seed)
    origins = rng.multivariate_normal([2.0, 2.0], 0.3 * np.eye(2), 3 * n)
    origins = origins[((origins >= grid.x_min) & (origins <= grid.x_max)).all(1)][:n]
    theta = rng.uniform(0.0, 0.52, n)
    end = origins + track_length * np.column_stack([np.cos(theta), np.sin(theta)])
    u, jx, jy = rng.random((3, n, n_sensors))
    out = []
    for p in densities:
        cdf = np.cumsum(p.ravel())
        cell = np.minimum(np.searchsorted(cdf / cdf[-1], u), cdf.size - 1)
        iy, ix = np.divmod(cell, grid.nx)
        sx, sy = grid.x_min + (ix + jx) * grid.dx, grid.y_min + (iy + jy) * grid.dy
        hits = ((sx - end[:, :1]) ** 2 + (sy - end[:, 1:]) ** 2 <= r ** 2).sum(1) >= k
        out.append((hits.mean(), hits))
    return out


def test_converges_and_its_optimum_beats_perturbed_densities_by_monte_carlo():
    """A small coverage problem (6 × 6 km, 10 sensors, k = 2, r = 0.5, 1 km tracks): scipy reports
    convergence well inside the cap, and a Monte Carlo of targets and sensors — not the optimiser's
    objective — confirms its value and that blending with uniform or shifting by a cell loses
    (measured 2026-12-16: P 0.599 vs 0.476 and 0.517, paired SE 0.003)."""
    grid = Grid(0.0, 6.0, 0.0, 6.0, 12, 12)
    times = np.array([0.0, 5.0])
    target = (np.array([1.0]), np.array([[2.0, 2.0]]), np.array([[[0.3, 0.0], [0.0, 0.3]]]))
    term = CoverageTerm(grid, times, TargetTracks(target, [[0.0, 0.52]], 0.2), Sensing(0.5, 2, 10))
    uniform = np.ones(grid.shape) / grid.integrate(np.ones(grid.shape))
    result = static_goal_density(DOCProblem(grid, times, uniform, [term], max_speed=1.0))
    assert result.success, result.message
    assert result.iterations == result.nit < MAX_ITER
    opt = result.density
    perturbed = [0.7 * opt + 0.3 * uniform, np.roll(opt, 1, axis=1), np.roll(opt, -1, axis=0)]
    (p_opt, hits_opt), *others = _final_point_detections([opt] + perturbed, grid, 10, 2, 0.5, 1.0)
    se = np.sqrt(p_opt * (1 - p_opt) / hits_opt.size)
    assert abs(p_opt - (-result.value)) < 4 * se + 0.005
    for p_other, hits in others:
        paired_se = np.std(hits_opt.astype(float) - hits) / np.sqrt(hits.size)
        assert p_opt - p_other > 4 * paired_se + 0.02, (p_opt, p_other)
    # small random perturbations inside the simplex lose too (the model, itself checked by Monte Carlo
    # in test_coverage.py)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = opt * np.exp(0.2 * rng.standard_normal(grid.shape))
        assert term.coverage.probability(1, q / grid.integrate(q)) < -result.value


def test_goal_density_files_carry_the_optimiser_status(tmp_path):
    scenario = load_named_scenario('ch8_coverage')
    path, summary = write_static_goal(scenario, tmp_path)
    assert summary['success'] and summary['iterations'] < MAX_ITER
    with np.load(path) as data:
        assert bool(data['success']) and int(data['iterations']) == summary['iterations']
        assert str(data['message']) == summary['message']
    import json
    assert json.loads((tmp_path / 'goal_density.json').read_text())['success'] is True


def test_sgd_on_coverage_needs_and_uses_a_goal_density(tmp_path):
    scenario = load_named_scenario('ch8_coverage')
    with pytest.raises(ValueError, match='goal_density'):
        swarm_setup(scenario, 'sgd')
    x = np.linspace(250.0, 15750.0, 32)
    density = np.zeros((32, 32))
    density[5, 20] = 1.0                                    # all goal mass in one cell
    path = save_goal_density(tmp_path / 'goal.npz', {'x': x, 'y': x, 'density': density})
    setup = swarm_setup(scenario, 'sgd', goal_density=load_goal_density(path))
    goals_km = setup.baseline.goals
    assert np.all(np.abs(goals_km[:, 0] - x[20] / 1000) <= 0.25 + 1e-9)
    assert np.all(np.abs(goals_km[:, 1] - x[5] / 1000) <= 0.25 + 1e-9)
    assert swarm_setup(scenario, 'uniform').baseline.goals is None     # static deployments need none


@pytest.mark.parametrize('bad', ['missing', 'negative', 'shape'])
def test_bad_goal_density_files_are_rejected_with_the_reason(tmp_path, bad):
    x = np.linspace(0.0, 1.0, 4)
    arrays = {'x': x, 'y': x, 'density': np.ones((4, 4))}
    if bad == 'missing':
        arrays.pop('density')
        np.savez(tmp_path / 'g.npz', **arrays)
    else:
        if bad == 'negative':
            arrays['density'][0, 0] = -1.0
        else:
            arrays['density'] = np.ones((3, 4))
        save_goal_density(tmp_path / 'g.npz', arrays)
    with pytest.raises(ValueError, match='g.npz'):
        load_goal_density(tmp_path / 'g.npz')
