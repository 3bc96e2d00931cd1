"""External dynamics over DDS: agents that read odometry and publish cmd_vel, moved by the swarm_sim
node, against the embedded agents on the same seed (README "External dynamics"); and a wall-time run."""
import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml

from doc_swarm import graph
from tests.conftest import DOMAIN_ID, processes_referring_to, write_scenario

pytestmark = [pytest.mark.ros, pytest.mark.scenario]

# The quickstart shortened to 3 h (60 ticks) with 12 robots; the same file for both modes.
SHORT = {'agents.count': 12, 'time.horizon': 3.0, 'time.plan_dt': 0.5, 'planner.max_iter': 60}


def _run(scenario, out, *extra, timeout=300):
    return subprocess.Popen(graph.cli_command('run', scenario, '--out', out, '--domain-id', DOMAIN_ID, *extra),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)


def _finish(proc, timeout=300) -> str:
    try:
        return proc.communicate(timeout=timeout)[0]
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)


def _echo(topic: str) -> dict:
    result = subprocess.run(graph.cli_command('topics', 'echo', topic, '--once', '--timeout', '30'),
                            capture_output=True, text=True, timeout=90)
    assert result.returncode == 0, result.stdout[-1000:] + result.stderr[-1000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_external_dynamics_match_embedded_on_the_same_seed(tmp_path):
    scenario = write_scenario(tmp_path, **SHORT)
    embedded = _run(scenario, tmp_path / 'embedded')
    out = _finish(embedded)
    assert embedded.returncode == 0, out[-3000:]
    ext_out = tmp_path / 'external'
    external = _run(scenario, ext_out, '--dynamics', 'external')
    try:
        deadline = time.monotonic() + 240
        while not (ext_out / 'logs' / 'swarm_sim.log').exists() and time.monotonic() < deadline:
            time.sleep(0.5)
        cmd, odom = _echo('/robot_0/cmd_vel'), _echo('/robot_0/odom')
    finally:
        out = _finish(external)
    assert external.returncode == 0, out[-3000:]
    # decoded by robot_io, as the agent and the swarm_sim read them (SI)
    spec = yaml.safe_load(scenario.read_text())
    top_speed = spec['agents']['speed'] / 3.6                      # km/h -> m/s
    (x0, x1), (y0, y1) = (np.array(spec['workspace'][k]) * 1e3 for k in 'xy')
    assert set(cmd) == {'forward', 'left', 'turn'} and abs(cmd['forward']) <= top_speed + 1e-9, cmd
    assert odom['frame'] == 'map' and x0 <= odom['x'] <= x1 and y0 <= odom['y'] <= y1, odom
    a = json.loads((tmp_path / 'embedded' / 'report.json').read_text())
    b = json.loads((ext_out / 'report.json').read_text())
    assert b['kl_goal_initial'] == pytest.approx(a['kl_goal_initial'], rel=1e-9)   # the same seeded poses
    ratio_a, ratio_b = (r['kl_goal_final'] / r['kl_goal_initial'] for r in (a, b))
    assert ratio_a < 0.8 and abs(ratio_b - ratio_a) <= 0.05, (ratio_a, ratio_b)
    assert a['obstacle_violations'] == 0 and b['obstacle_violations'] == 0
    assert b['agents_lost'] == 0
    assert b['messages']['rejected'].get('odom', {}).get('stale', 0) == 0
    assert processes_referring_to(ext_out) == []


def test_wall_time_run_at_a_high_rate_completes(tmp_path):
    scenario = write_scenario(tmp_path, **SHORT)
    out_dir = tmp_path / 'wall'
    # 200x: 54 s wall for 3 h. The heading law (7.5) with gain 1/period needs the odometry-to-command
    # latency (x the rate, in sim s) well below the command period (one tick, 180 s): at 400x on the
    # loaded 2-core machine it was not (KL ratio 0.975; 200x: 0.667, lockstep 0.624; README).
    proc = _run(scenario, out_dir, '--dynamics', 'external', '--clock', 'wall', '--rate', '200')
    out = _finish(proc)
    assert proc.returncode == 0, out[-3000:]
    report = json.loads((out_dir / 'report.json').read_text())
    assert report['sim_time_s'] == pytest.approx(3 * 3600)
    assert report['kl_goal_final'] / report['kl_goal_initial'] < 0.8, report
    assert report['obstacle_violations'] == 0
