"""`doc-swarm plan SCENARIO [--method M] --out DIR` — the planner alone, no ROS graph needed."""
from __future__ import annotations

import sys
from pathlib import Path

from doc_planner.plan_io import save_plan
from doc_msgs_py.scenario_files import load_named_scenario


class Progress:
    """A tqdm bar of optimiser iterations showing J, on a terminal only (quiet in logs and CI)."""

    def __init__(self, total: int, label: str):
        self.bar = None
        if sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=total, desc=label, unit='it', leave=True)

    def __call__(self, iteration: int, J: float) -> None:
        if self.bar is not None:
            self.bar.update(iteration - self.bar.n)
            self.bar.set_postfix(J=f'{J:.6g}')

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def cmd_static_goal(scenario, out: Path) -> int:
    from doc_planner.static_goal import describe, write_static_goal
    if scenario.objective.coverage is None:
        print(f'doc-swarm plan: --static-goal needs a coverage scenario; {scenario.name} is '
              f'{scenario.objective.type} (its sgd goal is the scenario\'s `goal`)', file=sys.stderr)
        return 2
    path, summary = write_static_goal(scenario, out)
    print(f'{scenario.name}: {describe(summary)}')
    print(f'  wrote {path}')
    return 0


def cmd_plan(args) -> int:
    from doc_planner.planning import solve_scenario
    scenario = load_named_scenario(args.scenario)
    if args.static_goal:
        return cmd_static_goal(scenario, Path(args.out))
    method = args.method or scenario.planner.method
    progress = Progress(scenario.planner.max_iter, f'{scenario.name} ({method})')
    try:
        arrays, summary = solve_scenario(scenario, method, callback=progress)
    finally:
        progress.close()
    npz, js = save_plan(Path(args.out), arrays, summary)
    units = summary['units']
    print(f'{scenario.name}: {method} J = {summary["J"]:.6g} ({units["length"]}, {units["time"]} units), '
          f'{summary["iterations"]} iterations, |grad| = {summary["grad_norm"]:.3g}, '
          f'{summary["runtime_s"]:.1f} s, peak {summary["peak_memory_mb"]:.0f} MB')
    if 'J_gmm' in summary:
        print(f'  frames: the FV propagation of the control (J above); the GMM frames have '
              f'J_gmm = {summary["J_gmm"]:.6g}, up to {summary["fv_mismatch_max"]:.3g} L1 from them')
    for line in summary.get('warnings', []):
        print(f'  WARNING: {line}')
    if 'kl_goal_final' in summary:
        print(f'  KL(p0||g) = {summary["kl_goal_initial"]:.4g}  ->  KL(p(Tf)||g) = {summary["kl_goal_final"]:.4g}')
    print(f'  wrote {npz} and {js}')
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser('plan', help='solve the DOC problem of a scenario and write plan.npz/plan.json')
    p.add_argument('scenario')
    p.add_argument('--method', choices=('indirect', 'direct'), default=None)
    p.add_argument('--out', required=True, help='output directory')
    p.add_argument('--static-goal', action='store_true',
                   help="write goal_density.npz instead: the sgd baseline's goal for a coverage scenario "
                        '(min of L at T_f without dynamics, seed 8.3); agents take it as goal_density')
    p.set_defaults(func=cmd_plan)
