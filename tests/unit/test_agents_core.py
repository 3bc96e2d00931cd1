"""AgentCore / SwarmSim behaviour: convergence into a plan, obstacle avoidance, baselines, batching.
Units here are km and h with a coarse control step (0.01 h) to keep the tests fast."""
from types import SimpleNamespace

import numpy as np
import pytest

from doc_agents.core import AgentConfig, AgentCore, SwarmSim, step_cores
from doc_planner.plan_field import PlanField
from doc_planner.obstacles import obstacle_distance

AXIS = np.linspace(0.125, 15.875, 64)
CFG = AgentConfig(speed=1.0, control_dt=0.01, bandwidth=0.5, lookahead=0.05)


def gaussian_plan(mean, sigma, version=0):
    xx, yy = np.meshgrid(AXIS, AXIS)
    d = np.exp(-((xx - mean[0]) ** 2 + (yy - mean[1]) ** 2) / (2 * sigma ** 2)) / (2 * np.pi * sigma ** 2)
    return PlanField(np.array([0.0, 100.0]), AXIS, AXIS, np.stack([d, d]), version=version)


def run(core, hours, dt=0.1):
    track = []
    for k in range(int(round(hours / dt))):
        core.step(k * dt, dt)
        track.append(core.pose)
    return np.array(track)


def test_single_agent_converges_into_a_point_mass_plan():
    sigma, goal = 0.4, np.array([9.0, 8.0])
    core = AgentCore(0, CFG, [4.0, 5.0, np.pi], plan=gaussian_plan(goal, sigma), rng=np.random.default_rng(0))
    track = run(core, 12.0)
    dist = np.linalg.norm(track[:, :2] - goal, axis=1)
    assert dist[0] > 5.0
    assert dist[-30:].max() < 2 * sigma          # stays inside the plan's support for the last 3 h
    # Distance travelled = speed × time: constant-speed unicycle (7.5).
    step = np.linalg.norm(np.diff(track[:, :2], axis=0), axis=1)
    assert np.all(step <= CFG.speed * 0.1 + 1e-9) and step[:20].mean() > 0.95 * CFG.speed * 0.1


@pytest.mark.parametrize('w_a', [1.0, 1e3])
def test_obstacle_repulsion_keeps_agent_out_of_a_polygon_it_heads_at(w_a):
    # The plan sits right behind a wall the agent faces; w_a = 1e3 makes the pull 1000× stronger.
    wall = SimpleNamespace(points=np.array([[6.0, 3.0], [7.0, 3.0], [7.0, 7.0], [6.0, 7.0]]))
    cfg = AgentConfig(speed=1.0, control_dt=0.01, bandwidth=0.5, lookahead=0.05, w_a=w_a)
    core = AgentCore(0, cfg, [3.0, 5.0, 0.0], plan=gaussian_plan([8.0, 5.0], 1.0), obstacles=(wall,),
                     rng=np.random.default_rng(0))
    track = run(core, 10.0, dt=0.05)
    rho, _ = obstacle_distance(track[:, :2], (wall,))
    assert rho.min() > 0.0
    assert rho.min() < cfg.influence_distance      # it drove into the repulsion zone, at the wall


def test_batched_step_equals_individual_steps():
    plan = gaussian_plan([8.0, 8.0], 1.5)
    disc = SimpleNamespace(center=np.array([7.0, 7.0]), radius=0.8)
    poses = np.random.default_rng(1).uniform(3, 12, (6, 3))

    def build():
        cores = [AgentCore(i, CFG, p, plan=plan, obstacles=(disc,), rng=np.random.default_rng(i))
                 for i, p in enumerate(poses)]
        for c in cores:                                      # uneven knowledge: padding is exercised
            for other in cores[: 2 + c.robot_id % 3]:
                c.gossip.kernels.merge(other.kernel_rows()[other.kernel_rows()[:, 0] == other.robot_id])
        return cores

    joint, alone = build(), build()
    for k in range(5):
        step_cores(joint, 0.1 * k, 0.1)
        for c in alone:
            c.step(0.1 * k, 0.1)
    for a, b in zip(joint, alone):
        np.testing.assert_allclose(a.pose, b.pose, atol=1e-12)
        np.testing.assert_allclose(a.kernel_rows(), b.kernel_rows(), atol=1e-12)


def test_waiting_for_plan_and_plan_versions():
    core = AgentCore(0, CFG, [3.0, 3.0, 0.0], rng=np.random.default_rng(0))
    assert core.status == 'waiting_for_plan'
    run(core, 0.5)
    np.testing.assert_array_equal(core.pose, [3.0, 3.0, 0.0])
    assert core.set_plan(gaussian_plan([8, 8], 1.0, version=2))
    assert not core.set_plan(gaussian_plan([1, 1], 1.0, version=1))      # older plan ignored
    assert core.plan.version == 2 and core.status == 'moving'
    run(core, 0.5)
    assert np.linalg.norm(core.pose[:2] - [3.0, 3.0]) > 0.4


def test_sgd_and_static_policies():
    disc = SimpleNamespace(center=np.array([5.0, 5.2]), radius=1.0)
    sgd = AgentConfig(speed=1.0, control_dt=0.01, policy='sgd')
    core = AgentCore(0, sgd, [2.0, 2.0, 0.0], goal=[8.0, 8.0], obstacles=(disc,), rng=np.random.default_rng(0))
    track = run(core, 10.0)
    assert np.linalg.norm(track[-1, :2] - [8.0, 8.0]) < 0.05
    assert obstacle_distance(track[:, :2], (disc,))[0].min() > 0.0
    placed = AgentCore(1, AgentConfig(policy='grid'), [4.0, 4.0, 1.0], moving=False, rng=np.random.default_rng(1))
    run(placed, 1.0)
    np.testing.assert_array_equal(placed.pose, [4.0, 4.0, 1.0])
    assert placed.status == 'static' and placed.kernel_rows()[0, 1] == pytest.approx(1.0)
    with pytest.raises(ValueError):
        AgentCore(2, sgd, [0, 0, 0])


def test_single_integrator_heads_straight_at_full_speed():
    cfg = AgentConfig(model='single_integrator', speed=2.0, control_dt=0.01, policy='assignment')
    core = AgentCore(0, cfg, [1.0, 1.0, 0.0], goal=[7.0, 9.0], rng=np.random.default_rng(0))
    track = run(core, 6.0)
    direction = np.array([6.0, 8.0]) / 10.0
    np.testing.assert_allclose(track[9, :2], [1.0, 1.0] + 2.0 * 1.0 * direction, atol=1e-9)
    assert np.linalg.norm(track[-1, :2] - [7.0, 9.0]) <= 2.0 * 0.01 + 1e-9
    np.testing.assert_allclose(core.kernel_rows()[0, 4], np.arctan2(8, 6), atol=1e-9)


def swarm_run(attraction, n, plan_speed, hours, seed=3, feedforward=False):
    """N gossiping DOC agents started on ℘* (as a DOC plan starts on ℘0), ℘* moving along the diagonal;
    its control field is that translation everywhere."""
    rng = np.random.default_rng(seed)
    times = np.arange(0.0, 9.0)
    means = np.column_stack([5.0 + plan_speed * times / np.sqrt(2)] * 2)
    velocity = np.full((times.size - 1, 2, AXIS.size, AXIS.size), plan_speed / np.sqrt(2))
    plan = PlanField(times, AXIS, AXIS, np.stack([gaussian_plan(m, 1.0).density[0] for m in means]),
                     velocity=velocity)
    cfg = AgentConfig(speed=1.0, control_dt=0.02, bandwidth=0.5, comm_radius=3.0, max_age=1.0,
                      attraction=attraction, feedforward=feedforward)
    start = np.column_stack([rng.normal(5.0, 1.0, (n, 2)), rng.uniform(-np.pi, np.pi, n)])
    sim = SwarmSim([AgentCore(i, cfg, p, plan=plan, rng=r) for i, (p, r) in enumerate(zip(start, rng.spawn(n)))],
                   rng)
    history = sim.run(0.0, hours, 0.1, record=True)
    t = 0.1 * np.arange(1, history.shape[0] + 1)
    target = np.column_stack([5.0 + plan_speed * np.minimum(t, 8.0) / np.sqrt(2)] * 2)
    gap = np.linalg.norm(history.mean(axis=1) - target, axis=1)
    spread = np.linalg.norm(history[-1] - history[-1].mean(axis=0), axis=1).mean()
    return sim, gap, spread


def test_swarm_gossips_and_follows_a_moving_plan():
    sim, gap_pointwise, _ = swarm_run('pointwise', 20, 0.5, 8.0)
    assert all(len(c.kernel_rows()) == 20 for c in sim.cores)       # gossip kept everyone informed
    _, gap_functional, _ = swarm_run('functional', 20, 0.5, 8.0)
    # ℘* travels 4 km: the paper's law follows with a lag (measured 1.26 km here), the functional
    # attraction closer (0.78 km).
    assert gap_pointwise.max() < 2.0 and gap_functional.max() < 1.0
    assert gap_functional.max() < gap_pointwise.max()


def test_feedforward_keeps_up_with_a_plan_moving_at_top_speed():
    # ℘* moves at the agents' own speed (the planner saturates u at v_max): feedback alone falls
    # behind for good (measured 2.39 km at 8 h), the plan's control fed forward keeps the swarm on it
    # (0.36 km).
    _, gap_feedback, _ = swarm_run('functional', 20, 1.0, 8.0)
    _, gap_feedforward, spread = swarm_run('functional', 20, 1.0, 8.0, feedforward=True)
    assert gap_feedback[-1] > 1.0, gap_feedback[-1]
    assert gap_feedforward.max() < 0.5 and spread < 2.0, (gap_feedforward.max(), spread)


def test_feedforward_needs_the_plans_velocity():
    cfg = AgentConfig(feedforward=True)
    with pytest.raises(ValueError, match='velocity'):
        AgentCore(0, cfg, [1.0, 1.0, 0.0], plan=gaussian_plan([5.0, 5.0], 1.0))


def test_functional_attraction_holds_a_static_plan():
    # Samples s with s ∗ K_h = ℘* = N(μ, I) have covariance (1 − h²)·I: mean distance √(π/2)·√0.75.
    _, gap, spread = swarm_run('functional', 40, 0.0, 4.0)
    expected = np.sqrt(np.pi / 2) * np.sqrt(1 - 0.5 ** 2)
    assert gap.max() < 0.3 and abs(spread / expected - 1) < 0.25, (gap.max(), spread, expected)
