#!/usr/bin/env python3
"""Agents as one process each vs packed into agent_host processes: memory and lockstep tick rate.

Starts N real agent nodes (policy doc, a static plan published by the planner from a plan file)
and the sim_clock on an isolated domain, runs a fixed number of lockstep ticks, and prints the
summed resident memory of the agent processes and wall seconds per tick, for each packing.

    tools/with-env python bench/bench_agent_processes.py [--agents 24] [--per-process 1 8 24] [--ticks 40]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from doc_swarm import procs  # noqa: E402
from doc_planner.plan_io import save_plan  # noqa: E402
from doc_swarm import graph  # noqa: E402


def rss_mb(pid: int) -> float:
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith('VmRSS:'):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return 0.0


def group_rss_mb(proc) -> float:
    """RSS of a process and its children (a `ros2 run` wrapper starts the node as a child)."""
    pids = [p for p in os.listdir('/proc') if p.isdigit()]
    total = 0.0
    for p in pids:
        try:
            if os.getpgid(int(p)) == proc.popen.pid:
                total += rss_mb(int(p))
        except OSError:
            continue
    return total


def run_case(n: int, per_process: int, ticks: int, scratch: Path, domain: int) -> dict:
    import rclpy
    from doc_msgs_py import codecs, topics
    scenario = yaml.safe_load((REPO / 'scenarios' / 'quickstart.yaml').read_text())
    scenario['agents']['count'] = n
    scenario['time'].update(horizon=ticks * 0.05, plan_dt=ticks * 0.05 / 4)
    path = scratch / f'bench_{per_process}.yaml'
    path.write_text(yaml.safe_dump(scenario))
    x = (np.arange(24) + 0.5) * 10_000 / 24
    xx, yy = np.meshgrid(x, x)
    blob = np.exp(-((xx - 8000) ** 2 + (yy - 8000) ** 2) / (2 * 800.0 ** 2))
    blob /= blob.sum() * (x[1] - x[0]) ** 2
    save_plan(scratch, {'t': np.linspace(0, ticks * 180.0, 5), 'x': x, 'y': x, 'density': np.repeat(blob[None], 5, 0),
                        'velocity': np.zeros((4, 2, 24, 24)), 'obstacle_mask': np.zeros((24, 24), bool)}, {})
    env = procs.isolated_ros_env(domain, scratch / f'ros_{per_process}', own_home=False)
    os.environ.update({k: env[k] for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE')})
    started = [procs.start_process('planner', graph.planner(None, plan_file=scratch / 'plan.npz').command(), env,
                                   scratch / 'logs')]
    agents = [procs.start_process(node.name, node.command(), env, scratch / 'logs')
              for node in graph.agents(path, range(n), per_process)]
    started += agents
    rclpy.init()
    node = rclpy.create_node('bench_watch')
    clock = []
    node.create_subscription(topics.CLOCK.msg_type, topics.CLOCK.name,
                             lambda m: clock.append((time.monotonic(), codecs.decode_clock(m))), topics.CLOCK.qos)
    started.append(procs.start_process('sim_clock', graph.sim_clock(path, n, wait_for_monitor=False).command(), env,
                                       scratch / 'logs'))
    try:
        horizon = ticks * 180.0
        deadline = time.monotonic() + 600
        while not (clock and clock[-1][1] >= horizon) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        moving = [(w, t) for w, t in clock if t > 0]
        memory = sum(group_rss_mb(p) for p in agents)
        per_tick = (moving[-1][0] - moving[0][0]) / max(len({t for _, t in moving}) - 1, 1)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        procs.stop_processes(started)
    return {'agents': n, 'per_process': per_process, 'processes': len(agents), 'agent_rss_mb': memory,
            'rss_per_agent_mb': memory / n, 'wall_s_per_tick': per_tick}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--agents', type=int, default=24)
    parser.add_argument('--per-process', type=int, nargs='+', default=[1, 8, 24])
    parser.add_argument('--ticks', type=int, default=40)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, k in enumerate(args.per_process):
            rows.append(run_case(args.agents, k, args.ticks, Path(tmp), procs.default_domain_id() + i % 3))
    base = rows[0]
    print(f'{"agents":>6} {"per proc":>8} {"procs":>5} {"agent RSS MB":>12} {"MB/agent":>8} {"s/tick":>7} '
          f'{"mem vs first":>12} {"tick vs first":>13}')
    for r in rows:
        print(f'{r["agents"]:>6} {r["per_process"]:>8} {r["processes"]:>5} {r["agent_rss_mb"]:>12.0f} '
              f'{r["rss_per_agent_mb"]:>8.1f} {r["wall_s_per_tick"]:>7.3f} '
              f'{r["agent_rss_mb"] / base["agent_rss_mb"]:>12.2f} {r["wall_s_per_tick"] / base["wall_s_per_tick"]:>13.2f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
