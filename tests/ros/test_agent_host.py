"""agent_host runs several robots in one process, each its own node in its own namespace."""
import pytest
import yaml

from doc_msgs_py import codecs, topics
from doc_planner.procs import ros2_run_command
from tests.conftest import spin_until
from tests.ros.test_agents_lockstep import SCENARIO

pytestmark = pytest.mark.ros


def test_host_runs_each_robot_as_its_own_node(tmp_path, processes, ros_node):
    scenario = dict(SCENARIO, agents=dict(SCENARIO['agents'], count=4), policy='uniform')
    path = tmp_path / 'four.yaml'
    path.write_text(yaml.safe_dump(scenario))
    states = {}
    for i in range(4):
        ros_node.create_subscription(topics.AGENT_STATE.msg_type, topics.AGENT_STATE.resolve(robot_id=i),
                                     lambda m, i=i: states.setdefault(i, []).append(codecs.decode_agent_state(m)),
                                     topics.AGENT_STATE.qos)
    host = processes('host', ros2_run_command('doc_agents', 'agent_host', ros_args=[
        '-p', 'first_robot_id:=1', '-p', 'count:=3', '-p', f'scenario:={path}']))
    # Static robots tick in milliseconds: start the clock only once this node has discovered their
    # state publishers, or the volatile states of the whole run may pass before we are matched.
    assert spin_until(ros_node, lambda: all(ros_node.count_publishers(topics.AGENT_STATE.resolve(robot_id=i)) == 1
                                            for i in (1, 2, 3)), timeout=60), host.log_tail()
    processes('sim_clock', ros2_run_command('doc_agents', 'sim_clock', ros_args=[
        '-p', f'scenario:={path}', '-p', 'expected_agents:=3', '-p', 'horizon:=1800.0']))
    assert spin_until(ros_node, lambda: all(states.get(i) and states[i][-1].stamp >= 1800.0 for i in (1, 2, 3)),
                      timeout=120), host.log_tail()
    assert 0 not in states                               # only the hosted ids 1..3
    names = {(ns, name) for name, ns in ros_node.get_node_names_and_namespaces()}
    assert {('/robot_1', 'agent'), ('/robot_2', 'agent'), ('/robot_3', 'agent')} <= names
    # A placed static deployment ('uniform') holds still: same position at every tick.
    for i in (1, 2, 3):
        assert len({(s.x, s.y) for s in states[i]}) == 1 and states[i][-1].speed == 0.0
