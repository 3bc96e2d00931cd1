"""The sim_clock's closed roster and clock authority: a foreign robot's state does not join the
barrier, a report for a time not yet published is ignored, and another /clock publisher is named."""
import pytest

from doc_msgs_py import codecs, topics
from doc_swarm import graph
from tests.conftest import spin_until, write_scenario

pytestmark = pytest.mark.ros


def test_foreign_robot_is_ignored_and_a_rival_clock_is_named(tmp_path, processes, ros_node):
    scenario = write_scenario(tmp_path, **{'agents.count': 4})          # roster: robots 0..3
    clock = []
    ros_node.create_subscription(topics.CLOCK.msg_type, topics.CLOCK.name,
                                 lambda m: clock.append(codecs.decode_clock(m)), topics.CLOCK.qos)
    foreign = ros_node.create_publisher(topics.AGENT_STATE.msg_type, topics.AGENT_STATE.resolve(robot_id=99),
                                        topics.AGENT_STATE.qos)
    member = ros_node.create_publisher(topics.AGENT_STATE.msg_type, topics.AGENT_STATE.resolve(robot_id=3),
                                       topics.AGENT_STATE.qos)
    rival = ros_node.create_publisher(topics.CLOCK.msg_type, topics.CLOCK.name, topics.CLOCK.qos)
    sim_clock = processes('sim_clock', graph.sim_clock(scenario, 1, start_timeout=600.0, wait_for_monitor=False).command())
    state = lambda t: codecs.encode_agent_state(codecs.AgentState(stamp=t, x=1.0, y=1.0, theta=0.0, speed=0.0,
                                                                   turn_rate=0.0))   # noqa: E731
    log = lambda: sim_clock.log_tail(200)   # noqa: E731
    assert spin_until(ros_node, lambda: 'foreign state topics' in log() and 'another publisher' in log(),
                      timeout=90), log()
    assert '/robot_99/state: not a robot of this run' in log()
    assert f'{ros_node.get_fully_qualified_name()}: only the sim_clock' in log()
    # robot 99 reporting every tick must not start the run (expected_agents = 1 counts roster robots only)
    for _ in range(20):
        foreign.publish(state(0.0))
        spin_until(ros_node, lambda: False, timeout=0.1)
    assert 'starting with' not in log() and all(t == 0.0 for t in clock)
    member.publish(state(1e9))          # a report for a time this clock never published: ignored
    assert spin_until(ros_node, lambda: 'ignored a report for t = 1e+09 s' in log(), timeout=30), log()
    assert 'starting with' not in log()
    member.publish(state(0.0))
    assert spin_until(ros_node, lambda: 'starting with 1 agents' in log() and any(t > 0 for t in clock),
                      timeout=60), log()
    # A far-future report must not release the ticks the robot has not done: the clock waits at t_1.
    member.publish(state(1e9))
    spin_until(ros_node, lambda: False, timeout=3.0)
    assert max(clock) == min(t for t in clock if t > 0), clock[-5:]
