#!/usr/bin/env python3
"""Generalisation benchmark: DOC against every baseline on random scenarios (`doc-swarm generate`).

Each scenario (:func:`doc_swarm.generate.generate_scenario`, seeds seed0, seed0 + 1, ...) is planned
once and run with every policy in-process (:mod:`doc_swarm.inprocess`: the nodes' code, the
monitor's scorer); ``--launcher K`` also runs the first K of each kind through the real launcher
(`doc-swarm run FILE --policy doc`) and prints both reports side by side.

Per scenario it prints a row; at the end the aggregates and the targets of issue 12 with the measured
values:

* navigation (doc, sgd, assignment and navfn when the policy registry has it): KL(℘̂(T)‖g)/KL(℘̂(0)‖g);
  J of doc / J of the best baseline; obstacle violations (agent-ticks inside an obstacle); robots
  trapped (ended > 2 kernel widths from every cell where g > 1 % of its peak, the scorer's rule).
  Targets: DOC KL ratio ≤ 0.1 in ≥ 90 % of scenarios, J below every baseline's in ≥ 90 %, 0 violations.
* coverage (doc, sgd, assignment, uniform, grid, random): J and track detections. Targets: DOC's J
  below sgd's and assignment's (the policies that start from ℘0) in ≥ 90 %, detections ≥ sgd's.

    PYTHONPATH=src/doc_msgs_py:src/doc_planner:src/doc_agents tools/with-env \\
        python bench/bench_generalisation.py --kind both --count 30 --out runs/generalisation

``--budget S``: start no new scenario after S wall seconds (the rows finished are reported, with
their count per kind). At most 2 worker processes (``--workers``).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
for pkg in ('doc_msgs_py', 'doc_planner', 'doc_agents', 'doc_swarm'):
    sys.path.insert(0, str(REPO / 'src' / pkg))

NAV_BASELINES = ('sgd', 'assignment', 'navfn')
COV_POLICIES = ('doc', 'sgd', 'assignment', 'uniform', 'grid', 'random')
FROM_P0 = ('sgd', 'assignment')        # coverage policies that start from ℘0 like DOC
KL_TARGET, SHARE_TARGET = 0.1, 0.9


def known_policies() -> tuple:
    """The policy registry's names (doc_msgs_py.policies), or the scenario schema's before it existed."""
    try:
        from doc_msgs_py.policies import POLICIES
    except ImportError:
        from doc_msgs_py.scenario import POLICIES
    return tuple(POLICIES)


def policies_for(kind: str) -> tuple:
    names = known_policies()
    if kind == 'navigation':
        return ('doc',) + tuple(p for p in NAV_BASELINES if p in names)
    return tuple(p for p in COV_POLICIES if p in names)


def run_one(kind: str, seed: int, agents: int | None) -> dict:
    """Plan once, run every policy of ``kind``; one row of numbers (JSON-able)."""
    from doc_swarm.inprocess import make_plan, run_scenario, static_goal, with_agents
    from doc_msgs_py.scenario import parse_scenario
    from doc_swarm.generate import generate_scenario
    mapping = generate_scenario(kind, seed)
    s = with_agents(parse_scenario(mapping), agents)
    started = time.perf_counter()
    plan = make_plan(s)
    goal = static_goal(s) if s.goal is None else None
    runs = {}
    for policy in policies_for(kind):
        try:
            r = run_scenario(s, policy, plan=plan, goal_density=goal)
        except Exception as exc:       # reported in the row, left out of the aggregates
            runs[policy] = {'error': repr(exc)}
            continue
        rep = r.report
        runs[policy] = {k: rep.get(k) for k in ('kl_goal_initial', 'kl_goal_final', 'cost_J', 'cost_terms',
                                                 'track_detections', 'track_targets', 'obstacle_violations',
                                                 'robots_trapped', 'robots_trapped_fraction', 'coverage_mean')}
        runs[policy]['run_wall_s'] = r.run_wall_s
        if rep.get('kl_goal_initial'):
            runs[policy]['kl_ratio'] = rep['kl_goal_final'] / rep['kl_goal_initial']
    return {
        'kind': kind, 'seed': seed, 'name': s.name, 'agents': s.agents.count, 'model': s.agents.model,
        'workspace_km': [mapping['workspace']['x'][1], mapping['workspace']['y'][1]],
        'obstacles': len(s.obstacles), 'currents': bool(s.currents), 'noise': s.agents.noise_sigma > 0,
        'horizon_h': mapping['time']['horizon'], 'plan_J': plan.summary['J'], 'plan_wall_s': plan.wall_s,
        'plan_iterations': plan.summary['iterations'], 'wall_s': time.perf_counter() - started, 'runs': runs,
    }


def judge(row: dict) -> dict:
    """Per-scenario verdicts of the issue's targets."""
    runs = {p: v for p, v in row['runs'].items() if 'error' not in v}
    doc = runs['doc']
    base = {p: v for p, v in runs.items() if p != 'doc'}
    if row['kind'] == 'navigation':
        best = min(base, key=lambda p: base[p]['cost_J'])
        return {'doc_kl_ok': doc['kl_ratio'] <= KL_TARGET,
                'doc_J_below_all': all(doc['cost_J'] < v['cost_J'] for v in base.values()),
                'best_baseline': best, 'J_ratio_best': doc['cost_J'] / base[best]['cost_J']}
    rivals = {p: v for p, v in base.items() if p in FROM_P0}
    return {'doc_J_below_p0': all(doc['cost_J'] < v['cost_J'] for v in rivals.values()),
            'doc_J_below_all': all(doc['cost_J'] < v['cost_J'] for v in base.values()),
            'doc_detections_ge_sgd': doc['track_detections'] >= runs['sgd']['track_detections']}


def row_line(row: dict) -> str:
    runs = {p: v for p, v in row['runs'].items() if 'error' not in v}
    v = row['verdict']
    head = (f"{row['kind'][:3]} seed {row['seed']:>3} N {row['agents']:>2} {row['model'][:3]} "
            f"obs {row['obstacles']} {'cur' if row['currents'] else '   '} {'noi' if row['noise'] else '   '} "
            f"T {row['horizon_h']:>4g} h |")
    if row['kind'] == 'navigation':
        cells = ' '.join(f"{p} KL {r['kl_ratio']:.3f} J {r['cost_J']:8.1f} v {r['obstacle_violations']} "
                         f"tr {r['robots_trapped']} |" for p, r in runs.items())
        return f"{head} {cells} J doc/best {v['J_ratio_best']:.3f} ({v['best_baseline']})"
    cells = ' '.join(f"{p} J {r['cost_J']:7.3f} d {r['track_detections']:>4} |" for p, r in runs.items())
    return f"{head} {cells}"


def aggregates(rows: list) -> dict:
    out = {}
    for kind in ('navigation', 'coverage'):
        rs = [r for r in rows if r['kind'] == kind]
        if not rs:
            continue
        pols = list(rs[0]['runs'])
        a = {'scenarios': len(rs), 'seeds': sorted(r['seed'] for r in rs)}
        per = {}
        for p in pols:
            vals = [r['runs'][p] for r in rs if 'error' not in r['runs'].get(p, {'error': 1})]
            if not vals:
                continue
            per[p] = {'J_mean': _mean([v['cost_J'] for v in vals]),
                      'violations_total': sum(v['obstacle_violations'] for v in vals),
                      'scenarios_with_violations': sum(v['obstacle_violations'] > 0 for v in vals)}
            if kind == 'navigation':
                ratios = sorted(v['kl_ratio'] for v in vals)
                per[p].update(kl_ratio_median=ratios[len(ratios) // 2], kl_ratio_mean=_mean(ratios),
                              share_kl_ratio_le_0_1=_mean([x <= KL_TARGET for x in ratios]),
                              trapped_total=sum(v['robots_trapped'] or 0 for v in vals),
                              trapped_fraction_mean=_mean([v['robots_trapped_fraction'] or 0.0 for v in vals]))
            else:
                per[p].update(detections_mean=_mean([v['track_detections'] for v in vals]))
        a['policies'] = per
        verdicts = [r['verdict'] for r in rs]
        if kind == 'navigation':
            a['share_doc_kl_ratio_le_0_1'] = _mean([v['doc_kl_ok'] for v in verdicts])
            a['share_doc_J_below_every_baseline'] = _mean([v['doc_J_below_all'] for v in verdicts])
            a['J_ratio_best_median'] = sorted(v['J_ratio_best'] for v in verdicts)[len(verdicts) // 2]
            a['doc_obstacle_violations'] = per['doc']['violations_total']
            a['doc_losses'] = [r['seed'] for r in rs if not (r['verdict']['doc_kl_ok'] and r['verdict']['doc_J_below_all'])]
        else:
            a['share_doc_J_below_sgd_and_assignment'] = _mean([v['doc_J_below_p0'] for v in verdicts])
            a['share_doc_J_below_every_policy'] = _mean([v['doc_J_below_all'] for v in verdicts])
            a['share_doc_detections_ge_sgd'] = _mean([v['doc_detections_ge_sgd'] for v in verdicts])
            a['doc_losses'] = [r['seed'] for r in rs if not (r['verdict']['doc_J_below_p0']
                                                             and r['verdict']['doc_detections_ge_sgd'])]
        out[kind] = a
    return out


def _mean(values) -> float:
    values = [float(v) for v in values]
    return sum(values) / len(values) if values else math.nan


def print_aggregates(agg: dict) -> None:
    for kind, a in agg.items():
        print(f'\n== {kind}: {a["scenarios"]} scenarios (seeds {a["seeds"][0]}..{a["seeds"][-1]}, '
              f'{len(a["seeds"])} run)')
        for p, v in a['policies'].items():
            extra = (f"KL ratio median {v['kl_ratio_median']:.3f} mean {v['kl_ratio_mean']:.3f} "
                     f"(≤ 0.1 in {100 * v['share_kl_ratio_le_0_1']:.0f} %), trapped {v['trapped_total']} "
                     f"(mean fraction {v['trapped_fraction_mean']:.3f})" if kind == 'navigation'
                     else f"detections mean {v['detections_mean']:.1f}")
            print(f"  {p:<10} J mean {v['J_mean']:10.3f}  violations {v['violations_total']} "
                  f"(in {v['scenarios_with_violations']} scenarios)  {extra}")
        if kind == 'navigation':
            print(f"  target DOC KL ratio ≤ 0.1 in ≥ 90 %: measured {100 * a['share_doc_kl_ratio_le_0_1']:.0f} %")
            print(f"  target DOC J below every baseline in ≥ 90 %: measured "
                  f"{100 * a['share_doc_J_below_every_baseline']:.0f} % (median J doc/best {a['J_ratio_best_median']:.3f})")
            print(f"  target 0 obstacle violations (DOC): measured {a['doc_obstacle_violations']}")
        else:
            print(f"  target DOC J below sgd and assignment in ≥ 90 %: measured "
                  f"{100 * a['share_doc_J_below_sgd_and_assignment']:.0f} % (below every policy, statics "
                  f"included: {100 * a['share_doc_J_below_every_policy']:.0f} %)")
            print(f"  target DOC detections ≥ sgd's: measured in {100 * a['share_doc_detections_ge_sgd']:.0f} %")
        print(f"  seeds where DOC misses a target: {a['doc_losses']}")


def launcher_check(kind: str, seed: int, out: Path, per_process: str, inprocess_row: dict) -> dict:
    """The scenario through `doc-swarm run --policy doc`; report.json beside the in-process numbers."""
    from doc_swarm.generate import generate_scenario, scenario_yaml
    path = out / 'scenarios' / f'{kind}_{seed}.yaml'
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(scenario_yaml(generate_scenario(kind, seed), kind, seed))
    run_dir = out / 'launcher' / f'{kind}_{seed}'
    cmd = [str(REPO / 'tools' / 'with-env'), 'doc-swarm', 'run', str(path), '--policy', 'doc', '--out', str(run_dir),
           '--agents-per-process', per_process]
    if inprocess_row['agents'] != generate_scenario(kind, seed)['agents']['count']:
        cmd += ['--agents', str(inprocess_row['agents'])]
    env = {k: v for k, v in os.environ.items() if k != 'PYTHONPATH'}     # the installed nodes, as a user runs them
    started = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        return {'kind': kind, 'seed': seed, 'error': f'exit {proc.returncode}: {proc.stderr[-500:]}'}
    rep = json.loads((run_dir / 'report.json').read_text())
    ip = inprocess_row['runs']['doc']
    keys = ('kl_goal_initial', 'kl_goal_final', 'cost_J', 'track_detections', 'obstacle_violations', 'robots_trapped')
    return {'kind': kind, 'seed': seed, 'wall_s': time.perf_counter() - started,
            'launcher': {k: rep.get(k) for k in keys}, 'inprocess': {k: ip.get(k) for k in keys},
            'agents_lost': rep.get('agents_lost')}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--kind', choices=('navigation', 'coverage', 'both'), default='both')
    ap.add_argument('--count', type=int, default=30, help='scenarios per kind')
    ap.add_argument('--seed0', type=int, default=0)
    ap.add_argument('--agents-per-run', type=int, default=None, help="override N (default: the scenario's)")
    ap.add_argument('--launcher', type=int, default=0, help='first K scenarios per kind also through doc-swarm run')
    ap.add_argument('--agents-per-process', default='auto', help="launcher's --agents-per-process (auto or N)")
    ap.add_argument('--workers', type=int, default=2, choices=(1, 2))
    ap.add_argument('--budget', type=float, default=math.inf, help='wall s after which no new scenario starts')
    ap.add_argument('--out', type=Path, default=None, help='directory for rows.jsonl and results.json')
    args = ap.parse_args(argv)
    kinds = ('navigation', 'coverage') if args.kind == 'both' else (args.kind,)
    # interleaved, so a budget cut leaves both kinds with rows
    tasks = [(k, args.seed0 + i) for i in range(args.count) for k in kinds]
    print(f'policies: navigation {policies_for("navigation")}, coverage {policies_for("coverage")}')
    if 'navfn' not in known_policies():
        print('note: no navfn policy in the registry; navigation runs without it')
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / 'rows.jsonl').write_text('')
    started, rows = time.monotonic(), []
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        running = {}
        while tasks or running:
            while tasks and len(running) < args.workers and time.monotonic() - started < args.budget:
                kind, seed = tasks.pop(0)
                running[pool.submit(run_one, kind, seed, args.agents_per_run)] = (kind, seed)
            if not running:
                break
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in done:
                kind, seed = running.pop(fut)
                try:
                    row = fut.result()
                except Exception as exc:       # a scenario that fails is reported, not hidden
                    print(f'{kind} seed {seed}: FAILED {exc!r}', flush=True)
                    rows.append({'kind': kind, 'seed': seed, 'error': repr(exc)})
                    continue
                row['verdict'] = judge(row)
                rows.append(row)
                print(row_line(row), flush=True)
                if args.out:
                    with (args.out / 'rows.jsonl').open('a') as f:
                        f.write(json.dumps(row, default=float) + '\n')
    good = [r for r in rows if 'error' not in r]
    skipped = len(tasks)
    agg = aggregates(good)
    print(f'\nwall {time.monotonic() - started:.0f} s; {len(good)} scenarios done, '
          f'{len(rows) - len(good)} failed, {skipped} not started (budget)')
    print_aggregates(agg)
    checks = []
    for kind in kinds:
        for row in [r for r in good if r['kind'] == kind][:args.launcher]:
            c = launcher_check(kind, row['seed'], args.out or Path('runs/generalisation'), args.agents_per_process, row)
            checks.append(c)
            if 'error' in c:
                print(f"launcher {kind} seed {row['seed']}: {c['error']}")
                continue
            print(f"launcher vs in-process, {kind} seed {row['seed']} (doc, {c['wall_s']:.0f} s, lost {c['agents_lost']}):")
            for k, v in c['launcher'].items():
                print(f"    {k:<20} {_fmt(v):>12}  {_fmt(c['inprocess'][k]):>12}")
    if args.out:
        (args.out / 'results.json').write_text(json.dumps({'rows': rows, 'aggregates': agg, 'launcher': checks,
                                                           'not_started': skipped}, indent=1, default=float) + '\n')
    return 0


def _fmt(v) -> str:
    return 'n/a' if v is None else f'{v:.4g}' if isinstance(v, float) else str(v)


if __name__ == '__main__':
    sys.exit(main())
