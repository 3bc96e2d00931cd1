"""The launch file's graph (doc_swarm.graph.launch_graph) started as `ros2 launch` would: every node at
once, the planner still solving when the agents report. The sim_clock must hold the first tick until
the plan is latched, and the monitor must write a report covering every robot."""
import json

import pytest
import yaml

from doc_msgs_py import codecs, topics
from doc_swarm import graph
from tests.conftest import ROOT, spin_until

pytestmark = pytest.mark.ros


def test_all_at_once_start_waits_for_the_plan_and_completes(tmp_path, processes, ros_node):
    raw = yaml.safe_load((ROOT / 'scenarios' / 'quickstart.yaml').read_text())
    raw['agents']['count'] = 6
    raw['time'].update(horizon=1.0, plan_dt=0.25)            # 20 ticks of 3 min: a short run
    raw['planner']['max_iter'] = 20
    path = tmp_path / 'short.yaml'
    path.write_text(yaml.safe_dump(raw))
    out = tmp_path / 'out'
    clock = []
    ros_node.create_subscription(topics.CLOCK.msg_type, topics.CLOCK.name,
                                 lambda m: clock.append(codecs.decode_clock(m)), topics.CLOCK.qos)
    run = graph.launch_graph(str(path), str(out), agents_per_process='3')
    assert [n.executable for n in run.nodes()] == ['planner', 'monitor', 'sim_clock', 'agent_host', 'agent_host']
    # Start all but the planner, as if it were still solving: once every robot has reported, a clock
    # that did not wait for the plan would tick within 0.3 s (its start timer runs every 0.2 s).
    started = {n.name: processes(n.name, n.command()) for n in run.nodes() if n.executable != 'planner'}
    assert spin_until(ros_node, lambda: all(ros_node.count_publishers(topics.AGENT_STATE.resolve(robot_id=i)) == 1
                                            for i in range(6)), timeout=120)
    spin_until(ros_node, lambda: any(t > 0 for t in clock), timeout=5.0)
    assert not any(t > 0 for t in clock), 'the clock moved before a plan was latched'
    started['planner'] = processes('planner', run.planner.command())
    assert spin_until(ros_node, lambda: (out / 'report.json').is_file(), timeout=240), started['monitor'].log_tail()
    report = json.loads((out / 'report.json').read_text())
    assert report['agents'] == 6 and report['agents_lost'] == 0
    assert report['kl_goal_final'] < report['kl_goal_initial']
