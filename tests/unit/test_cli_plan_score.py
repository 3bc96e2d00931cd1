"""`doc-swarm plan` writes plan.npz and plan.json (README "Other commands"); `doc-swarm score` scores given positions."""
import json
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import write_scenario


def _cli(*args, timeout=600):
    return subprocess.run([sys.executable, '-m', 'doc_swarm.cli', *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.fixture(scope='module')
def small_plan(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('plan')
    scenario = write_scenario(tmp, **{'grid.nx': 12, 'grid.ny': 12, 'time.horizon': 4.0, 'time.plan_dt': 1.0,
                                      'planner.max_iter': 40})
    result = _cli('plan', str(scenario), '--out', str(tmp / 'out'))
    assert result.returncode == 0, result.stderr
    return scenario, tmp / 'out', result.stdout


def test_plan_files_follow_the_contract(small_plan):
    scenario, out, stdout = small_plan
    with np.load(out / 'plan.npz') as plan:
        assert sorted(plan.files) == sorted(['t', 'x', 'y', 'density', 'velocity', 'obstacle_mask'])
        t, x, y, density, velocity, mask = (plan[k] for k in ('t', 'x', 'y', 'density', 'velocity', 'obstacle_mask'))
    assert t.tolist() == pytest.approx([0, 3600, 7200, 10800, 14400])          # s
    assert x[0] == pytest.approx(10_000 / 24) and x.shape == (12,) and y.shape == (12,)   # m, cell centres
    assert density.shape == (5, 12, 12) and velocity.shape == (4, 2, 12, 12)
    cell = (x[1] - x[0]) * (y[1] - y[0])
    assert (density.sum(axis=(1, 2)) * cell) == pytest.approx(np.ones(5), abs=1e-9)
    assert np.all(density[:, mask] == 0) and mask.dtype == bool and mask.any()
    assert np.hypot(velocity[:, 0], velocity[:, 1]).max() <= 1000 / 3600 * 1.01   # 1 km/h in m/s
    summary = json.loads((out / 'plan.json').read_text())
    for key in ('J', 'cost_terms', 'iterations', 'grad_norm', 'runtime_s', 'peak_memory_mb', 'method'):
        assert key in summary
    assert sum(summary['cost_terms'].values()) == pytest.approx(summary['J'])
    assert summary['J'] < summary['J_initial']
    assert 'J = ' in stdout and 'wrote' in stdout


def test_score_static_and_series(tmp_path, small_plan):
    scenario = small_plan[0]
    rng = np.random.default_rng(0)
    near_goal = rng.normal([8000, 8000], 600, size=(24, 2))
    far = rng.normal([2000, 2000], 600, size=(24, 2))
    scores = {}
    for name, pos in (('near', near_goal), ('far', far)):
        np.save(tmp_path / f'{name}.npy', pos)
        result = _cli('score', str(scenario), '--positions', str(tmp_path / f'{name}.npy'),
                      '--out', str(tmp_path / f'{name}.json'))
        assert result.returncode == 0, result.stderr
        scores[name] = json.loads((tmp_path / f'{name}.json').read_text())
    assert scores['near']['kl_goal'] < scores['far']['kl_goal']
    assert scores['near']['agents'] == 24
    series = np.linspace(far, near_goal, 9)
    np.save(tmp_path / 'series.npy', series)
    result = _cli('score', str(scenario), '--positions', str(tmp_path / 'series.npy'))
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)['kl_goal'] == pytest.approx(scores['near']['kl_goal'], rel=1e-6)
    np.save(tmp_path / 'bad.npy', np.zeros((3, 3)))
    bad = _cli('score', str(scenario), '--positions', str(tmp_path / 'bad.npy'))
    assert bad.returncode == 1 and 'positions' in bad.stderr


def test_score_recounts_a_recorded_trajectory(tmp_path):
    """Static sensors: recounting a trajectory (any sampling) gives the detections of --positions."""
    rng = np.random.default_rng(3)
    sensors = rng.uniform(1000.0, 7000.0, size=(40, 2))
    np.save(tmp_path / 'static.npy', sensors)
    t = np.linspace(0.0, 54_000.0, 7)
    np.savez(tmp_path / 'trajectory.npz', t=t, positions=np.repeat(sensors[None], t.size, axis=0))
    static = _cli('score', 'ch8_coverage', '--positions', str(tmp_path / 'static.npy'))
    recount = _cli('score', 'ch8_coverage', '--trajectory', str(tmp_path / 'trajectory.npz'))
    assert static.returncode == 0 and recount.returncode == 0, static.stderr + recount.stderr
    detections = json.loads(static.stdout)['track_detections']
    assert detections > 50
    assert json.loads(recount.stdout)['track_detections'] == detections
    both = _cli('score', 'ch8_coverage', '--trajectory', str(tmp_path / 'trajectory.npz'),
                '--positions', str(tmp_path / 'static.npy'))
    assert both.returncode == 2


def test_plan_static_goal_writes_a_loadable_goal_density(tmp_path):
    from doc_planner.static_goal import load_goal_density
    result = _cli('plan', 'ch8_coverage', '--static-goal', '--out', str(tmp_path))
    assert result.returncode == 0, result.stderr
    x, y, density = load_goal_density(tmp_path / 'goal_density.npz')
    assert density.shape == (y.size, x.size) and (tmp_path / 'goal_density.json').exists()
    cell = (x[1] - x[0]) * (y[1] - y[0])
    assert density.sum() * cell == pytest.approx(1.0, abs=1e-9)           # a density in 1/m²
    navigation = _cli('plan', 'quickstart', '--static-goal', '--out', str(tmp_path / 'nav'))
    assert navigation.returncode == 2 and 'coverage' in navigation.stderr


def test_direct_plan_is_the_fv_propagation_of_its_velocity_and_says_it_stopped_early(tmp_path):
    """plan.npz of a direct plan: every frame is what (6.4) makes of ℘0 under the published velocity,
    propagated here in SI with fv.py's public step; plan.json says it stopped at max_iter = 2."""
    from doc_msgs_py.scenario import load_scenario
    from doc_planner import fv
    from doc_planner.currents import current_velocity
    from doc_planner.grid import Grid
    scenario_file = write_scenario(tmp_path, 'ch7_currents', **{
        'grid.nx': 14, 'grid.ny': 11, 'time.horizon': 4.0, 'planner.max_iter': 2, 'planner.components': 2})
    result = _cli('plan', str(scenario_file), '--method', 'direct', '--out', str(tmp_path / 'out'))
    assert result.returncode == 0, result.stderr
    assert 'WARNING: stopped at the iteration limit (2)' in result.stdout
    summary = json.loads((tmp_path / 'out' / 'plan.json').read_text())
    assert summary['stopped_at_iteration_limit'] is True and summary['feasible'] is True
    assert len(summary['fv_mismatch']) == 4 and summary['fv_mismatch_max'] == max(summary['fv_mismatch']) > 0
    assert summary['fv_residual_max'] <= 1e-9 and 'J_gmm' in summary
    with np.load(tmp_path / 'out' / 'plan.npz') as plan:
        t, x, y, density, velocity, mask = (plan[k] for k in ('t', 'x', 'y', 'density', 'velocity', 'obstacle_mask'))
    scenario = load_scenario(scenario_file)
    dx, dy = x[1] - x[0], y[1] - y[0]
    grid = Grid(x[0] - dx / 2, x[-1] + dx / 2, y[0] - dy / 2, y[-1] + dy / 2, x.size, y.size)
    xx, yy = np.meshgrid(x, y)
    currents = current_velocity(np.column_stack([xx.ravel(), yy.ravel()]), scenario.currents).T.reshape(2, *mask.shape)
    diffusion = 0.5 * scenario.agents.noise_sigma ** 2                                  # m²/s
    top = scenario.agents.speed + np.abs(currents).reshape(2, -1).max(axis=1)          # m/s per axis
    layout = fv.FaceLayout.from_grid(grid, blocked=mask)
    rate = fv.outflow_rate_bound(dx, dy, top[0], top[1], diffusion)
    q = density[0].ravel()
    for k in range(t.size - 1):
        n = fv.substep_count(rate, t[k + 1] - t[k])
        step = fv.step_matrix(fv.transport_operator(layout, velocity[k] + currents, diffusion), (t[k + 1] - t[k]) / n)
        q = fv.advance(q, step, n)
        assert np.abs(q - density[k + 1].ravel()).sum() * dx * dy <= 1e-9, k
        assert density[k + 1].sum() * dx * dy == pytest.approx(1.0, abs=1e-12)
    assert np.hypot(velocity[:, 0], velocity[:, 1]).max() <= scenario.agents.speed * (1 + 1e-9)
