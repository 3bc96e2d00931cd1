"""The swarm simulator's core (doc_agents/swarm_sim.py) against closed-form motion, and the external
agents' command (doc_agents/external.py) against what the embedded step does."""
from __future__ import annotations

import numpy as np
import pytest

from doc_agents.swarm_sim import RobotLimits, SwarmDynamics, integrate, saturate

UNICYCLE = RobotLimits('unicycle', speed=2.0, max_turn_rate=1.0)
INTEGRATOR = RobotLimits('single_integrator', speed=2.0, max_turn_rate=1.0)


def arc(pose, v, w, t):
    """Closed-form unicycle under constant (v, ω): a circle of radius v/ω."""
    x, y, th = pose
    return np.array([x + v / w * (np.sin(th + w * t) - np.sin(th)), y - v / w * (np.cos(th + w * t) - np.cos(th)),
                     np.angle(np.exp(1j * (th + w * t)))])


def test_constant_twist_is_a_circle_arc_for_every_robot_and_substep_count():
    poses = np.array([[0.0, 0.0, 0.0], [1.0, -2.0, 2.5], [3.0, 1.0, -1.0]])
    cmd = np.array([[1.5, 0.0, 0.4], [0.5, 0.0, -0.9], [2.0, 0.0, 0.05]])
    for max_step in (7.0, 0.3, 0.01):
        out, vel = integrate(poses, cmd, 7.0, max_step, UNICYCLE)
        for i in range(3):
            np.testing.assert_allclose(out[i], arc(poses[i], cmd[i, 0], cmd[i, 2], 7.0), atol=1e-9)
        heading = out[:, 2]
        np.testing.assert_allclose(vel, cmd[:, :1] * np.column_stack([np.cos(heading), np.sin(heading)]), atol=1e-12)


def test_single_integrator_body_velocity_with_a_uniform_current_is_a_straight_line():
    poses = np.array([[0.0, 0.0, np.pi / 2], [5.0, 5.0, 0.0]])
    cmd = np.array([[1.0, 0.5, 0.0], [0.0, -1.0, 0.0]])
    current = np.array([0.3, -0.2])
    out, vel = integrate(poses, cmd, 4.0, 0.5, INTEGRATOR, drift=lambda p: np.broadcast_to(current, p.shape))
    # heading π/2: forward is +y, left is −x
    expected_map = np.array([[-0.5, 1.0], [0.0, -1.0]]) + current
    np.testing.assert_allclose(out[:, :2], poses[:, :2] + 4.0 * expected_map, atol=1e-12)
    np.testing.assert_allclose(out[:, 2], poses[:, 2])
    np.testing.assert_allclose(vel, expected_map, atol=1e-12)


def test_single_integrator_noise_has_the_variance_of_7_8():
    n, sigma, t = 20000, 0.3, 2.0
    out, _ = integrate(np.zeros((n, 3)), np.zeros((n, 3)), t, 0.1, INTEGRATOR, noise_sigma=sigma,
                       rng=np.random.default_rng(4))
    var = out[:, :2].var(axis=0)
    np.testing.assert_allclose(var, sigma ** 2 * t, rtol=0.05)


def test_saturation_and_clipping():
    held, changed = saturate([[5.0, 1.0, 3.0], [1.0, 0.0, -0.5]], UNICYCLE)
    np.testing.assert_allclose(held, [[2.0, 0.0, 1.0], [1.0, 0.0, -0.5]])
    assert changed == 1
    held, changed = saturate([[3.0, 4.0, 0.0]], INTEGRATOR)
    np.testing.assert_allclose(held, [[1.2, 1.6, 0.0]])
    out, _ = integrate([[9.5, 5.0, 0.0]], [[2.0, 0.0, 0.0]], 1.0, 0.1, UNICYCLE, bounds=(0, 10, 0, 10))
    np.testing.assert_allclose(out[0, :2], [10.0, 5.0])


def test_zero_order_hold_between_steps():
    sim = SwarmDynamics([[0.0, 0.0, 0.0]], UNICYCLE, max_step=0.1)
    sim.command(0, 1.0, 0.0, 0.5)
    assert sim.step_to(2.0) and not sim.step_to(2.0)
    np.testing.assert_allclose(sim.poses[0], arc([0, 0, 0], 1.0, 0.5, 2.0), atol=1e-9)
    sim.command(0, 1.0, 0.0, 0.0)            # the new command holds from t = 2 on
    sim.step_to(3.0)
    p2 = arc([0, 0, 0], 1.0, 0.5, 2.0)
    np.testing.assert_allclose(sim.poses[0, :2], p2[:2] + [np.cos(p2[2]), np.sin(p2[2])], atol=1e-9)


# ---------------------------------------------------------------- the external agents' command

def _setup(model: str):
    import dataclasses
    from pathlib import Path
    from doc_agents.swarm_setup import swarm_setup
    from doc_msgs_py.scenario import load_scenario
    s = load_scenario(Path(__file__).resolve().parents[2] / 'scenarios' / 'quickstart.yaml')
    s = dataclasses.replace(s, agents=dataclasses.replace(s.agents, model=model))
    return swarm_setup(s, 'sgd')


@pytest.mark.parametrize('model', ['unicycle', 'single_integrator'])
def test_command_reproduces_one_embedded_control_step(model):
    """Held for one period, the command moves a robot exactly as the embedded agent's own step
    with control_dt = period does (same control law, same dynamics); the embedded single
    integrator turns its heading onto its motion, the simulated one keeps it (only angular.z turns it)."""
    from doc_agents.core import step_cores
    from doc_agents.external import compute_commands, make_external
    setup = _setup(model)
    period = setup.scenario.time.tick / setup.T
    embedded = [setup.make_core(i) for i in range(5)]
    external = [setup.make_core(i) for i in range(5)]
    for c in embedded:
        c.config = external[0].config.__class__(**{**c.config.__dict__, 'control_dt': period})
    for c in external:
        make_external(c, period)
    before = np.array([c.pose for c in external])
    cmd = compute_commands(external, 0.0, period)
    np.testing.assert_allclose([c.pose for c in external], before)       # left as measured
    step_cores(embedded, 0.0, period)
    limits = RobotLimits(model, setup.config.speed, setup.config.max_turn_rate)
    moved, _ = integrate(before, cmd, period, period, limits)
    columns = 3 if model == 'unicycle' else 2      # an external single integrator keeps its heading
    np.testing.assert_allclose(moved[:, :columns], np.array([c.pose for c in embedded])[:, :columns], atol=1e-9)
    assert np.abs(cmd[:, 0]).max() > 0.5 * setup.config.speed        # it does move
    assert np.all(np.abs(cmd[:, 2]) <= setup.config.max_turn_rate + 1e-12)
    assert np.all(np.hypot(cmd[:, 0], cmd[:, 1]) <= setup.config.speed + 1e-12)
