"""Two real node processes on the isolated domain: the planner publishes a plan latched, and a
subscriber process started only after the plan was published still receives it."""
import json

import numpy as np
import pytest

from doc_msgs_py import codecs, topics
from doc_planner.plan_io import save_plan
from doc_swarm import graph
from tests.conftest import spin_until

pytestmark = pytest.mark.ros


def _write_plan(tmp_path):
    nx, ny, k1 = 8, 6, 3
    x = (np.arange(nx) + 0.5) * 100.0
    y = (np.arange(ny) + 0.5) * 100.0
    xx, yy = np.meshgrid(x, y)
    frames = [np.exp(-((xx - cx) ** 2 + (yy - 300.0) ** 2) / (2 * 150.0 ** 2)) for cx in (200, 400, 600)]
    density = np.array([f / (f.sum() * 100.0 * 100.0) for f in frames])
    save_plan(tmp_path, {'t': np.array([0.0, 60.0, 120.0]), 'x': x, 'y': y, 'density': density,
                         'velocity': np.zeros((k1 - 1, 2, ny, nx)), 'obstacle_mask': np.zeros((ny, nx), bool)},
              {'J': 0.0})
    return tmp_path / 'plan.npz', density


def test_late_joiner_receives_latched_plan(tmp_path, processes, ros_node):
    plan_file, density = _write_plan(tmp_path)
    status = []
    ros_node.create_subscription(topics.PLANNER_STATUS.msg_type, topics.PLANNER_STATUS.name,
                                 lambda m: status.append(codecs.decode_report(m)), topics.PLANNER_STATUS.qos)
    planner = processes('planner', graph.planner(None, plan_file=plan_file, plan_version=5).command())
    assert spin_until(ros_node, lambda: any(s.message == 'done' for s in status), timeout=60), planner.log_tail()

    # Only now does the second process start: it can only get the plan through transient_local.
    echo = processes('echo', graph.cli_command('topics', 'echo', topics.PLAN.name, '--once', '--timeout', '60'))
    assert echo.popen.wait(timeout=90) == 0, echo.log_tail()
    lines = [ln for ln in echo.log_path.read_text().splitlines() if ln.startswith('{')]
    view = json.loads(lines[0])
    assert view['version'] == 5 and view['frames'] == 3 and (view['nx'], view['ny']) == (8, 6)
    assert view['x'] == [0.0, 800.0] and view['y'] == [0.0, 600.0]
    assert view['mass'][0] == pytest.approx(1.0, abs=1e-9)
    assert planner.poll() is None, 'planner must keep running after publishing'


def test_planner_failure_is_a_status_not_a_crash(tmp_path, processes, ros_node):
    status = []
    ros_node.create_subscription(topics.PLANNER_STATUS.msg_type, topics.PLANNER_STATUS.name,
                                 lambda m: status.append(codecs.decode_report(m)), topics.PLANNER_STATUS.qos)
    planner = processes('planner', graph.planner(None, plan_file=tmp_path / 'missing.npz').command())
    assert spin_until(ros_node, lambda: any(s.level == 'error' for s in status), timeout=60), planner.log_tail()
    assert 'failed' in status[-1].message
    assert planner.poll() is None


def test_a_plan_stopped_at_its_iteration_limit_is_a_warning(tmp_path, processes, ros_node):
    """The planner solves (direct, max_iter = 1): its final status is still 'done' (the launcher waits
    for it) but at level WARN, with stopped_at_iteration_limit = 1 and feasible = 1 (the published
    frames are the FV propagation of the control); plan.json gives the reason."""
    from tests.conftest import write_scenario
    scenario = write_scenario(tmp_path, **{'grid.nx': 10, 'grid.ny': 10, 'time.horizon': 3.0, 'time.plan_dt': 1.0,
                                           'planner.max_iter': 1, 'planner.method': 'direct', 'planner.components': 2})
    status = []
    ros_node.create_subscription(topics.PLANNER_STATUS.msg_type, topics.PLANNER_STATUS.name,
                                 lambda m: status.append(codecs.decode_report(m)), topics.PLANNER_STATUS.qos)
    planner = processes('planner', graph.planner(scenario, save_dir=tmp_path / 'out').command())
    assert spin_until(ros_node, lambda: any(s.message == 'done' for s in status), timeout=120), planner.log_tail()
    done = [s for s in status if s.message == 'done'][-1]
    assert done.level == 'warn'
    assert done.values['stopped_at_iteration_limit'] == 1.0 and done.values['feasible'] == 1.0
    summary = json.loads((tmp_path / 'out' / 'plan.json').read_text())
    assert 'stopped at the iteration limit (1)' in summary['warnings']
    assert summary['stopped_at_iteration_limit'] is True and len(summary['fv_mismatch']) == 3
