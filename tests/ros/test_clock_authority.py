"""Clock authority end to end: one well-formed far-future /clock message (sec = 2³¹ − 1) and a
foreign robot's state during a real run are rejected, counted, and the run ends with the result of
the same run without them (issue 14)."""
import json
import os
import signal
import subprocess
import time

import pytest
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock

from doc_msgs_py import topics
from doc_msgs_py.codecs import AgentState, decode_clock, encode_agent_state
from doc_swarm import graph
from tests.conftest import DOMAIN_ID, spin_until, write_scenario

pytestmark = [pytest.mark.ros, pytest.mark.scenario]

AGENTS, PER_PROCESS = 4, 2


def _run(tmp_path, scenario, name, ros_node=None):
    out = tmp_path / name
    command = graph.cli_command('run', scenario, '--agents', AGENTS, '--agents-per-process', PER_PROCESS,
                                '--out', out, '--domain-id', DOMAIN_ID)
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=dict(os.environ))
    try:
        return _watch(proc, out, ros_node)
    finally:
        if proc.poll() is None:          # a failed assertion: stop the launcher (it stops its nodes)
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=60)


def _watch(proc, out, ros_node):
    sent = 0
    if ros_node is not None:
        clock = [0.0]
        ros_node.create_subscription(Clock, topics.CLOCK.name, lambda m: clock.__setitem__(0, decode_clock(m)),
                                     topics.CLOCK.qos)
        rogue = ros_node.create_publisher(Clock, topics.CLOCK.name, topics.CLOCK.qos)
        foreign = ros_node.create_publisher(topics.AGENT_STATE.msg_type, '/robot_99/state', topics.AGENT_STATE.qos)
        # Once the run has started (a tick past 0), one far-future clock message — as a stray bag
        # play or simulator would send — and a state of a robot that is not in this run.
        assert spin_until(ros_node, lambda: clock[0] > 0 or proc.poll() is not None, timeout=300)
        assert proc.poll() is None, proc.stdout.read()[-3000:]
        rogue.publish(Clock(clock=Time(sec=2 ** 31 - 1, nanosec=0)))
        foreign.publish(encode_agent_state(AgentState(clock[0], 5000.0, 5000.0, 0.0, 0.0, 0.0)))
        sent = 1
        while proc.poll() is None:
            ros_node.executor_for_test.spin_once(timeout_sec=0.1)
    output, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, output[-3000:]
    return json.loads((out / 'report.json').read_text()), out, sent


def test_far_future_clock_and_foreign_state_do_not_change_the_run(tmp_path, ros_node):
    scenario = write_scenario(tmp_path, **{'time.horizon': 1.0})     # 20 ticks of 3 min
    base, _, _ = _run(tmp_path, scenario, 'base')
    t0 = time.monotonic()
    hit, out, sent = _run(tmp_path, scenario, 'rogue', ros_node)
    print(f'rogue run {time.monotonic() - t0:.1f} s; KL final base {base["kl_goal_final"]:.6g}, '
          f'rogue {hit["kl_goal_final"]:.6g}; rejected {hit["messages"]["rejected"]}')
    assert sent == 1
    for report in (base, hit):
        assert report['agents_lost'] == 0 and report['sim_time_s'] == pytest.approx(3600.0)
    ratio = (hit['kl_goal_final'] / hit['kl_goal_initial']) / (base['kl_goal_final'] / base['kl_goal_initial'])
    assert ratio == pytest.approx(1.0, abs=0.02), (base['kl_goal_final'], hit['kl_goal_final'])
    assert base['messages']['rejected'] == {}, 'a clean run rejects nothing'
    rejected, by_monitor = hit['messages']['rejected'], hit['messages']['rejected_by_monitor']
    # Every node that hears it rejects it: the monitor and each of the 2 agent hosts. The monitor's own
    # count is exact; a host's arrives with its next /doc/agent_stats, which a run this short may end
    # before (seen once in CI: 2 of 3), so the total lies between the monitor's and all three.
    assert by_monitor['clock'] == {'beyond_horizon': 1, 'total': 1}
    assert set(rejected['clock']) == {'beyond_horizon', 'total'}
    assert 1 <= rejected['clock']['beyond_horizon'] == rejected['clock']['total'] <= 1 + AGENTS // PER_PROCESS
    assert by_monitor['state'] == {'foreign_topic': 1, 'total': 1}
    monitor_log = (out / 'logs' / 'monitor.log').read_text()
    assert 'rejected /clock t = 2.14748365e+09' in monitor_log and ros_node.get_name() in monitor_log, \
        'the warning names the other /clock publisher'
