#!/usr/bin/env python3
"""Scaling through the real launcher: N robots at a fixed density of neighbours, one run per N.

For each N, writes :func:`scaled_scenario.scaled_scenario` (W grows with N, short horizon) to a
YAML file and runs ``doc-swarm run FILE --out DIR/N`` (default packing ``auto``), sampling the
resident memory of the launcher and every process below it twice a second. From report.json:
wall s per tick and per robot-tick (the monitor's wall time from the first tick to the last),
sim/wall, gossip deliveries (messages handed to robots) and wire bytes received per tick (at the
readers: one per host and cell topic), messages lost (sequence gaps), KL(℘̂‖g) final. Prints a
Markdown table, writes DIR/scaling.json and DIR/scaling.png. ``--scenario NAME`` runs a shipped
scenario with N robots instead (its full horizon unless ``--horizon``).

    nice -n 10 tools/with-env python bench/bench_scaling.py --agents 10 50 100 250 500 1000 --out runs/scaling
    tools/with-env python bench/bench_scaling.py --scenario ch7_currents --agents 500 --out runs/ch7_500
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from scaled_scenario import scaled_scenario  # noqa: E402


def _children() -> dict:
    """pid → child pids, from /proc."""
    kids: dict = {}
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f'/proc/{entry}/stat').read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(')', 1)[1].split()[1])
        kids.setdefault(ppid, []).append(int(entry))
    return kids


def tree_rss_mb(root: int) -> tuple:
    """(total RSS MB, process count) of ``root`` and all its descendants."""
    kids, todo, total, count = _children(), [root], 0.0, 0
    while todo:
        pid = todo.pop()
        todo.extend(kids.get(pid, []))
        try:
            for line in Path(f'/proc/{pid}/status').read_text().splitlines():
                if line.startswith('VmRSS:'):
                    total += int(line.split()[1]) / 1024.0
                    count += 1
        except OSError:
            continue
    return total, count


def scenario_for(n: int, horizon_h: float | None, name: str | None) -> dict:
    """``scaled_scenario(n)``, or the shipped scenario ``name`` with N robots (its own horizon unless
    ``horizon_h`` is given)."""
    if name is None:
        return scaled_scenario(n, horizon_h=1.5 if horizon_h is None else horizon_h)
    from doc_msgs_py.scenario_files import resolve_scenario_path
    scenario = yaml.safe_load(resolve_scenario_path(name).read_text())
    scenario['agents']['count'] = n
    if horizon_h is not None:
        scenario['time']['horizon'] = horizon_h
    return scenario


def run_one(n: int, out: Path, horizon_h: float | None, timeout: float, name: str | None = None) -> dict:
    scenario = scenario_for(n, horizon_h, name)
    path = out / f'{name or "scaled"}_{n}.yaml'
    path.write_text(yaml.safe_dump(scenario, sort_keys=False))
    run_dir = out / str(n)
    cmd = ['doc-swarm', 'run', str(path), '--out', str(run_dir), '--run-timeout', str(timeout),
           '--start-timeout', str(timeout)]
    started = time.monotonic()
    with open(out / f'launcher_{n}.log', 'w') as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        peak, peak_procs = 0.0, 0
        while proc.poll() is None:
            rss, count = tree_rss_mb(proc.pid)
            if rss > peak:
                peak, peak_procs = rss, count
            time.sleep(0.5)
    wall_total = time.monotonic() - started
    if proc.returncode != 0:
        return {'n': n, 'failed': f'exit {proc.returncode} (see {out}/launcher_{n}.log)', 'launcher_wall_s': wall_total}
    report = json.loads((run_dir / 'report.json').read_text())
    msgs = report.get('messages', {})
    tick = scenario['time']['tick'] * 3600.0
    ticks = round(report['sim_time_s'] / tick)
    wall = report['wall_time_s']
    return {
        'n': n, 'workspace_km': scenario['workspace']['x'][1], 'ticks': ticks,
        'wall_per_tick_s': wall / ticks, 'wall_per_robot_tick_ms': 1e3 * wall / ticks / n,
        'sim_per_wall': report['sim_time_s'] / wall, 'rss_peak_mb': peak, 'processes': peak_procs,
        'deliveries_per_tick': msgs.get('gossip_received', 0) / ticks,
        'sent_per_tick': msgs.get('gossip_sent', 0) / ticks,
        'wire_kb_per_tick': msgs.get('gossip_wire_bytes_received', 0) / ticks / 1e3,
        'sent_kb_per_tick': msgs.get('gossip_bytes_sent', 0) / ticks / 1e3,
        'lost': msgs.get('gossip_lost', 0), 'kl_final': report.get('kl_goal_final'),
        'kernels_known_min': report.get('kernels_known_min'), 'agents_lost': report.get('agents_lost'),
        'launcher_wall_s': wall_total,
    }


COLUMNS = [('N', 'n', '{}'), ('W km', 'workspace_km', '{:.0f}'), ('ticks', 'ticks', '{}'),
           ('wall s / tick', 'wall_per_tick_s', '{:.2f}'), ('ms / robot-tick', 'wall_per_robot_tick_ms', '{:.1f}'),
           ('sim / wall', 'sim_per_wall', '{:.0f}×'), ('RSS MB (procs)', 'rss_peak_mb', '{:.0f}'),
           ('deliveries / tick', 'deliveries_per_tick', '{:.0f}'), ('sent / tick', 'sent_per_tick', '{:.0f}'),
           ('kB sent / tick', 'sent_kb_per_tick', '{:.0f}'), ('kB received / tick', 'wire_kb_per_tick', '{:.0f}'),
           ('lost', 'lost', '{}'), ('KL final', 'kl_final', '{:.3f}'), ('kernels known min', 'kernels_known_min', '{}'),
           ('launcher s', 'launcher_wall_s', '{:.0f}')]


def table(rows: list) -> str:
    lines = ['| ' + ' | '.join(c[0] for c in COLUMNS) + ' |', '|' + '---|' * len(COLUMNS)]
    for r in rows:
        if 'failed' in r:
            lines.append(f"| {r['n']} | failed: {r['failed']} |")
            continue
        cells = []
        for _, key, fmt in COLUMNS:
            v = r.get(key)
            cells.append('–' if v is None else fmt.format(v))
        cells[6] = f"{r['rss_peak_mb']:.0f} ({r['processes']})"
        lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def plot(rows: list, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    ok = [r for r in rows if 'failed' not in r]
    n = [r['n'] for r in ok]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    axes[0].plot(n, [r['wall_per_robot_tick_ms'] for r in ok], 'o-')
    axes[0].set(xscale='log', xlabel='N', ylabel='wall ms per robot-tick', title='cost per robot-tick')
    axes[0].set_ylim(bottom=0)
    axes[1].plot(n, [r['rss_peak_mb'] / 1024 for r in ok], 'o-')
    axes[1].set(xscale='log', xlabel='N', ylabel='GB', title='total RSS of the run')
    axes[2].plot(n, [r['wire_kb_per_tick'] / r['n'] for r in ok], 'o-', label='kB received per robot-tick')
    axes[2].plot(n, [r['deliveries_per_tick'] / r['n'] for r in ok], 's-', label='deliveries per robot-tick')
    axes[2].set(xscale='log', xlabel='N', title='gossip per robot-tick')
    axes[2].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--agents', type=int, nargs='+', default=[10, 50, 100, 250, 500, 1000])
    ap.add_argument('--horizon', type=float, default=None,
                    help='sim hours (default: 1.5 for the scaled scenario, a named one\'s own)')
    ap.add_argument('--scenario', default=None,
                    help='a shipped scenario (e.g. ch7_currents) with N robots instead of the scaled one')
    ap.add_argument('--timeout', type=float, default=1800.0, help='wall s per run')
    ap.add_argument('--out', default='runs/scaling')
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    results_path = out / 'scaling.json'
    rows = json.loads(results_path.read_text()) if results_path.exists() else []
    for n in a.agents:
        row = run_one(n, out, a.horizon, a.timeout, a.scenario)
        rows = [r for r in rows if r['n'] != n] + [row]
        rows.sort(key=lambda r: r['n'])
        results_path.write_text(json.dumps(rows, indent=2) + '\n')
        print(json.dumps(row), flush=True)
    print(table(rows))
    plot(rows, out / 'scaling.png')
    print(f'wrote {results_path} and {out / "scaling.png"}')


if __name__ == '__main__':
    main()
