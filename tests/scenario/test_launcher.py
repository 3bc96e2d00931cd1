"""The doc-swarm launcher end to end with real node processes on an isolated domain."""
import json
import os
import signal
import subprocess
import time

import pytest

from doc_swarm import graph
from tests.conftest import DOMAIN_ID, processes_referring_to, write_scenario

pytestmark = [pytest.mark.ros, pytest.mark.scenario]


def doc_swarm(*args):
    return graph.cli_command(*args)


def test_quickstart_run_end_to_end(tmp_path):
    out = tmp_path / 'run'
    result = subprocess.run(doc_swarm('run', 'quickstart', '--out', str(out), '--record',
                                      '--domain-id', str(DOMAIN_ID)),
                            capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    report = json.loads((out / 'report.json').read_text())
    for key in ('scenario', 'policy', 'method', 'agents', 'seed', 'sim_time_s', 'wall_time_s', 'kl_goal_initial',
                'kl_goal_final', 'kl_plan_mean', 'cost_J', 'cost_terms', 'coverage_mean', 'track_detections',
                'track_targets', 'obstacle_violations', 'agents_lost', 'messages'):
        assert key in report, key
    assert report['agents'] == 24 and report['agents_lost'] == 0
    assert report['kl_goal_final'] < 0.3 * report['kl_goal_initial'], report
    assert report['obstacle_violations'] == 0
    assert report['sim_time_s'] == pytest.approx(8 * 3600)
    assert report['messages']['states_malformed'] == 0 and report['messages']['gossip_accepted'] > 0
    for png in ('snapshots.png', 'lagrangian.png'):
        assert (out / png).stat().st_size > 20_000, png
    assert (out / 'logs' / 'planner.log').exists()
    # --agents-per-process auto: the 24 robots in one agent_host per core, robot 0 in the first
    hosts = sorted(p.name for p in (out / 'logs').glob('agents_*.log'))
    assert hosts and hosts[0].startswith('agents_0-') and len(hosts) <= (os.cpu_count() or 1), hosts
    assert processes_referring_to(out) == [], 'a node outlived the launcher'
    _check_recording(out / 'run.mcap')


def _check_recording(path):
    """The MCAP reads back with a standard ROS 2 decoder: states of every robot, the plan, scores."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    counts, first_state, plan_layout = {}, None, None
    with open(path, 'rb') as f:
        for schema, channel, message, decoded in make_reader(f, decoder_factories=[DecoderFactory()]) \
                .iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == '/robot_0/state' and first_state is None:
                first_state = decoded
            if channel.topic == '/doc/plan':
                plan_layout = [d.label for d in decoded.layout.dim]
    assert plan_layout == ['t', 'y', 'x']
    assert sum(1 for t in counts if t.startswith('/robot_') and t.endswith('/state')) == 24
    assert counts['/robot_0/state'] > 100 and counts['/doc/score'] > 100 and counts['/clock'] > 100
    assert first_state.header.frame_id == 'map'


def test_killed_agent_is_reported_lost_and_run_completes(tmp_path):
    scenario = write_scenario(tmp_path, **{'agents.count': 8, 'time.horizon': 2.0, 'time.plan_dt': 0.5,
                                           'sim.stale_timeout': 3.0})
    out = tmp_path / 'run'
    launcher = subprocess.Popen(doc_swarm('run', str(scenario), '--out', str(out), '--domain-id', str(DOMAIN_ID),
                                          '--agents-per-process', '1'),     # robot 3 alone in its process
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        victim = None
        deadline = time.monotonic() + 300
        while victim is None and time.monotonic() < deadline:
            victim = next((pid for pid in processes_referring_to(out)
                           if b'robot_id:=3' in open(f'/proc/{pid}/cmdline', 'rb').read()), None)
            time.sleep(0.5)
        assert victim is not None, 'agent 3 never started'
        while not (out / 'logs' / 'sim_clock.log').exists() or \
                'starting with' not in (out / 'logs' / 'sim_clock.log').read_text():
            assert time.monotonic() < deadline and launcher.poll() is None
            time.sleep(0.5)
        os.kill(victim, signal.SIGKILL)
        output, _ = launcher.communicate(timeout=600)
    finally:
        if launcher.poll() is None:
            os.killpg(launcher.pid, signal.SIGKILL)
    assert launcher.returncode == 0, output[-3000:]
    report = json.loads((out / 'report.json').read_text())
    # Killed after the start: lost by name; killed before the monitor heard it: never heard. Either way, one.
    assert report['agents_lost'] == 1
    assert report['agents_lost_names'] == ['/robot_3/state'] or report['agents_never_heard'] == 1
    assert 'agent_3' in report['agent_processes_lost']
    assert processes_referring_to(out) == []


def test_invalid_scenario_exits_2_before_anything_starts(tmp_path):
    scenario = write_scenario(tmp_path, **{'agents.count': -3})
    out = tmp_path / 'run'
    result = subprocess.run(doc_swarm('run', str(scenario), '--out', str(out)), capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1] == \
        'doc-swarm: invalid scenario: agents.count: must be a positive integer, got -3'
    assert not out.exists()


@pytest.mark.parametrize('inherited', ['default', 'ignored'])
def test_sigint_stops_every_node_and_exits_130(tmp_path, inherited):
    """SIGINT to the launcher mid-run (what Ctrl-C sends): one line on stderr, no traceback, exit 130,
    and no node left running — also when the launcher starts with SIGINT ignored, as a background
    job of a script does (that case once ended in rclpy's ExternalShutdownException traceback)."""
    # A long horizon (the run must still be going when SIGINT comes) planned coarsely: 20 frames,
    # 10 iterations, so planning takes seconds, not minutes, beside the agents starting up.
    scenario = write_scenario(tmp_path, **{'agents.count': 4, 'time.horizon': 200.0, 'time.plan_dt': 10.0,
                                           'planner.max_iter': 10})
    out = tmp_path / 'run'
    launcher = subprocess.Popen(doc_swarm('run', str(scenario), '--out', str(out), '--domain-id', str(DOMAIN_ID)),
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                                preexec_fn=(lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
                                if inherited == 'ignored' else None)
    try:
        deadline = time.monotonic() + 300
        clock_log = out / 'logs' / 'sim_clock.log'
        while not clock_log.exists() or 'starting with' not in clock_log.read_text():
            assert time.monotonic() < deadline and launcher.poll() is None, launcher.communicate()
            time.sleep(0.5)
        launcher.send_signal(signal.SIGINT)
        stdout, stderr = launcher.communicate(timeout=120)
    finally:
        if launcher.poll() is None:
            os.killpg(launcher.pid, signal.SIGKILL)
    assert launcher.returncode == 130, stdout[-2000:] + stderr[-3000:]
    assert 'Traceback' not in stderr, stderr[-3000:]
    assert stderr.strip().splitlines()[-1] == 'doc-swarm run: interrupted, stopping every node'
    assert processes_referring_to(out) == [], 'a node outlived the interrupted launcher'
