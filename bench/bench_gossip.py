#!/usr/bin/env python3
"""Gossip and agent-step benchmark (numbers are measured here, never asserted in tests).

For each swarm size N: positions uniform in a 16 × 16 square (km), comm radius = 1.25 × the
connectivity radius (longest edge of the Euclidean minimum spanning tree, so the range graph is
connected but sparse). Prints, per gossip variant, rounds until every agent holds every kernel,
deliveries and bytes delivered per round (48 bytes a row + 64-byte header), then the per-agent
cost of one control step (KDE over N kernels, plan lookup, control, integration) for a single
AgentCore and for N cores stepped together (step_cores), and the gossip cost per agent per round.

    PYTHONPATH=src/doc_msgs_py:src/doc_planner:src/doc_agents python bench/bench_gossip.py [--sizes 10 50]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree, shortest_path
from scipy.spatial.distance import cdist

from doc_agents.core import AgentConfig, AgentCore, step_cores
from doc_agents.gossip import simulate_gossip
from doc_planner.plan_field import PlanField

SIDE = 16.0


def connected_radius(pos):
    d = cdist(pos, pos)
    return 1.25 * minimum_spanning_tree(d).max(), d


def plan_field():
    axis = np.linspace(SIDE / 60, SIDE - SIDE / 60, 30)
    xx, yy = np.meshgrid(axis, axis)
    frame = np.exp(-((xx - 8) ** 2 + (yy - 8) ** 2) / 8.0) / (8 * np.pi)
    return PlanField(np.arange(16.0), axis, axis, np.repeat(frame[None], 16, axis=0))


def step_cost(n, pos, radius, repeats):
    """µs per agent per control step: one core alone, and all n cores batched."""
    cfg = AgentConfig(comm_radius=radius)
    plan = plan_field()
    rng = np.random.default_rng(0)
    cores = [AgentCore(i, cfg, [*p, 0.0], plan=plan, rng=r) for i, (p, r) in enumerate(zip(pos, rng.spawn(n)))]
    rows = np.concatenate([c.kernel_rows() for c in cores])
    for c in cores:
        c.gossip.kernels.merge(rows)                       # fully informed: N kernels each
    single = cores[0]
    start = time.perf_counter()
    for k in range(repeats):
        single.step(k * cfg.control_dt, cfg.control_dt)
    alone = (time.perf_counter() - start) / repeats * 1e6
    batch_repeats = max(1, repeats // 20)
    start = time.perf_counter()
    for k in range(batch_repeats):
        step_cores(cores, k * cfg.control_dt, cfg.control_dt)
    batched = (time.perf_counter() - start) / batch_repeats / n * 1e6
    return alone, batched


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--sizes', type=int, nargs='+', default=[10, 50, 100, 200, 500])
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--repeats', type=int, default=200)
    args = parser.parse_args()
    print(f'{"N":>4} {"r km":>5} {"deg":>5} {"diam":>4} {"variant":>13} {"rounds":>6} {"deliv/rnd":>9} '
          f'{"N*d":>6} {"kB/rnd":>8} {"gossip us/agent/rnd":>19}')
    steps = []
    for n in args.sizes:
        rng = np.random.default_rng(args.seed)
        pos = rng.uniform(0, SIDE, (n, 2))
        radius, d = connected_radius(pos)
        adj = (d <= radius) & (d > 0)
        degree = adj.sum(axis=1).mean()
        diameter = int(shortest_path(adj.astype(float), unweighted=True, directed=False).max())
        for variant in ('push_pull', 'overhear', 'exchange_only'):
            start = time.perf_counter()
            res = simulate_gossip(pos, radius, np.random.default_rng(args.seed + 1), variant=variant)
            wall = time.perf_counter() - start
            print(f'{n:>4} {radius:>5.2f} {degree:>5.1f} {diameter:>4} {variant:>13} '
                  f'{str(res.rounds_to_full_knowledge):>6} {res.deliveries_per_round.mean():>9.0f} '
                  f'{n * degree:>6.0f} {res.bytes_per_round.mean() / 1e3:>8.1f} '
                  f'{wall / res.rounds / n * 1e6:>19.0f}', flush=True)
        steps.append((n, *step_cost(n, pos, radius, args.repeats)))
    print('\nper-agent control step (one control_dt substep, fully informed: N kernels)')
    print(f'{"N":>4} {"single core us":>15} {"batched us/agent":>17}')
    for n, alone, batched in steps:
        print(f'{n:>4} {alone:>15.0f} {batched:>17.1f}')


if __name__ == '__main__':
    main()
