"""`doc-swarm compare SCENARIO --policies doc,sgd,... [--methods indirect,direct] [--repeats R]`.

Runs every policy (and planner method for `doc`) on the same scenario and seeds through the real
launcher (one `doc-swarm run` per case), then prints and writes a table in the seed's form — cost J
of the agents (as the monitor scores them) and of the plan (`doc`), KL or track detections, planner run time and peak memory — as mean ± std over repeats, with the
seed's own numbers beside ours where the scenario reproduces one of its tables, and a bar chart.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from doc_msgs_py.policies import POLICIES, policy_info

from . import graph
from .procs import die_with_parent

# The seed's numbers (Tables 7.1, 8.1, 8.2), keyed by scenario name → row label → {column: value}.
SEED_TABLES = {
    'ch7_currents': {'doc-direct': {'J': 78.79, 'runtime_h': 58.31, 'memory_gb': 3.75},
                     'doc-indirect': {'J': 67.16, 'runtime_h': 11.44, 'memory_gb': 4.62},
                     'sgd': {'J': 134.98, 'runtime_h': 0.095, 'memory_gb': 0.02}},
    'ch8_coverage': {'doc': {'J': -13.80, 'detections': 998}, 'uniform': {'J': -5.03, 'detections': 488},
                     'grid': {'J': -6.25, 'detections': 549}, 'random': {'J': -3.95, 'detections': 454}},
    'ch8_coverage_obstacles': {'doc': {'J': -5.96, 'detections': 933}, 'sgd': {'J': -0.88, 'detections': 847},
                               'uniform': {'J': 3.20, 'detections': 387}, 'grid': {'J': 2.64, 'detections': 421},
                               'random': {'J': 2.84, 'detections': 395}},
}


def cases(policies, methods):
    for policy in policies:
        for method in (methods if policy_info(policy).planned else [None]):
            yield policy, method, f'{policy}-{method}' if method else policy


def run_case(args, policy, method, label, repeat) -> dict:
    out = Path(args.out) / f'{label}-r{repeat}'
    cmd = graph.cli_command(*[
        'run', args.scenario, '--policy', policy, '--seed', str(args.seed + repeat), '--out', str(out),
        '--agents-per-process', str(args.agents_per_process),
        *(['--method', method] if method else []), *(['--agents', str(args.agents)] if args.agents else []),
        *(['--domain-id', str(args.domain_id)] if args.domain_id is not None else [])])
    # The run (and through it its nodes) gets SIGTERM if this process dies, even by SIGKILL.
    result = subprocess.run(cmd, capture_output=True, text=True,
                            preexec_fn=die_with_parent if os.name == 'posix' else None)
    if result.returncode != 0:
        tail = (result.stderr or result.stdout).strip().splitlines()[-3:]
        return {'label': label, 'repeat': repeat, 'failed': ' / '.join(tail)}
    report = json.loads((out / 'report.json').read_text())
    plan = json.loads((out / 'plan.json').read_text()) if (out / 'plan.json').exists() else {}
    return {'label': label, 'repeat': repeat, 'J': report['cost_J'], 'kl_goal_final': report['kl_goal_final'],
            'kl_goal_initial': report['kl_goal_initial'], 'coverage_mean': report['coverage_mean'],
            'obstacle_violations': report['obstacle_violations'], 'agents_lost': report['agents_lost'],
            'detections': report['track_detections'], 'targets': report['track_targets'],
            'robots_trapped_fraction': report.get('robots_trapped_fraction'),
            'plan_J': plan.get('J'), 'planner_runtime_s': plan.get('runtime_s', 0.0),
            'planner_peak_mb': plan.get('peak_memory_mb', 0.0),
            'wall_s': report.get('launcher_wall_time_s')}


def summarize(rows, labels) -> list:
    table = []
    for label in labels:
        ok = [r for r in rows if r['label'] == label and 'failed' not in r]
        failed = [r['failed'] for r in rows if r['label'] == label and 'failed' in r]
        entry = {'label': label, 'runs': len(ok), 'failed': failed}
        for key in ('J', 'plan_J', 'kl_goal_final', 'detections', 'robots_trapped_fraction', 'planner_runtime_s',
                    'planner_peak_mb', 'wall_s'):
            values = [r[key] for r in ok if r.get(key) is not None]
            if values:
                entry[key] = (float(np.mean(values)), float(np.std(values)))
        table.append(entry)
    return table


def print_table(table, scenario_name: str) -> None:
    seed = SEED_TABLES.get(scenario_name, {})
    fmt = lambda v: '—' if v is None else f'{v[0]:.4g} ± {v[1]:.2g}'  # noqa: E731
    print(f'{"policy":<14} {"J (agents)":>18} {"J (plan)":>18} {"KL final":>16} {"detections":>16} '
          f'{"plan s":>12} {"plan MB":>10}  seed')
    for e in table:
        ref = seed.get(e['label'], {})
        ref_text = ', '.join(f'{k} {v}' for k, v in ref.items()) or ''
        print(f'{e["label"]:<14} {fmt(e.get("J")):>18} {fmt(e.get("plan_J")):>18} {fmt(e.get("kl_goal_final")):>16} '
              f'{fmt(e.get("detections")):>16} {fmt(e.get("planner_runtime_s")):>12} '
              f'{fmt(e.get("planner_peak_mb")):>10}  {ref_text}')
        for reason in e['failed']:
            print(f'{"":<14} failed: {reason}')


def bar_chart(table, path: Path, scenario_name: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    rows = [e for e in table if 'J' in e]
    fig, ax = plt.subplots(figsize=(1.4 * max(len(rows), 3) + 2, 4), constrained_layout=True)
    ax.bar([e['label'] for e in rows], [e['J'][0] for e in rows], yerr=[e['J'][1] for e in rows], capsize=4,
           label='ours')
    seed = SEED_TABLES.get(scenario_name, {})
    ref = [(i, seed[e['label']]['J']) for i, e in enumerate(rows) if 'J' in seed.get(e['label'], {})]
    if ref:
        ax.scatter([i for i, _ in ref], [v for _, v in ref], color='black', marker='_', s=600, label='seed')
    ax.set(ylabel='cost J', title=f'{scenario_name}: cost by policy')
    ax.legend()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cmd_compare(args) -> int:
    from doc_msgs_py.scenario_files import load_named_scenario
    scenario = load_named_scenario(args.scenario)      # ScenarioError → exit 2 before anything runs
    policies = [p for p in args.policies.split(',') if p]
    for p in policies:
        if p not in POLICIES:
            print(f'doc-swarm compare: --policies: {p!r} is not one of {",".join(POLICIES)}', file=sys.stderr)
            return 2
    methods = [m for m in args.methods.split(',') if m]
    labels = [label for _, _, label in cases(policies, methods)]
    rows = []
    for repeat in range(args.repeats):
        for policy, method, label in cases(policies, methods):
            print(f'[{label} r{repeat}] running ...', flush=True)
            rows.append(run_case(args, policy, method, label, repeat))
    table = summarize(rows, labels)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'compare.json').write_text(json.dumps({'scenario': scenario.name, 'rows': rows, 'table': table,
                                                  'seed_table': SEED_TABLES.get(scenario.name)}, indent=2) + '\n')
    print_table(table, scenario.name)
    bar_chart(table, out / 'compare.png', scenario.name)
    print(f'wrote {out / "compare.json"} and {out / "compare.png"}')
    return 0 if all('failed' not in r for r in rows) else 1


def add_parser(sub) -> None:
    p = sub.add_parser('compare', help='run several policies/methods on one scenario and tabulate')
    p.add_argument('scenario')
    p.add_argument('--policies', default=','.join(POLICIES), help=f'comma-separated, of {",".join(POLICIES)}')
    p.add_argument('--methods', default='indirect', help='planner methods for doc, e.g. direct,indirect')
    p.add_argument('--repeats', type=int, default=1)
    p.add_argument('--agents', type=int)
    p.add_argument('--seed', type=int, default=1, help='seed of repeat 0; repeat r uses seed + r')
    p.add_argument('--agents-per-process', default='auto', help="as for run: an integer or 'auto'")
    p.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID for every run (they run one after another)')
    p.add_argument('--out', required=True)
    p.set_defaults(func=cmd_compare)
