"""One swarm from two launchers: `doc-swarm run --robots 0:2` (planner, monitor, sim_clock, robots 0..2)
and `doc-swarm agents --robots 3:5` (robots 3..5 only), each in its own process group, on one domain."""
import json
import os
import signal
import subprocess

import numpy as np
import pytest

from doc_swarm import graph
from tests.conftest import DOMAIN_ID, processes_referring_to, write_scenario

pytestmark = [pytest.mark.ros, pytest.mark.scenario]


def test_two_launchers_run_one_swarm_and_one_report_covers_every_robot(tmp_path):
    scenario = write_scenario(tmp_path, **{'agents.count': 6, 'time.horizon': 2.0, 'time.plan_dt': 0.5})
    main_out, share_out = tmp_path / 'main', tmp_path / 'share'
    common = ['--domain-id', str(DOMAIN_ID), '--agents-per-process', '3']
    launchers = [subprocess.Popen(graph.cli_command(command, scenario, '--robots', robots, '--out', out, *common),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        for command, robots, out in (('run', '0:2', main_out), ('agents', '3:5', share_out))]
    try:
        outputs = [p.communicate(timeout=600)[0] for p in launchers]
    finally:
        for p in launchers:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
    assert [p.returncode for p in launchers] == [0, 0], '\n'.join(o[-2000:] for o in outputs)
    report = json.loads((main_out / 'report.json').read_text())
    assert report['agents'] == 6 and report['agents_lost'] == 0 and report['agents_never_heard'] == 0
    positions = np.load(main_out / 'trajectory.npz')['positions']      # (T, N, 2): every robot at every tick
    assert positions.shape[1] == 6 and np.isfinite(positions).all()
    assert report['kl_goal_final'] < report['kl_goal_initial']
    assert 'robots 3..5 stopped' in outputs[1]
    assert not (share_out / 'report.json').exists()                 # one report, by the monitor's launcher
    assert processes_referring_to(main_out) == [] and processes_referring_to(share_out) == []
