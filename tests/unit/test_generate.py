"""Random scenarios (doc_swarm.generate, `doc-swarm generate`): valid, deterministic, inside the
documented distribution, obstacles clear of the start/goal mass, horizon long enough.

Geometry is re-checked independently here (ray-casting point-in-polygon, distance to densely
sampled polygon edges, numpy Gaussian sampling) rather than with doc_planner.obstacles.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from doc_msgs_py.scenario import load_scenario, parse_scenario
from doc_swarm import generate
from doc_swarm.cli import main

SEEDS = range(8)
CASES = [(kind, seed) for kind in generate.KINDS for seed in SEEDS]


@pytest.fixture(scope='module')
def scenarios():
    return {case: generate.generate_scenario(*case) for case in CASES}


def _inside(points, ob):
    if ob['type'] == 'circle':
        return np.linalg.norm(points - np.array(ob['center']), axis=1) < ob['radius']
    v = np.array(ob['points'], float)
    x, y = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), bool)
    for (x1, y1), (x2, y2) in zip(v, np.roll(v, -1, axis=0)):
        crosses = (y1 > y) != (y2 > y)
        inside ^= crosses & (x < x1 + (y - y1) * (x2 - x1) / np.where(y2 == y1, 1e-300, y2 - y1))
    return inside


def _distance(point, ob):
    """Unsigned distance from a point outside ``ob`` to it (edges sampled every ~1 m)."""
    if ob['type'] == 'circle':
        return np.linalg.norm(point - np.array(ob['center'])) - ob['radius']
    v = np.array(ob['points'], float)
    s = np.linspace(0.0, 1.0, 4001)[:, None]
    edges = np.concatenate([a + s * (b - a) for a, b in zip(v, np.roll(v, -1, axis=0))])
    return np.linalg.norm(edges - point, axis=1).min()


def _gmms(m):
    out = [m['initial']['gmm']]
    out.append(m['goal']['gmm'] if 'goal' in m else m['objective']['coverage']['target']['gmm'])
    return out


@pytest.mark.parametrize('case', CASES)
def test_valid_no_control_block_and_deterministic(case, scenarios):
    m = scenarios[case]
    s = parse_scenario(m)                         # strict schema: unknown keys would raise
    assert 'control' not in m and 'policy' not in m
    assert s.objective.type == case[0] and s.seed == case[1]
    assert generate.generate_scenario(*case) == m
    other = generate.generate_scenario(case[0], case[1] + 100)
    assert other != m


@pytest.mark.parametrize('case', CASES)
def test_inside_the_documented_distribution(case, scenarios):
    m = scenarios[case]
    kind = case[0]
    lx, ly = m['workspace']['x'][1], m['workspace']['y'][1]
    top = 20.0 if kind == 'navigation' else 14.0
    assert 8.0 <= lx <= top and 8.0 <= ly <= top
    assert 24 <= m['grid']['nx'] == m['grid']['ny'] <= 32
    a = m['agents']
    assert 20 <= a['count'] <= 60 and 0.5 <= a['speed'] <= 0.7 and 3.0 <= a['comm_radius'] <= 4.0
    assert a['model'] in ('unicycle', 'single_integrator')
    assert a['noise_sigma'] == 0.0 or a['model'] == 'single_integrator'
    assert 1 <= len(m['obstacles']) <= 4
    t = m['time']
    frames = t['horizon'] / t['plan_dt']
    assert abs(frames - round(frames)) < 1e-9 and t['horizon'] >= generate.MIN_HORIZON_H
    assert t['horizon'] / t['tick'] <= generate.MAX_TICKS + 1e-9 and t['control_dt'] <= generate.MAX_CONTROL_DT_H + 1e-12
    if kind == 'navigation':
        assert 2 <= len(m['initial']['gmm']) <= 3 and 2 <= len(m['goal']['gmm']) <= 3      # multimodal


@pytest.mark.parametrize('case', CASES)
def test_obstacles_inside_w_and_clear_of_start_and_goal_mass(case, scenarios):
    m = scenarios[case]
    lx, ly = m['workspace']['x'][1], m['workspace']['y'][1]
    rng = np.random.default_rng(0)
    for ob in m['obstacles']:
        pts = np.array(ob['points']) if ob['type'] == 'polygon' else \
            np.array(ob['center']) + ob['radius'] * np.array([[1, 0], [-1, 0], [0, 1], [0, -1]])
        assert (pts >= 0).all() and (pts[:, 0] <= lx).all() and (pts[:, 1] <= ly).all()
    for comps in _gmms(m):
        w = np.array([c['weight'] for c in comps])
        samples = []
        for c, n in zip(comps, rng.multinomial(20000, w / w.sum())):
            cov = np.array(c['cov'])
            samples.append(rng.multivariate_normal(c['mean'], cov, size=n))
            sigma = math.sqrt(np.linalg.eigvalsh(cov).max())
            for ob in m['obstacles']:
                mean = np.array(c['mean'])
                assert not _inside(mean[None], ob)[0]
                assert _distance(mean, ob) > 2.0 * sigma - 1e-3
        pts = np.concatenate(samples)
        blocked = np.zeros(len(pts), bool)
        for ob in m['obstacles']:
            blocked |= _inside(pts, ob)
        assert blocked.mean() < 0.01                 # generator bound 0.5 % on its own 4000 samples


@pytest.mark.parametrize('case', CASES)
def test_horizon_covers_the_travel(case, scenarios):
    """The horizon leaves MARGIN × the travel time of the straight-line distance (a lower bound of the
    geodesic one) from the farthest start mean to the farthest goal mean (or the target origins)."""
    m = scenarios[case]
    starts = np.array([c['mean'] for c in m['initial']['gmm']])
    goals = np.array([c['mean'] for c in _gmms(m)[1]])
    if case[0] == 'navigation':
        euclid = np.linalg.norm(starts[:, None] - goals[None], axis=-1).max()
    else:
        euclid = np.linalg.norm(starts[:, None] - goals[None], axis=-1).min(axis=1).max() - 3.0
    assert m['time']['horizon'] >= generate.MARGIN * max(euclid, 0.0) / m['agents']['speed']
    assert generate.reach_distance(m) >= max(euclid, 0.0) - 1.5       # geodesic ≥ Euclidean, mass levels aside


def _two_room_mapping(gap: bool) -> dict:
    """A 10 × 10 km box, start on the left, goal on the right, a wall x ∈ [4.5, 5.5] with or without
    a gap at the top (y ∈ [8.5, 10])."""
    top = 8.5 if gap else 10.0
    return {
        'name': 'rooms', 'units': {'length': 'km', 'time': 'h'}, 'workspace': {'x': [0, 10], 'y': [0, 10]},
        'grid': {'nx': 40, 'ny': 40}, 'time': {'horizon': 10.0, 'plan_dt': 1.0, 'control_dt': 0.01, 'tick': 0.1},
        'obstacles': [{'type': 'polygon', 'points': [[4.5, 0.0], [5.5, 0.0], [5.5, top], [4.5, top]]}],
        'agents': {'count': 20, 'speed': 0.5, 'comm_radius': 3.0, 'kde_bandwidth': 0.5},
        'initial': {'gmm': [{'weight': 1.0, 'mean': [2.0, 2.0], 'cov': [[0.1, 0.0], [0.0, 0.1]]}]},
        'goal': {'gmm': [{'weight': 1.0, 'mean': [8.0, 2.0], 'cov': [[0.1, 0.0], [0.0, 0.1]]}]},
        'objective': {'type': 'navigation'},
    }


def test_reach_distance_goes_round_a_wall_and_is_inf_when_blocked():
    d = generate.reach_distance(_two_room_mapping(gap=True))
    # the path must climb to y ≈ 9 and come back down: ≥ 2 × hypot(3, 7) − the masses' radii (~0.8 km each)
    assert d > 2 * math.hypot(3.0, 7.0) - 2.0
    assert d < 2 * math.hypot(3.0, 7.0) + 2.0
    assert math.isinf(generate.reach_distance(_two_room_mapping(gap=False)))


def test_cli_writes_the_generated_file(tmp_path):
    out = tmp_path / 'nav.yaml'
    assert main(['generate', '--kind', 'navigation', '--seed', '3', '--out', str(out)]) == 0
    assert yaml.safe_load(out.read_text()) == generate.generate_scenario('navigation', 3)
    assert load_scenario(out).name == 'generated_navigation_3'
    with pytest.raises(SystemExit):
        main(['generate', '--kind', 'navigation', '--seed', '-1', '--out', str(out)])
