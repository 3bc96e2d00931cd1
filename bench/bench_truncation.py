"""What leaving far kernels out of the control's ℘̂ costs in accuracy and saves in time.

For ch7_currents with N robots (every kernel set full, as after gossip has spread; see
profile_agents.py), from the same state: ℘̂ and ∇℘̂ at every robot's predicted position with all
kernels vs with those within ``kde_cutoff`` bandwidths, then the same tick stepped both ways —
the control direction of the first substep and the positions after one tick (noise off, so the
difference is the truncation's alone) — and the wall time of a tick.

    tools/with-env python bench/bench_truncation.py --agents 100 500 --cutoff 3 4.5 6
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import time

import numpy as np

from doc_planner.kde import kde, predict_centres, truncation_error_bound
from doc_agents.core import Surroundings, _direction, step_cores
from doc_msgs_py.kernels import SPEED, STAMP, THETA, X, Y
from doc_agents.truncation import near_kernel_state

from profile_agents import prepared_swarm


def _stacked(cores):
    from doc_agents.core import SwarmState
    states = [c.state() for c in cores]
    k = max(s.kernels.shape[1] for s in states)
    kern, mask = np.zeros((len(cores), k, 6)), np.zeros((len(cores), k), bool)
    for i, s in enumerate(states):
        kern[i, :s.kernels.shape[1]], mask[i, :s.kernels.shape[1]] = s.kernels[0], True
    return SwarmState(np.concatenate([s.poses for s in states]), np.concatenate([s.velocity for s in states]),
                      kern, mask, np.concatenate([s.own for s in states]))


def measure(n: int, cutoffs, scenario: str, plan_iterations: int):
    s, setup, sim = prepared_swarm(scenario, n, plan_iterations)
    cores = sim.cores
    base = dataclasses.replace(setup.config, noise_sigma=0.0)
    tick = s.time.tick / setup.T
    state = _stacked(cores)
    k = state.kernels
    centres = predict_centres(k[..., [X, Y]], k[..., THETA], k[..., SPEED], base.lookahead - k[..., STAMP])
    x_eval = centres[np.arange(n), state.own]
    p_full, g_full = kde(x_eval[:, None], centres, base.bandwidth, state.mask)
    plan = cores[0].plan
    world = Surroundings(plan, cores[0].obstacles, smoothed_plan=cores[0].smoothed_plan, support=cores[0].support)
    dir_full, _ = _direction(dataclasses.replace(base, kde_cutoff=np.inf), copy.deepcopy(state), 0.0, world)
    out = []
    for cutoff in [np.inf, *cutoffs]:
        config = dataclasses.replace(base, kde_cutoff=cutoff)
        kern, mask, own, count = near_kernel_state(config, state.kernels, state.mask, state.own, 0.0, tick)
        c2 = predict_centres(kern[..., [X, Y]], kern[..., THETA], kern[..., SPEED], config.lookahead - kern[..., STAMP])
        p, g = kde(x_eval[:, None], c2, config.bandwidth, mask, count=count)
        trunc = copy.deepcopy(state)
        trunc.kernels, trunc.mask, trunc.own, trunc.count = kern, mask, own, count
        d, _ = _direction(config, trunc, 0.0, world)
        cos = (d * dir_full).sum(1) / np.maximum(np.linalg.norm(d, axis=1) * np.linalg.norm(dir_full, axis=1), 1e-300)
        angle = np.degrees(np.arccos(np.clip(cos, -1, 1)))
        trial = copy.deepcopy(cores)
        for c in trial:
            c.config = config
        started = time.perf_counter()
        step_cores(trial, 0.0, tick, np.random.default_rng(0))
        wall = time.perf_counter() - started
        pos = np.array([c.pose[:2] for c in trial])
        if cutoff == np.inf:
            pos_full, wall_full = pos, wall
        bound = truncation_error_bound(config.bandwidth, cutoff) if np.isfinite(cutoff) else (0.0, 0.0)
        row = dict(n=n, cutoff=cutoff, kernels=float(mask.sum(1).mean()),
                   dp=float(np.abs(p - p_full).max() / p_full.max()), bound=bound[0] / p_full.max(),
                   dg=float(np.abs(g - g_full).max() / np.abs(g_full).max()),
                   angle_max=float(angle.max()), angle_p99=float(np.percentile(angle, 99)),
                   dpos=float(np.abs(pos - pos_full).max() * setup.L), wall=wall, speedup=wall_full / wall)
        out.append(row)
        print(f"| {n} | {cutoff:g} | {row['kernels']:.0f} | {row['dp']:.1e} | {row['bound']:.1e} | {row['dg']:.1e} "
              f"| {row['angle_p99']:.2g} / {row['angle_max']:.2g} | {row['dpos']:.2g} | {wall:.2f} | "
              f"{row['speedup']:.1f}× |", flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--scenario', default='scenarios/ch7_currents.yaml')
    ap.add_argument('--agents', type=int, nargs='+', default=[100, 500])
    ap.add_argument('--cutoff', type=float, nargs='+', default=[3.0, 4.5, 6.0])
    ap.add_argument('--plan-iterations', type=int, default=10)
    a = ap.parse_args(argv)
    print('| N | cutoff (h) | kernels kept (mean) | max |Δ℘̂| / max ℘̂ | bound / max ℘̂ | max |Δ∇℘̂| / max |∇℘̂| '
          '| direction error p99 / max (°) | max position difference after 1 tick (m) | wall s per tick | speed-up |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    for n in a.agents:
        measure(n, a.cutoff, a.scenario, a.plan_iterations)


if __name__ == '__main__':
    main()
