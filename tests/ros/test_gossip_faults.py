"""Injected gossip faults and transport counters on real nodes: an agent_host of robots 0-1 whose
received gossip is delayed, robot 2 alone dropping everything it receives."""
import pytest
import yaml

from doc_msgs_py import codecs, topics
from doc_swarm import graph
from tests.conftest import spin_until
from tests.ros.test_agents_lockstep import SCENARIO, _plan

pytestmark = pytest.mark.ros


def test_gossip_drop_and_delay_are_applied_and_counted(tmp_path, processes, ros_node):
    path = tmp_path / 'three_doc.yaml'
    path.write_text(yaml.safe_dump(dict(SCENARIO, agents=dict(SCENARIO['agents'], count=3))))
    stats = {}
    ros_node.create_subscription(topics.AGENT_STATS.msg_type, topics.AGENT_STATS.name,
                                 lambda m: stats.__setitem__(codecs.decode_report(m).name, codecs.decode_report(m).values),
                                 topics.AGENT_STATS.qos)
    processes('planner', graph.planner(None, plan_file=_plan(tmp_path)).command())
    host_spec, = graph.agents(path, range(2), 2, stats_period=2, fault_gossip_delay=0.3)
    alone_spec, = graph.agents(path, range(2, 3), 1, stats_period=2, fault_gossip_drop=1.0)
    host = processes('host', host_spec.command())
    alone = processes('agent_2', alone_spec.command())
    assert spin_until(ros_node, lambda: all(ros_node.count_publishers(topics.AGENT_STATE.resolve(robot_id=i)) == 1
                                            for i in range(3)), timeout=60), host.log_tail()
    processes('sim_clock', graph.sim_clock(path, 3, wait_for_monitor=False).command())
    done = lambda: (all(f'robot_{i}' in stats and stats[f'robot_{i}']['kernels_known'] == 3 for i in (0, 1))
                    and stats.get('robot_2', {}).get('ticks', 0) >= 6)
    assert spin_until(ros_node, done, timeout=120), (stats, host.log_tail(), alone.log_tail())
    s0, s1, s2 = (stats[f'robot_{i}'] for i in range(3))
    # robot 2 hears the others on the wire but drops every message before the merge: knows only itself
    assert s2['kernels_known'] == 1 and s2.get('received', 0) == 0
    assert s2['fault_dropped'] == s2['wire_received'] > 0
    # the host's robots get every message, 0.3 s late; the host's reader counts sit with robot 0
    assert s0['fault_delayed'] > 0 and s1['fault_delayed'] > 0 and 'fault_dropped' not in s0
    assert s0['wire_received'] > 0 and s0['wire_bytes_received'] > 0 and 'wire_received' not in s1
    assert all(s.get('lost', 0) == 0 for s in (s0, s1, s2))
    assert all(s['bytes_sent'] > 0 for s in (s0, s1, s2))
