"""One agent process in external dynamics against this test acting as clock and robot: odometry and
cmd_vel remapped the ROS way (-r odom:=..., cmd_vel:=...), the command from the measured pose within
the robot's limits, the state reported from odometry, and stale odometry → zero command, counted."""
import math

import numpy as np
import pytest
import yaml

from doc_agents.robot_io import decode_twist
from doc_msgs_py import codecs, topics
from doc_swarm import graph
from tests.conftest import spin_until

pytestmark = pytest.mark.ros

TICK_H = 0.05
SCENARIO = {
    'name': 'one_robot', 'units': {'length': 'km', 'time': 'h'},
    'workspace': {'x': [0, 10], 'y': [0, 10]}, 'grid': {'nx': 20, 'ny': 20},
    'time': {'horizon': 1.0, 'plan_dt': 0.25, 'control_dt': 0.000833, 'tick': TICK_H},
    'agents': {'count': 1, 'speed': 1.0, 'comm_radius': 3.0, 'kde_bandwidth': 0.5, 'dynamics': 'external'},
    'initial': {'gmm': [{'weight': 1.0, 'mean': [2.0, 2.0], 'cov': [[0.1, 0], [0, 0.1]]}]},
    'goal': {'gmm': [{'weight': 1.0, 'mean': [8.0, 8.0], 'cov': [[0.1, 0], [0, 0.1]]}]},
    'objective': {'type': 'navigation'}, 'policy': 'sgd', 'seed': 1,
}


def _odom(t, x, y, theta):
    state = codecs.AgentState(t, x, y, theta, speed=0.0, turn_rate=0.0)
    return codecs.encode_agent_state(state, child_frame='tb3_0/base_link')


def test_remapped_external_agent_commands_from_odometry_and_stops_on_stale_odometry(tmp_path, processes,
                                                                                      ros_node):
    scenario = tmp_path / 'one.yaml'
    scenario.write_text(yaml.safe_dump(SCENARIO))
    spec = graph.NodeSpec('agent_0', 'doc_agents', 'agent',
                          {'robot_id': 0, 'scenario': scenario, 'odom_wait': 1.0, 'stats_period': 1,
                           'odom_timeout': 0.5 * TICK_H * 3600},
                          remappings=(('__ns', '/robot_0'), ('odom', '/tb3_0/odom'), ('cmd_vel', '/tb3_0/cmd_vel')))
    processes('agent_0', spec.command())
    cmds, states, stats = [], [], {}
    ros_node.create_subscription(topics.CMD_VEL.msg_type, '/tb3_0/cmd_vel', lambda m: cmds.append(decode_twist(m)),
                                 topics.CMD_VEL.qos)
    ros_node.create_subscription(topics.AGENT_STATE.msg_type, '/robot_0/state',
                                 lambda m: states.append(codecs.decode_agent_state(m)), topics.AGENT_STATE.qos)
    ros_node.create_subscription(topics.AGENT_STATS.msg_type, topics.AGENT_STATS.name,
                                 lambda m: stats.update(codecs.decode_report(m).values), topics.AGENT_STATS.qos)
    clock = ros_node.create_publisher(topics.CLOCK.msg_type, topics.CLOCK.name, topics.CLOCK.qos)
    odom = ros_node.create_publisher(topics.ODOM.msg_type, '/tb3_0/odom', topics.ODOM.qos)
    # Discovery, not a first state: the agent publishes its start state once, maybe before we match it.
    assert spin_until(ros_node, lambda: ros_node.count_publishers('/robot_0/state') >= 1 and
                      odom.get_subscription_count() and clock.get_subscription_count(), timeout=60), \
        'the agent never came up'

    # t = 0: the robot is at (3 km, 2 km) heading +y; the goal mass is north-east
    pose = (3000.0, 2000.0, math.pi / 2)
    while not cmds:
        odom.publish(_odom(0.0, *pose))
        clock.publish(codecs.encode_clock(0.0))
        spin_until(ros_node, lambda: bool(cmds), timeout=1.0)
    forward, left, turn = cmds[-1]
    assert forward == pytest.approx(1000.0 / 3600.0, rel=1e-6) and left == 0.0   # v_c in m/s
    assert 0 < abs(turn) <= 0.52 + 1e-12
    tick_s = TICK_H * 3600.0
    assert turn == pytest.approx(-abs(turn))          # the goal lies east of north: a right turn
    assert abs(turn) * tick_s <= math.pi              # onto the goal's heading within one tick, no overshoot
    assert spin_until(ros_node, lambda: any(abs(s.x - pose[0]) < 1e-6 and s.stamp == 0.0 for s in states))

    # t = tick with no odometry for it: after odom_wait the last one (a tick old) is stale
    n = len(cmds)
    clock.publish(codecs.encode_clock(tick_s))
    assert spin_until(ros_node, lambda: len(cmds) > n and any(s.stamp == tick_s for s in states), timeout=20)
    assert cmds[-1] == (0.0, 0.0, 0.0)
    assert spin_until(ros_node, lambda: stats.get('rejected.odom.stale', 0) >= 1, timeout=20), stats

    # t = 2 ticks with odometry: commands again, from the new pose
    n = len(cmds)
    odom.publish(_odom(2 * tick_s, 5000.0, 5000.0, 0.0))
    clock.publish(codecs.encode_clock(2 * tick_s))
    assert spin_until(ros_node, lambda: len(cmds) > n, timeout=20)
    assert cmds[-1][0] > 0 and cmds[-1][2] > 0       # heading east, the goal north-east: a left turn
    assert spin_until(ros_node, lambda: any(s.stamp == 2 * tick_s and np.isclose(s.x, 5000.0) for s in states))
