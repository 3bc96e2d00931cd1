"""Fault injection through the launcher (doc_swarm.faults, README "Faults"), real node processes.

A 10-robot quickstart variant, 2 robots per agent_host (5 processes, so 20 % of the robots is one
process), 4 h horizon, goal reachable within it. One fault-free run (module fixture, its gossip
captured) is the reference of every test."""
import json
import subprocess
import threading
import time

import numpy as np
import pytest

from doc_swarm import graph
from tests.conftest import DOMAIN_ID, processes_referring_to, write_scenario

pytestmark = [pytest.mark.ros, pytest.mark.scenario]

N = 10
HORIZON_S = 4 * 3600.0
CHANGES = {'agents.count': N, 'time.horizon': 4.0, 'time.tick': 0.1, 'grid.nx': 16, 'grid.ny': 16,
           'planner.max_iter': 40,
           'goal.gmm': [{'weight': 1.0, 'mean': [6.5, 2.0], 'cov': [[0.5, 0.0], [0.0, 0.5]]}]}
REPLAN_KL_RATIO = 1.25      # issue 14: with --replan, final KL <= 1.25 x the fault-free run's


@pytest.fixture(scope='module')
def scenario(tmp_path_factory):
    return write_scenario(tmp_path_factory.mktemp('faults'), **CHANGES)


def run_swarm(scenario, out, *options, capture: bool = False):
    """`doc-swarm run` (5 agent processes) → (report, pushes): with ``capture``, every push heard on
    the gossip cell topics during the run as (sender, stamp s, rows (n, 6) SI)."""
    command = graph.cli_command('run', str(scenario), '--agents-per-process', '2', '--out', str(out),
                                '--domain-id', str(DOMAIN_ID), *options)
    pushes, stop = [], threading.Event()
    spinner = None
    if capture:
        spinner = threading.Thread(target=_capture_pushes, args=(pushes, stop), daemon=True)
        spinner.start()
        time.sleep(1.0)
    try:
        result = subprocess.run(command, capture_output=True, text=True, timeout=600)
    finally:
        stop.set()
        if spinner is not None:
            spinner.join(timeout=10)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert processes_referring_to(out) == [], 'a node outlived the launcher'
    return json.loads((out / 'report.json').read_text()), pushes, result


def _capture_pushes(pushes, stop):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from doc_msgs_py.kernels import PUSH
    from doc_msgs_py import codecs, topics
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('push_capture', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def on_message(msg):
        wire = codecs.decode_kernel_message(msg)
        if wire.kind == PUSH:
            pushes.append((wire.sender_id, wire.stamp, wire.rows))
    # workspace 10 km, cells of comm_radius 4 km: cells 0..2; a margin of one cell around them
    for cx in range(-1, 4):
        for cy in range(-1, 4):
            node.create_subscription(topics.GOSSIP_CELL.msg_type, topics.gossip_cell_topic(cx, cy), on_message,
                                     topics.GOSSIP_CELL.qos)
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


def consistency(scenario, out, pushes, last_fraction: float = 0.25) -> dict:
    """ε-consistency of the agents' kernel sets: for every push sent in the last quarter of the
    horizon, L1 = Σ|℘̂_i − ℘̂_c|·A between the KDE of the kernel rows the sender held (its estimate,
    (5.10)) and the centralised KDE of the true positions at that tick (trajectory.npz); and the age
    of those rows in ticks."""
    from doc_msgs_py.scenario import parse_scenario
    import yaml
    from doc_planner.kde import kde_on_grid
    s = parse_scenario(yaml.safe_load(scenario.read_text()))
    data = np.load(out / 'trajectory.npz')
    times, positions = data['t'], data['positions']
    L, h = s.units.length, s.agents.kde_bandwidth / s.units.length
    x0, x1, y0, y1 = (v / L for v in s.workspace)
    gx = x0 + (np.arange(s.nx) + 0.5) * (x1 - x0) / s.nx
    gy = y0 + (np.arange(s.ny) + 0.5) * (y1 - y0) / s.ny
    area = (x1 - x0) / s.nx * (y1 - y0) / s.ny

    def kde(xy):
        p, _ = kde_on_grid(gx, gy, xy, h)
        return p / (p.sum() * area)
    l1, ages, complete = [], [], []
    for sender, stamp, rows in pushes:
        if stamp < (1 - last_fraction) * s.time.horizon:
            continue
        k = int(np.argmin(np.abs(times - stamp)))
        if abs(times[k] - stamp) > 1e-6:
            continue
        true_xy = positions[k][np.isfinite(positions[k]).all(axis=1)] / L
        l1.append(float(np.abs(kde(rows[:, 2:4] / L) - kde(true_xy)).sum() * area))
        ages.append(float(np.mean(stamp - rows[:, 1])) / s.time.tick)
        complete.append(rows.shape[0] == true_xy.shape[0])
    return {'pushes': len(l1), 'l1_median': float(np.median(l1)), 'l1_max': float(np.max(l1)),
            'age_ticks_mean': float(np.mean(ages)), 'complete_fraction': float(np.mean(complete))}


@pytest.fixture(scope='module')
def fault_free(scenario, tmp_path_factory):
    out = tmp_path_factory.mktemp('fault_free')
    report, pushes, _ = run_swarm(scenario, out, capture=True)
    assert report['agents_lost'] == 0
    return out, report, pushes


def test_kill_20_percent_at_mid_horizon_with_replanning(scenario, fault_free, tmp_path):
    """One agent_host of two robots (20 %) is SIGKILLed at t = T/2: the run completes, agents_lost
    says 2 and names them; the planner replans for the 8 survivors; final KL(℘̂‖g) ≤ 1.25 × the
    fault-free run's."""
    _, reference, _ = fault_free
    report, _, result = run_swarm(scenario, tmp_path / 'run', '--kill-agents', f'0.2@{HORIZON_S / 2:g}', '--replan')
    assert report['agents_lost'] == 2, report['agents_lost_names']
    assert report['agents_lost_names'] == ['/robot_8/state', '/robot_9/state']
    killed = report['faults']['killed']
    assert killed['robots'] == [8, 9] and killed['processes'] == ['agents_8-9'] and killed['target_robots'] == 2
    assert killed['at_s'] >= HORIZON_S / 2
    replans = report['faults']['replans']
    assert replans and replans[0]['reason'] == 'robots_lost' and replans[0]['planned_agents'] == 8
    assert replans[0]['replanned_at_s'] >= killed['at_s']
    assert 'killed 2 of 10 robots' in result.stderr
    print(f"KL final: fault-free {reference['kl_goal_final']:.4g}, killed 20 % + replan "
          f"{report['kl_goal_final']:.4g} (replanned at {replans[0]['replanned_at_s']:g} s in "
          f"{replans[0]['wall_s']:.1f} s wall)")
    assert report['kl_goal_final'] <= REPLAN_KL_RATIO * reference['kl_goal_final'], (report['kl_goal_final'],
                                                                                    reference['kl_goal_final'])


def test_planner_killed_and_restarted_mid_run(scenario, fault_free, tmp_path):
    """SIGKILL the planner at T/2, start it again on plan.npz: the run completes with every robot,
    the restarted planner republishes plan v0 (agents re-adopt the same version) and the swarm ends
    as close to g as without the fault (the plan never changed: within 25 %)."""
    _, reference, _ = fault_free
    out = tmp_path / 'run'
    report, _, result = run_swarm(scenario, out, '--restart-planner', f'{HORIZON_S / 2:g}')
    assert report['agents_lost'] == 0 and report['agent_processes_lost'] == []
    restart = report['faults']['planner_restart']
    assert report['faults']['planner_restarted_at_s'] >= HORIZON_S / 2
    assert restart['plan_file'].endswith('plan.npz') and restart['plan_version'] == 0
    assert 'published plan v0' in (out / 'logs' / 'planner_restarted.log').read_text()
    assert 'killed the planner' in result.stderr
    host_log = (out / 'logs' / 'agents_0-1.log').read_text()
    assert host_log.count('following plan v0') >= 2 * 2, 'the hosted robots did not re-adopt the restarted plan'
    assert 'Traceback' not in host_log
    assert report['kl_goal_final'] <= REPLAN_KL_RATIO * reference['kl_goal_final']


def test_gossip_still_reaches_consistency_with_30_percent_loss(scenario, fault_free, tmp_path):
    """--gossip-drop 0.3: every agent drops 30 % of the gossip it receives (seeded). The run
    completes; in the last quarter of the horizon the kernel sets the agents push hold every robot
    and their KDE stays within ε of the centralised KDE of the true positions (L1 ≤ 0.25 in median,
    and at most twice the lossless run's median + 0.05): printed for both runs."""
    ref_out, reference, ref_pushes = fault_free
    out = tmp_path / 'run'
    report, pushes, _ = run_swarm(scenario, out, '--gossip-drop', '0.3', capture=True)
    assert report['agents_lost'] == 0
    assert report['messages'].get('gossip_fault_dropped', 0) > 0.2 * report['messages']['gossip_received']
    lossless, lossy = consistency(scenario, ref_out, ref_pushes), consistency(scenario, out, pushes)
    print(f'lossless {lossless}\n30 % drop {lossy}')
    assert lossy['pushes'] > 0 and lossless['pushes'] > 0
    assert lossy['complete_fraction'] == 1.0
    assert lossy['l1_median'] <= 0.25
    assert lossy['l1_median'] <= 2 * lossless['l1_median'] + 0.05
