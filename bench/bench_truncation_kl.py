"""Effect of the kernel truncation (kde_cutoff) on the results: in-process runs of a scenario with
every kernel in every sum vs the default cutoff, same seed and plan (KL(℘̂‖g) final, J).

    tools/with-env python bench/bench_truncation_kl.py quickstart --cutoff inf 6
"""
from __future__ import annotations

import argparse
import dataclasses
import time

from doc_msgs_py.scenario_files import load_named_scenario
from doc_planner.kde import TRUNCATION_BANDWIDTHS
from doc_swarm import inprocess


def run(name: str, agents: int | None, cutoffs) -> None:
    s = inprocess.with_agents(load_named_scenario(name), agents)
    plan = inprocess.make_plan(s)
    original = inprocess.swarm_setup
    print(f'| scenario | N | kde_cutoff | KL(℘̂‖g) final | J | wall s |')
    print('|---|---|---|---|---|---|')
    for cutoff in cutoffs:
        def patched(*args, **kwargs):
            setup = original(*args, **kwargs)
            return dataclasses.replace(setup, config=dataclasses.replace(setup.config, kde_cutoff=cutoff))
        inprocess.swarm_setup = patched
        try:
            started = time.perf_counter()
            result = inprocess.run_scenario(s, 'doc', plan=plan)
        finally:
            inprocess.swarm_setup = original
        r = result.report
        print(f"| {name} | {s.agents.count} | {cutoff:g} | {r['kl_goal_final']:.4f} | {r['cost_J']:.1f} | "
              f"{time.perf_counter() - started:.0f} |", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('scenario')
    ap.add_argument('--agents', type=int, default=None)
    ap.add_argument('--cutoff', type=float, nargs='+', default=[float('inf'), TRUNCATION_BANDWIDTHS])
    a = ap.parse_args(argv)
    run(a.scenario, a.agents, a.cutoff)


if __name__ == '__main__':
    main()
