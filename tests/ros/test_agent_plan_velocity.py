"""An agent with control.feedforward adopts a plan only together with that plan's velocity (same
plan_version, grid and times); a mismatched or malformed velocity is counted, never followed."""
import numpy as np
import pytest
import rclpy
import yaml
from rclpy.parameter import Parameter

from doc_agents.agent_node import AgentNode
from doc_msgs_py import codecs

pytestmark = pytest.mark.ros

SCENARIO = {
    'name': 'feedforward', 'units': {'length': 'km', 'time': 'h'},
    'workspace': {'x': [0, 4], 'y': [0, 4]}, 'grid': {'nx': 8, 'ny': 8},
    'time': {'horizon': 1.0, 'plan_dt': 0.5, 'control_dt': 0.000833, 'tick': 0.025},
    'agents': {'count': 2, 'model': 'single_integrator', 'speed': 1.5, 'comm_radius': 0.7, 'kde_bandwidth': 0.3},
    'initial': {'gmm': [{'weight': 1.0, 'mean': [1.2, 1.2], 'cov': [[0.1, 0], [0, 0.1]]}]},
    'goal': {'gmm': [{'weight': 1.0, 'mean': [2.6, 2.6], 'cov': [[0.1, 0], [0, 0.1]]}]},
    'objective': {'type': 'navigation', 'weights': {'kl': 1.0}},
    'control': {'feedforward': True},
    'seed': 3,
}


def _plan(version):
    density = np.full((3, 8, 8), 1.0 / 16e6)                 # uniform over 4 × 4 km, SI
    return codecs.DensityPlan(np.array([0.0, 1800.0, 3600.0]), 0.0, 4000.0, 0.0, 4000.0, density, version)


def _velocity(plan, version=None, times=None):
    u = np.zeros((2, 2, 8, 8))
    u[:, 0] = 0.25                                           # 0.25 m/s east = 0.9 km/h
    return codecs.PlanVelocity(plan.times if times is None else times, plan.x_min, plan.x_max, plan.y_min,
                               plan.y_max, u, plan.version if version is None else version)


@pytest.fixture
def agent(tmp_path):
    path = tmp_path / 'ff.yaml'
    path.write_text(yaml.safe_dump(SCENARIO))
    context = rclpy.Context()
    rclpy.init(context=context)
    node = AgentNode(robot_id=0, context=context, parameter_overrides=[Parameter('scenario', value=str(path))])
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


def test_plan_waits_for_its_own_velocity(agent):
    plan = _plan(version=2)
    agent._on_plan(codecs.encode_plan(plan))
    assert agent.core.plan is None                             # density alone is not enough
    agent._on_plan_velocity(codecs.encode_plan_velocity(_velocity(plan, version=1)))
    assert agent.core.plan is None                             # an older plan's velocity
    agent._on_plan_velocity(codecs.encode_plan_velocity(_velocity(plan, times=plan.times + 60.0)))
    assert agent.core.plan is None and agent.malformed['plan_velocity'] == 1   # same version, other times
    bad = codecs.encode_plan_velocity(_velocity(plan))
    bad.data = [float('nan')] + list(bad.data[1:])
    agent._on_plan_velocity(bad)
    assert agent.core.plan is None and agent.malformed['plan_velocity'] == 2
    agent._on_plan_velocity(codecs.encode_plan_velocity(_velocity(plan)))
    assert agent.core.plan.version == 2
    np.testing.assert_allclose(agent.core.plan.control([[2.0, 2.0]], 0.1), [[0.9, 0.0]])   # km/h
    assert agent.setup.plan_field(plan).velocity is None      # the same version without u is its own field
    x0 = agent.core.pose[0]
    agent.core.step(0.0, 0.1)
    assert agent.core.pose[0] - x0 > 0.05                       # moved east with the plan's flow
