"""`doc-swarm run --dynamics/--clock/--rate` as scenario keys, and the swarm_sim in the run graph."""
import argparse
from pathlib import Path

import yaml

from doc_msgs_py.scenario import parse_scenario
from doc_swarm import graph, run_modes

ROOT = Path(__file__).resolve().parents[2]


def _args(*argv):
    p = argparse.ArgumentParser()
    run_modes.add_options(p)
    return p.parse_args(list(argv))


def _scenario(*argv):
    raw = yaml.safe_load((ROOT / 'scenarios' / 'quickstart.yaml').read_text())
    run_modes.apply(raw, _args(*argv))
    return parse_scenario(raw)


def test_options_become_scenario_keys():
    s = _scenario('--dynamics', 'external', '--clock', 'wall', '--rate', '250')
    assert (s.agents.dynamics, s.sim.mode, s.sim.real_time_factor) == ('external', 'free', 250.0)
    s = _scenario()
    assert (s.agents.dynamics, s.sim.mode) == ('embedded', 'lockstep')
    assert run_modes.agent_parameters(_args('--control-period', '30')) == {'control_period': 30.0}
    assert run_modes.agent_parameters(_args()) == {}


def test_the_swarm_sim_runs_only_for_external_dynamics_it_simulates(tmp_path):
    def core(s, **kw):
        return [n.name for n in graph.run_graph(s, tmp_path / 's.yaml', tmp_path, range(4), 2, 60.0, **kw).core]
    assert core(_scenario()) == ['monitor', 'sim_clock']
    assert core(_scenario('--dynamics', 'external')) == ['monitor', 'sim_clock', 'swarm_sim']
    assert core(_scenario('--dynamics', 'external'), simulate=False) == ['monitor', 'sim_clock']
