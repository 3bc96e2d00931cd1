"""Scenario loading: unit conversion to SI and one-line errors that name the offending key."""
import copy
import subprocess
import sys

import numpy as np
import pytest
import yaml

from doc_msgs_py.scenario import ScenarioError, load_scenario, parse_scenario

BASE = {
    'name': 'unit',
    'units': {'length': 'km', 'time': 'h'},
    'workspace': {'x': [0, 16], 'y': [0, 16]},
    'grid': {'nx': 30, 'ny': 30},
    'time': {'horizon': 15.0, 'plan_dt': 1.0, 'control_dt': 0.000833, 'tick': 0.0167},
    'obstacles': [{'type': 'polygon', 'points': [[6, 6], [9, 6], [9, 9], [6, 9]]},
                  {'type': 'circle', 'center': [12, 4], 'radius': 1.5}],
    'agents': {'count': 100, 'model': 'unicycle', 'speed': 0.5, 'max_turn_rate': 0.52,
               'comm_radius': 4.0, 'kde_bandwidth': 0.5, 'lookahead': 0.05},
    'initial': {'gmm': [{'weight': 1.0, 'mean': [3, 12], 'cov': [[1, 0], [0, 1]]}]},
    'objective': {'type': 'coverage', 'weights': {'coverage': 1, 'energy': 0.1},
                  'coverage': {'k': 2, 'sensor_range': 0.55, 'target_speed': 0.2, 'targets_mc': 1000,
                               'heading': {'intervals': [[0.0, 0.52]]},
                               'target': {'gmm': [
                                   {'weight': 0.5, 'mean': [2, 2], 'cov': [[1, 0], [0, 1]]},
                                   {'weight': 0.5, 'mean': [3, 4], 'cov': [[1, 0], [0, 1]]}]}}},
    'planner': {'method': 'indirect', 'components': 6, 'max_iter': 200},
    'seed': 1,
}


def with_change(path, value):
    data = copy.deepcopy(BASE)
    keys = path.split('.')
    target = data
    for k in keys[:-1]:
        target = target[int(k)] if isinstance(target, list) else target.setdefault(k, {})
    last = keys[-1]
    if value is DELETE:
        del target[last]
    elif isinstance(target, list):
        target[int(last)] = value
    else:
        target[last] = value
    return data


DELETE = object()


def test_valid_scenario_converts_to_si():
    s = parse_scenario(copy.deepcopy(BASE))
    assert s.workspace == (0.0, 16000.0, 0.0, 16000.0)
    assert s.time.horizon == pytest.approx(15 * 3600)
    assert s.time.control_dt == pytest.approx(3.0, rel=1e-3)     # the paper's 3 s step
    assert s.time.frames == 16
    assert s.agents.speed == pytest.approx(0.5 * 1000 / 3600)
    assert s.agents.max_turn_rate == 0.52                         # rad/s is never converted
    assert s.objective.coverage.sensor_range == pytest.approx(550.0)
    assert s.objective.coverage.target.covs[0] == pytest.approx(np.eye(2) * 1e6)
    assert s.obstacles[1].radius == pytest.approx(1500.0)
    assert s.units.length == 1000.0 and s.units.time == 3600.0


@pytest.mark.parametrize('path, value, key, words', [
    ('agents.count', -3, 'agents.count', 'must be a positive integer, got -3'),
    ('agents.count', 2.5, 'agents.count', 'positive integer'),
    ('agents.speed', 'fast', 'agents.speed', 'finite number'),
    ('agents.model', 'bicycle', 'agents.model', 'must be one of'),
    ('agents.comm_radius', 0, 'agents.comm_radius', 'positive'),
    ('agents.comm_radius', DELETE, 'agents.comm_radius', 'is required'),
    ('workspace.x', [5, 1], 'workspace.x', 'low < high'),
    ('grid.nx', 0, 'grid.nx', 'positive integer'),
    ('grid.ny', 100000, 'grid.ny', 'at most'),
    ('time.plan_dt', 0.7, 'time.plan_dt', 'whole frames'),
    ('time.control_dt', 1.0, 'time.control_dt', 'must not exceed time.tick'),
    ('time.horizon', float('nan'), 'time.horizon', 'finite number'),
    ('units.length', 'mile', 'units.length', 'must be one of'),
    ('initial.gmm.0.cov', [[1, 2], [2, 1]], 'initial.gmm[0].cov', 'positive definite'),
    ('initial.gmm.0.cov', [[1, 0.5], [0.2, 1]], 'initial.gmm[0].cov', 'symmetric'),
    ('initial.gmm.0.weight', -1.0, 'initial.gmm[0].weight', 'non-negative'),
    ('initial.gmm.0.mean', [30, 3], 'initial.gmm[0].mean', 'inside the workspace'),
    ('initial.gmm', [], 'initial.gmm', 'non-empty'),
    ('obstacles.0.points', [[0, 0], [1, 1], [2, 2]], 'obstacles[0].points', 'degenerate'),
    ('obstacles.0.points', [[0, 0], [1, 1]], 'obstacles[0].points', 'at least 3 points'),
    ('obstacles.1.radius', -1, 'obstacles[1].radius', 'positive'),
    ('obstacles.1.type', 'star', 'obstacles[1].type', 'must be one of'),
    ('objective.type', 'dance', 'objective.type', 'must be one of'),
    ('objective.weights', {'kl': -1}, 'objective.weights.kl', 'non-negative'),
    ('objective.weights', {'speed': 1}, 'objective.weights.speed', 'unknown key'),
    ('objective.coverage.k', 0, 'objective.coverage.k', 'positive integer'),
    ('objective.coverage.heading', {'intervals': [[1.0, 0.5]]}, 'objective.coverage.heading.intervals[0]',
     'low < high'),
    ('planner.method', 'magic', 'planner.method', 'must be one of'),
    ('control.feedforward', 'yes', 'control.feedforward', 'true or false'),
    ('control.feedback_gain', -0.5, 'control.feedback_gain', 'non-negative'),
    ('seed', -4, 'seed', 'non-negative integer'),
    ('name', '', 'name', 'non-empty string'),
    ('obstacles.0.points', [[6, 6], [19, 6], [9, 9]], 'obstacles[0].points', 'inside the workspace'),
    ('obstacles.1.center', [-1, 4], 'obstacles[1].center', 'inside the workspace'),
    ('initial.gmm.0.mean', [7.5, 7.5], 'initial.gmm[0].mean', 'lies inside obstacles[0]'),
    ('initial.gmm.0.mean', [12.5, 4.5], 'initial.gmm[0].mean', 'lies inside obstacles[1]'),
    ('control.law', 'fancy', 'control.law', 'must be one of'),
    ('baselines.grid_components', 0, 'baselines.grid_components', 'positive integer'),
])
def test_invalid_scenario_names_the_key(path, value, key, words):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(with_change(path, value))
    assert err.value.key == key
    assert str(err.value).startswith(f'{key}: ')
    assert words in str(err.value)
    assert '\n' not in str(err.value)


def test_weights_must_sum_to_one():
    data = with_change('initial.gmm.0.weight', 0.8)
    with pytest.raises(ScenarioError, match=r'^initial\.gmm: weights must sum to 1, got 0\.8$'):
        parse_scenario(data)


def test_navigation_requires_goal():
    data = with_change('objective', {'type': 'navigation', 'weights': {'kl': 1}})
    with pytest.raises(ScenarioError, match=r'^goal: is required'):
        parse_scenario(data)


def test_bad_yaml_and_missing_file(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: [unclosed\n')
    with pytest.raises(ScenarioError, match=r'not valid YAML at line'):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match=r'cannot read'):
        load_scenario(tmp_path / 'absent.yaml')


def test_cli_exits_2_on_invalid_scenario(tmp_path):
    path = tmp_path / 'invalid.yaml'
    path.write_text(yaml.safe_dump(with_change('agents.count', -3)))
    result = subprocess.run([sys.executable, '-m', 'doc_swarm.cli', 'validate', str(path)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        'doc-swarm: invalid scenario: agents.count: must be a positive integer, got -3']


def test_shipped_scenarios_are_valid():
    from pathlib import Path
    for path in sorted((Path(__file__).parents[2] / 'scenarios').glob('*.yaml')):
        load_scenario(path)


@pytest.mark.parametrize('path, key, hint', [
    ('control.feedforwrd', 'control.feedforwrd', 'did you mean control.feedforward?'),
    ('agents.comm_raduis', 'agents.comm_raduis', 'did you mean agents.comm_radius?'),
    ('polcy', 'polcy', 'did you mean policy?'),
    ('comm_radius', 'comm_radius', 'it belongs in agents.comm_radius'),
    ('initial.gmm.0.covariance', 'initial.gmm[0].covariance', 'did you mean initial.gmm[0].cov?'),
    ('obstacles.1.centre', 'obstacles[1].centre', 'did you mean obstacles[1].center?'),
    ('objective.coverage.sensor_rnage', 'objective.coverage.sensor_rnage',
     'did you mean objective.coverage.sensor_range?'),
    ('objective.coverage.target.gmm.1.wieght', 'objective.coverage.target.gmm[1].wieght',
     'did you mean objective.coverage.target.gmm[1].weight?'),
    ('planner.max_iters', 'planner.max_iters', 'did you mean planner.max_iter?'),
    ('time.horizont', 'time.horizont', 'did you mean time.horizon?'),
    ('sim.stale', 'sim.stale', 'did you mean sim.stale_timeout?'),
    ('workspace.z', 'workspace.z', 'valid: x, y'),
    ('baselines.grid', 'baselines.grid', 'did you mean baselines.grid_components?'),
])
def test_unknown_keys_are_rejected_with_the_nearest_valid_key(path, key, hint):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(with_change(path, 1))
    assert err.value.key == key
    assert str(err.value) == f'{key}: unknown key ({hint})' or str(err.value) == f'{key}: unknown key here ({hint})'


def test_cli_names_a_typo_and_exits_2(tmp_path):
    path = tmp_path / 'typo.yaml'
    path.write_text(yaml.safe_dump(with_change('control.feedforwrd', False)))
    result = subprocess.run([sys.executable, '-m', 'doc_swarm.cli', 'validate', str(path)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr.strip() == ('doc-swarm: invalid scenario: control.feedforwrd: unknown key '
                                     '(did you mean control.feedforward?)')


def test_omitted_weights_take_the_seeds_and_zero_stays_zero():
    s = parse_scenario(with_change('objective.weights', DELETE))     # coverage: seed 8.3
    assert s.objective.weights == {'kl': 0.0, 'coverage': 1.0, 'obstacle': 0.02, 'energy': 0.1, 'formation': 0.0}
    s = parse_scenario(with_change('objective.weights', {'coverage': 0, 'energy': 0}))
    assert s.objective.weights['coverage'] == 0.0 and s.objective.weights['energy'] == 0.0
    nav = with_change('objective', {'type': 'navigation'})
    nav['goal'] = {'gmm': [{'weight': 1.0, 'mean': [12, 12], 'cov': [[1, 0], [0, 1]]}]}
    s = parse_scenario(nav)                                            # navigation: seed 7.2.1
    assert s.objective.weights == {'kl': 20.0, 'coverage': 0.0, 'obstacle': 0.1, 'energy': 1.0, 'formation': 0.0}


def test_control_defaults_follow_the_plan_and_law_paper_is_the_printed_law():
    s = parse_scenario(copy.deepcopy(BASE))                            # no control block
    c = s.control
    assert (c.law, c.attraction, c.support_pull, c.feedforward, c.feedback_gain) == \
        ('doc', 'functional', 1.0, True, 0.25)
    c = parse_scenario(with_change('control', {'law': 'paper'})).control
    assert (c.law, c.attraction, c.support_pull, c.feedforward) == ('paper', 'pointwise', 0.0, False)
    c = parse_scenario(with_change('control', {'law': 'paper', 'feedforward': True})).control
    assert c.attraction == 'pointwise' and c.feedforward is True      # an explicit key beats the law
    with pytest.raises(ScenarioError, match=r'^control\.law: must be one of doc, paper'):
        parse_scenario(with_change('control', {'law': 'fancy'}))


def test_formation_needs_the_direct_method_and_an_edge():
    data = with_change('objective.weights', {'coverage': 1, 'formation': 5})
    with pytest.raises(ScenarioError, match=r'^objective\.formation: is required'):
        parse_scenario(data)
    data['objective']['formation'] = {'edge': 2.0}
    with pytest.raises(ScenarioError, match=r'^planner\.method: indirect cannot optimise the formation term'):
        parse_scenario(data)
    data['planner']['method'] = 'direct'
    assert parse_scenario(data).objective.formation_edge == pytest.approx(2000.0)
    data['objective']['weights']['formation'] = 0                  # zero stays zero, and needs no method
    data['planner']['method'] = 'indirect'
    assert parse_scenario(data).objective.weights['formation'] == 0.0


def test_baseline_component_counts():
    assert parse_scenario(copy.deepcopy(BASE)).baselines.grid_components == 16
    s = parse_scenario(with_change('baselines', {'grid_components': 17, 'random_components': 20}))
    assert (s.baselines.grid_components, s.baselines.random_components) == (17, 20)
    with pytest.raises(ScenarioError, match=r'^baselines\.random_components: must be a positive integer'):
        parse_scenario(with_change('baselines', {'random_components': 0}))


def test_a_concave_polygon_does_not_contain_its_notch():
    # An L-shaped obstacle: its bounding box contains (7.5, 7.5), the shape does not.
    data = with_change('obstacles.0.points', [[6, 6], [9, 6], [9, 7], [7, 7], [7, 9], [6, 9]])
    data['initial']['gmm'][0]['mean'] = [8.0, 8.0]
    assert parse_scenario(data).initial.means[0] == pytest.approx([8000.0, 8000.0])
    data['initial']['gmm'][0]['mean'] = [6.5, 8.5]
    with pytest.raises(ScenarioError, match=r'^initial\.gmm\[0\]\.mean: lies inside obstacles\[0\]$'):
        parse_scenario(data)


def test_planner_starts():
    s = parse_scenario(copy.deepcopy(BASE))
    assert s.planner.starts is None and s.planner.start_iterations is None        # the objective's default
    s = parse_scenario(with_change('planner.starts', ['zero', 'target_path']))
    assert s.planner.starts == ('zero', 'target_path')
    with pytest.raises(ScenarioError, match=r'^planner\.starts\[1\]: must be one of zero, static_goal, target_path'):
        parse_scenario(with_change('planner.starts', ['zero', 'random']))
    nav = with_change('objective', {'type': 'navigation'})
    nav['goal'] = {'gmm': [{'weight': 1.0, 'mean': [12, 12], 'cov': [[1, 0], [0, 1]]}]}
    nav['planner']['starts'] = ['target_path']
    with pytest.raises(ScenarioError, match=r'^planner\.starts\[0\]: target_path needs a coverage objective'):
        parse_scenario(nav)
