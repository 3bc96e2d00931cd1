"""The in-process runner (doc_swarm.inprocess): the nodes' code without the graph.

Checked against independent computations: KL(℘̂(T)‖g) recomputed with numpy from the runner's own
final positions (Gaussian KDE on the cell centres, obstacle cells emptied, renormalised; g from the
GMM formula), the sim_clock's tick times, and the seeded initial poses every agent node computes.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from doc_swarm.inprocess import make_plan, run_scenario
from doc_agents.swarm_setup import swarm_setup
from doc_msgs_py.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
H = 3600.0


@pytest.fixture(scope='module')
def short_quickstart():
    """quickstart over 3 h (6 plan frames), 6-min ticks of 10 control steps, 30 planner iterations."""
    s = load_scenario(ROOT / 'scenarios' / 'quickstart.yaml')
    time = dataclasses.replace(s.time, horizon=3 * H, tick=0.1 * H, control_dt=0.01 * H)
    return dataclasses.replace(s, time=time, planner=dataclasses.replace(s.planner, max_iter=30))


@pytest.fixture(scope='module')
def doc_result(short_quickstart):
    return run_scenario(short_quickstart, 'doc')


def _gaussian_2d(points, mean, cov):
    d = points - mean
    inv = np.linalg.inv(cov)
    return np.exp(-0.5 * np.einsum('ni,ij,nj->n', d, inv, d)) / (2 * np.pi * np.sqrt(np.linalg.det(cov)))


def _inside_polygon(points, vertices):
    """Even-odd ray casting."""
    x, y = points[:, 0], points[:, 1]
    inside = np.zeros(len(points), bool)
    for (x1, y1), (x2, y2) in zip(vertices, np.roll(vertices, -1, axis=0)):
        crosses = (y1 > y) != (y2 > y)
        x_at = x1 + (y - y1) * (x2 - x1) / np.where(y2 == y1, 1e-300, y2 - y1)
        inside ^= crosses & (x < x_at)
    return inside


def independent_kl_bits(s, positions_m) -> float:
    """KL(℘̂‖g) in bits from scratch: scenario units, KDE with H = h²I on the cell centres, obstacle
    cells (centre inside a polygon) emptied, both densities renormalised, floor 1e-20·max g."""
    L = s.units.length
    x0, x1, y0, y1 = (v / L for v in s.workspace)
    dx, dy = (x1 - x0) / s.nx, (y1 - y0) / s.ny
    xx, yy = np.meshgrid(x0 + (np.arange(s.nx) + 0.5) * dx, y0 + (np.arange(s.ny) + 0.5) * dy)
    cells = np.column_stack([xx.ravel(), yy.ravel()])
    blocked = np.zeros(len(cells), bool)
    for ob in s.obstacles:
        blocked |= _inside_polygon(cells, ob.points / L)
    h = s.agents.kde_bandwidth / L
    pos = positions_m / L
    d2 = ((cells[:, None, :] - pos[None, :, :]) ** 2).sum(-1)
    p = np.exp(-0.5 * d2 / h ** 2).sum(1)
    g = sum(w * _gaussian_2d(cells, m / L, c / L ** 2)
            for w, m, c in zip(s.goal.weights, s.goal.means, s.goal.covs))
    p[blocked], g[blocked] = 0.0, 0.0
    p, g = p / (p.sum() * dx * dy), g / (g.sum() * dx * dy)
    eps = 1e-20 * g.max()
    return float((p * np.log2((p + eps) / (g + eps))).sum() * dx * dy)


def test_doc_lowers_kl_by_a_margin(doc_result):
    r = doc_result.report
    assert r['policy'] == 'doc' and r['method'] == 'indirect'
    assert r['kl_goal_final'] < 0.8 * r['kl_goal_initial']
    assert r['obstacle_violations'] == 0
    assert doc_result.plan_wall_s > 0 and doc_result.plan_summary['iterations'] <= 30


def test_kl_final_matches_an_independent_computation(short_quickstart, doc_result):
    final = doc_result.positions[-1]
    assert doc_result.report['kl_goal_final'] == pytest.approx(independent_kl_bits(short_quickstart, final), rel=1e-9)
    first = doc_result.positions[0]
    assert doc_result.report['kl_goal_initial'] == pytest.approx(independent_kl_bits(short_quickstart, first), rel=1e-9)


def test_ticks_and_start_poses_are_the_nodes(short_quickstart, doc_result):
    """sim_clock times k·tick up to the horizon; t = 0 at the seeded initial poses of swarm_setup."""
    assert np.allclose(doc_result.times, np.arange(31) * 0.1 * H)
    setup = swarm_setup(short_quickstart, 'doc')
    L = short_quickstart.units.length
    assert np.allclose(doc_result.positions[0], setup.baseline.initial_poses[:, :2] * L)
    assert doc_result.positions.shape == (31, short_quickstart.agents.count, 2)
    moved = np.linalg.norm(doc_result.positions[-1] - doc_result.positions[0], axis=1)
    speed = short_quickstart.agents.speed
    assert (moved <= speed * 3 * H * (1 + 1e-9)).all() and np.median(moved) > 0.5 * speed * 3 * H


def test_plan_is_reused_and_baselines_plan_nothing(short_quickstart):
    s = dataclasses.replace(short_quickstart, agents=dataclasses.replace(short_quickstart.agents, count=10))
    plan = make_plan(s)
    a = run_scenario(s, 'doc', plan=plan)
    b = run_scenario(s, 'doc', plan=plan)
    assert a.report['kl_goal_final'] == b.report['kl_goal_final']          # deterministic, same plan
    sgd = run_scenario(s, 'sgd', agents=6)
    assert sgd.report['policy'] == 'sgd' and sgd.report['method'] == 'none' and sgd.report['agents'] == 6
    assert sgd.plan_wall_s == 0.0 and sgd.positions.shape[1] == 6
    assert sgd.report['kl_plan_mean'] is None                                # no plan, as in the monitor
