"""agent_host runs several robots in one process, each its own node in its own namespace."""
import pytest
import yaml

from doc_msgs_py import codecs, topics
from doc_swarm import graph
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
    host = processes('host', graph.agents(path, range(1, 4), 3)[0].command())
    # Static robots tick in milliseconds: start the clock only once this node has discovered their
    # state publishers, or the volatile states of the whole run may pass before we are matched.
    assert spin_until(ros_node, lambda: all(ros_node.count_publishers(topics.AGENT_STATE.resolve(robot_id=i)) == 1
                                            for i in (1, 2, 3)), timeout=60), host.log_tail()
    processes('sim_clock', graph.sim_clock(path, 3, wait_for_monitor=False, horizon=1800.0).command())
    assert spin_until(ros_node, lambda: all(states.get(i) and states[i][-1].stamp >= 1800.0 for i in (1, 2, 3)),
                      timeout=120), host.log_tail()
    assert 0 not in states                               # only the hosted ids 1..3
    names = {(ns, name) for name, ns in ros_node.get_node_names_and_namespaces()}
    assert {('/robot_1', 'agent'), ('/robot_2', 'agent'), ('/robot_3', 'agent')} <= names
    # A placed static deployment ('uniform') holds still: same position at every tick.
    for i in (1, 2, 3):
        assert len({(s.x, s.y) for s in states[i]}) == 1 and states[i][-1].speed == 0.0


def test_hosted_and_standalone_robots_gossip_with_each_other(tmp_path, processes, ros_node):
    """Robots 0-2 in one agent_host (its shared HostRadio), robot 3 in its own process: every robot
    comes to know all four kernels — hosted ↔ hosted, hosted ↔ standalone, in both directions."""
    from tests.ros.test_agents_lockstep import _plan
    scenario = dict(SCENARIO, agents=dict(SCENARIO['agents'], count=4))
    path = tmp_path / 'four_doc.yaml'
    path.write_text(yaml.safe_dump(scenario))
    stats = {}
    ros_node.create_subscription(topics.AGENT_STATS.msg_type, topics.AGENT_STATS.name,
                                 lambda m: stats.__setitem__(codecs.decode_report(m).name, codecs.decode_report(m)),
                                 topics.AGENT_STATS.qos)
    processes('planner', graph.planner(None, plan_file=_plan(tmp_path)).command())
    host_spec, alone_spec = graph.agents(path, range(3), 3, stats_period=2) + graph.agents(path, range(3, 4), 1,
                                                                                        stats_period=2)
    host = processes('host', host_spec.command())
    alone = processes('agent_3', alone_spec.command())
    assert spin_until(ros_node, lambda: all(ros_node.count_publishers(topics.AGENT_STATE.resolve(robot_id=i)) == 1
                                            for i in range(4)), timeout=60), host.log_tail()
    processes('sim_clock', graph.sim_clock(path, 4, wait_for_monitor=False).command())
    everyone = lambda: all(f'robot_{i}' in stats and stats[f'robot_{i}'].values['kernels_known'] == 4
                           for i in range(4))
    assert spin_until(ros_node, everyone, timeout=180), (stats, host.log_tail(), alone.log_tail())
    assert all(stats[f'robot_{i}'].values['malformed_gossip'] == 0 for i in range(4))
