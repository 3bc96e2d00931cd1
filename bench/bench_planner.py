#!/usr/bin/env python3
"""Planner benchmark: runtime and peak memory of a DOC method on the Table 7.1-sized problem.

Problem (7.2.2 / Table 7.1 size, km and h): W = 20 × 16 km, T = 15 h in K = 15 plan intervals,
v_max = 0.7 km/h, weights w_d = 20, w_r = 0.1, w_e = 1 (7.2.1), R = I, U_rep with η = 1, ρ₀ = 1 km.
The seed gives the obstacles, densities and current field only as figures (7.7, 7.8); the values
below are our stand-ins: three obstacles, an initial Gaussian on the west side and a goal Gaussian
10 km east of it behind the right-most obstacle, and an eastward current jet (0.35 km/h peak,
divergence-free: c_x depends on y only) along the path south of that obstacle.

Each case runs in a fresh child process so that its peak RSS (ru_maxrss) is its own; memory is
reported as the peak-RSS increase over the process state right before the solve, plus the total.

    python bench/bench_planner.py                      # indirect, 30x30 and 100x100
    python bench/bench_planner.py --method indirect --grid 30x30
    python bench/bench_planner.py --method direct      # once doc_planner.direct.solve_direct exists
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from types import SimpleNamespace

import numpy as np
from scipy.stats import multivariate_normal

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
for pkg in ('doc_msgs_py', 'doc_planner', 'doc_agents', 'doc_swarm'):
    sys.path.insert(0, os.path.join(REPO, 'src', pkg))

from doc_planner.costs import kl_divergence, navigation_terms  # noqa: E402
from doc_planner.grid import Grid  # noqa: E402
from doc_planner.problem import DOCProblem  # noqa: E402

OBSTACLES = (
    SimpleNamespace(points=np.array([[6.0, 2.0], [8.0, 2.0], [8.0, 5.0], [6.0, 5.0]])),
    SimpleNamespace(center=np.array([6.5, 12.0]), radius=1.5),
    SimpleNamespace(points=np.array([[10.5, 6.5], [12.0, 6.5], [12.0, 10.5], [10.5, 10.5]])),  # right-most
)


def solver(method: str):
    """The solve function of a method: solve(problem, callback=..., **options) -> PlanResult."""
    if method == 'indirect':
        from doc_planner.indirect import solve_indirect
        return solve_indirect
    if method == 'direct':
        from doc_planner.direct import solve_direct
        return solve_direct
    raise ValueError(f'unknown method {method!r}')


def table71_problem(nx: int, ny: int) -> DOCProblem:
    grid = Grid(0.0, 20.0, 0.0, 16.0, nx, ny, OBSTACLES)
    centres = grid.centres()
    free = ~grid.obstacle_mask()

    def gaussian(mean, cov):
        density = multivariate_normal(mean, cov).pdf(centres).reshape(grid.shape) * free
        return density / grid.integrate(density)

    p0 = gaussian([4.0, 8.0], np.diag([1.0, 1.5]))
    goal = gaussian([14.0, 8.0], np.eye(2))
    currents = np.zeros((2,) + grid.shape)
    currents[0] = 0.35 * np.exp(-((grid.y[:, None] - 5.0) / 2.0) ** 2) * np.ones(grid.nx)
    terms = navigation_terms(grid, goal, w_kl=20.0, w_obstacle=0.1, w_energy=1.0, eta=1.0, rho0=1.0)
    return DOCProblem(grid, np.linspace(0.0, 15.0, 16), p0, terms, max_speed=0.7, currents=currents)


def run_case(method: str, nx: int, ny: int, options: dict) -> dict:
    problem = table71_problem(nx, ny)
    solve = solver(method)
    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    result = solve(problem, **options)
    rss_after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    kl = next(t for t in problem.terms if t.name == 'kl')
    area = problem.grid.cell_area
    return dict(
        method=method, grid=f'{nx}x{ny}', cells=nx * ny, intervals=problem.n_intervals, options=options,
        runtime_s=round(result.runtime_s, 3), nit=result.nit, success=result.success, message=result.message,
        J=round(result.J, 4), J_initial=round(result.extra.get('J_initial', float('nan')), 4),
        terms={k: round(float(v), 4) for k, v in result.terms.items()},
        kl_initial_bits=round(float(kl_divergence(problem.initial_density, kl.g, area, kl.floor)), 4),
        kl_final_bits=round(float(kl_divergence(result.density[-1], kl.g, area, kl.floor)), 4),
        max_speed=round(float(np.linalg.norm(result.velocity, axis=1).max()), 6),
        grad_norm=float(result.grad_norm),
        peak_rss_delta_mb=round((rss_after - rss_before) / 1024.0, 1),   # ru_maxrss is KiB on Linux
        peak_rss_total_mb=round(rss_after / 1024.0, 1),
        extra={k: v for k, v in result.extra.items() if k != 'substeps'},
        substeps_per_interval=result.extra.get('substeps', [None])[0],
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--method', default='indirect', choices=['indirect', 'direct'])
    parser.add_argument('--grid', action='append', help='NXxNY (repeatable); default 30x30 and 100x100')
    parser.add_argument('--max-iter', type=int, default=200)
    parser.add_argument('--basis-size', type=int, default=8, help='indirect: hat nodes per axis')
    parser.add_argument('--case', action='store_true', help=argparse.SUPPRESS)   # child-process mode
    args = parser.parse_args(argv)
    grids = args.grid or ['30x30', '100x100']
    options = dict(max_iter=args.max_iter)
    if args.method == 'indirect':
        options['basis_size'] = args.basis_size

    if args.case:
        nx, ny = (int(v) for v in grids[0].lower().split('x'))
        print(json.dumps(run_case(args.method, nx, ny, options)))
        return 0

    for spec in grids:
        cmd = [sys.executable, os.path.abspath(__file__), '--case', '--method', args.method, '--grid', spec,
               '--max-iter', str(args.max_iter), '--basis-size', str(args.basis_size)]
        start = time.perf_counter()
        child = subprocess.run(cmd, capture_output=True, text=True)
        if child.returncode != 0:
            print(f'{args.method} {spec}: failed\n{child.stderr}', file=sys.stderr)
            return child.returncode
        report = json.loads(child.stdout.strip().splitlines()[-1])
        report['wall_s_with_setup'] = round(time.perf_counter() - start, 2)
        print(json.dumps(report, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
