"""cProfile of the agents' per-tick work (pure, no ROS): what an agent_host computes per tick.

The robots of ch7_currents (N overridden) are stepped as one host steps its robots
(:func:`doc_agents.core.step_cores`) and gossip with the nodes' protocol code through the in-process
radio (:class:`doc_agents.gossip.InProcessRadio`). Before the profile every kernel set is filled
with every robot's row, the state gossip reaches after ~20 rounds (README "Benchmarks"), so the
profile measures the steady state without simulating the warm-up. Not included: DDS transport,
message encode/decode and the executor (see bench_scaling.py for the launcher end to end).

    tools/with-env python bench/profile_agents.py --agents 24 100 500 --ticks 3
    tools/with-env python bench/profile_agents.py --scenario scaled --agents 100 500 1000
"""
from __future__ import annotations

import argparse
import cProfile
import dataclasses
import pstats
import time

import numpy as np

from doc_msgs_py.scenario import parse_scenario
from doc_msgs_py.scenario_files import load_named_scenario
from doc_planner.plan_field import PlanField
from doc_planner.planning import solve_scenario
from doc_agents.baselines import seeded_rng
from doc_agents.core import SwarmSim
from doc_agents.swarm_setup import swarm_setup

from scaled_scenario import scaled_scenario


def prepared_swarm(name: str, n: int, plan_iterations: int, full: bool = True):
    """SwarmSim of ``n`` robots of scenario ``name`` ('scaled': :func:`scaled_scenario.scaled_scenario`)
    following its plan; ``full``: every kernel set holds every robot's row."""
    s = parse_scenario(scaled_scenario(n)) if name == 'scaled' else load_named_scenario(name)
    s = dataclasses.replace(s, agents=dataclasses.replace(s.agents, count=n),
                            planner=dataclasses.replace(s.planner, max_iter=plan_iterations))
    arrays, _ = solve_scenario(s)
    setup = swarm_setup(s)
    L, T = setup.L, setup.T          # the plan in scenario units, as SwarmSetup.plan_field converts it
    field = PlanField(arrays['t'] / T, arrays['x'] / L, arrays['y'] / L, arrays['density'] * L ** 2,
                      velocity=arrays['velocity'] * T / L if setup.config.feedforward else None)
    cores = [setup.make_core(i) for i in range(n)]
    rows = np.concatenate([c.gossip.kernels.view() for c in cores])
    for c in cores:
        c.set_plan(field)
        if full:
            c.gossip.kernels.merge(rows)
    return s, setup, SwarmSim(cores, seeded_rng(s.seed, 'profile'))


def profile(name: str, n: int, ticks: int, top: int, plan_iterations: int, cutoff: float | None = None) -> dict:
    s, setup, sim = prepared_swarm(name, n, plan_iterations)
    if cutoff is not None:              # kde_cutoff in bandwidths (inf: every kernel in every sum)
        for c in sim.cores:
            c.config = dataclasses.replace(c.config, kde_cutoff=cutoff)
    tick = s.time.tick / setup.T
    t = 0.0
    # CPU time of this process, not wall: the 2-core machine is shared, and CPU time is what packing
    # robots into hosts divides among the cores.
    prof = cProfile.Profile(time.process_time)
    started = time.process_time()
    prof.enable()
    for _ in range(ticks):
        sim.step(t, tick)
        t += tick
        sim.gossip_round(t)
    prof.disable()
    wall = time.process_time() - started
    stats = pstats.Stats(prof)
    cum = {f[2]: v[3] for f, v in stats.stats.items() if f[2] in ('step_cores', 'gossip_round')}
    total = stats.total_tt
    rows = sorted(stats.stats.items(), key=lambda kv: kv[1][2], reverse=True)[:top]   # by own time
    print(f'\n## {name} N = {n}, kde_cutoff {sim.cores[0].config.kde_cutoff:g}: {ticks} ticks, {wall:.2f} s CPU, {wall / ticks / n * 1e3:.2f} ms CPU per robot-tick '
          f'(stepping {cum.get("step_cores", 0) / wall:.0%}, gossip {cum.get("gossip_round", 0) / wall:.0%}; '
          f'kernels known: {np.mean([len(c.gossip.kernels) for c in sim.cores]):.0f})')
    print('| function | own CPU s | own % | cumulative s | calls |')
    print('|---|---|---|---|---|')
    for (file, line, func), (cc, nc, tt, ct, _) in rows:
        where = f'{file.split("/")[-1]}:{line} {func}' if line else func
        print(f'| `{where}` | {tt:.2f} | {100 * tt / total:.0f} | {ct:.2f} | {nc} |')
    return {'n': n, 'wall': wall, 'per_robot_tick_ms': wall / ticks / n * 1e3}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--scenario', default='scenarios/ch7_currents.yaml')
    ap.add_argument('--agents', type=int, nargs='+', default=[24, 100, 500])
    ap.add_argument('--ticks', type=int, default=3)
    ap.add_argument('--top', type=int, default=12)
    ap.add_argument('--cutoff', type=float, default=None, help='kde_cutoff (bandwidths; inf = no truncation)')
    ap.add_argument('--plan-iterations', type=int, default=10, help='planner iterations (cost does not depend on it)')
    a = ap.parse_args(argv)
    for n in a.agents:
        profile(a.scenario, n, a.ticks, a.top, a.plan_iterations, a.cutoff)


if __name__ == '__main__':
    main()
