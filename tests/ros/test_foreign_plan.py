"""A second /doc/plan publisher with a higher plan_version (README "Faults"): the run's planner
stamps its planner_id in the plan header, and a monitor and agents given that id reject a plan without
it (counted as plan.foreign_planner, named in their logs) however new its version; the run's own plan
still arrives with the id and the agents keep following it. Real planner, monitor and agent_host
processes on the isolated domain."""
import dataclasses

import pytest
import yaml

from doc_msgs_py import codecs, topics
from doc_swarm import graph
from tests.conftest import spin_until
from tests.ros.test_agents_lockstep import SCENARIO, _plan

pytestmark = pytest.mark.ros

RUN_ID = 123456789


def test_monitor_rejects_a_plan_of_another_planner(tmp_path, processes, ros_node):
    scenario = tmp_path / 'scenario.yaml'
    scenario.write_text(yaml.safe_dump({**SCENARIO, 'agents': {**SCENARIO['agents'], 'count': 2}}))
    plans = []
    ros_node.create_subscription(topics.PLAN.msg_type, topics.PLAN.name,
                                 lambda m: plans.append(codecs.decode_plan(m)), topics.PLAN.qos)
    planner = processes('planner', graph.planner(None, plan_file=_plan(tmp_path), planner_id=RUN_ID).command())
    monitor = processes('monitor', graph.monitor(scenario, 'indirect', tmp_path / 'out', 2,
                                                 planner_id=RUN_ID).command())
    host = processes('host', graph.agents(scenario, range(2), 2, planner_id=RUN_ID)[0].command())
    assert spin_until(ros_node, lambda: plans, timeout=60), planner.log_tail()
    assert spin_until(ros_node, lambda: host.log_path.read_text().count('following plan v0') == 2, timeout=60), \
        host.log_tail()
    own = plans[0]
    assert own.planner_id == RUN_ID and own.version == 0
    hostile_pub = ros_node.create_publisher(topics.PLAN.msg_type, topics.PLAN.name, topics.PLAN.qos)
    assert spin_until(ros_node, lambda: ros_node.count_subscribers(topics.PLAN.name) >= 4
                      and ros_node.count_publishers(topics.PLAN.name) >= 2, timeout=30)
    assert spin_until(ros_node, lambda: 'monitor' in ''.join(ros_node.get_node_names()), timeout=30)
    for other_id in (0, RUN_ID + 1):
        hostile_pub.publish(codecs.encode_plan(dataclasses.replace(own, version=9, planner_id=other_id)))
        spin_until(ros_node, lambda: False, timeout=2.5)      # the monitor's warning is throttled to 2 s
    spin_until(ros_node, lambda: 'rejected plan v9 of planner_id' in monitor.log_path.read_text(), timeout=20)
    log = monitor.log_path.read_text()
    assert 'rejected plan v9 of planner_id 0' in log, log[-2000:]
    assert f'rejected plan v9 of planner_id {RUN_ID + 1}' in log, log[-2000:]
    assert monitor.poll() is None and planner.poll() is None and host.poll() is None
    host_log = host.log_path.read_text()
    assert 'rejected plan v9 of planner_id 0' in host_log and 'following plan v9' not in host_log, host_log[-2000:]
