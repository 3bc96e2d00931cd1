"""Fault-injection options (doc_swarm.faults) and the /doc/estimate codec, without ROS nodes."""
import argparse
import itertools
import json

import numpy as np
import pytest

from doc_msgs_py import codecs
from doc_msgs_py.scenario_files import load_named_scenario
from doc_swarm import faults, graph


def brute_force(groups, target):
    """The preferred subset by enumeration: closest sum, then fewest processes, then highest indices."""
    subsets = (c for r in range(1 if target >= 1 else 0, len(groups) + 1)
               for c in itertools.combinations(range(len(groups)), r))
    return list(min(subsets, key=lambda c: (abs(sum(groups[i] for i in c) - target), len(c),
                                            sorted(-i for i in c))))


@pytest.mark.parametrize('groups,target', [([2, 2, 2, 2, 2], 2), ([5, 5], 2), ([6, 6], 2), ([1] * 10, 2),
                                           ([4, 4, 2], 6), ([3, 3, 3, 1], 4), ([7, 5], 12), ([2, 3], 0), ([5, 5], 1)])
def test_process_choice_matches_enumeration(groups, target):
    assert faults.choose_processes(groups, target) == brute_force(groups, target)


def test_random_process_choices_match_enumeration():
    rng = np.random.default_rng(3)
    for _ in range(200):
        groups = list(rng.integers(1, 6, size=rng.integers(1, 8)))
        target = int(rng.integers(0, sum(groups) + 1))
        assert faults.choose_processes(groups, target) == brute_force(groups, target)


def test_kill_targets_whole_processes_of_the_graph():
    specs = graph.agents('s.yaml', range(10), 2)
    chosen = faults.choose_processes([len(faults.robots_of(s)) for s in specs], round(0.2 * 10))
    assert [faults.robots_of(specs[i]) for i in chosen] == [[8, 9]]
    # auto packing on 2 cores: two hosts of 5; 20 % (2 robots) still kills one of them, never none
    halves = graph.agents('s.yaml', range(10), 5)
    assert faults.choose_processes([5, 5], 2) == [1] and faults.robots_of(halves[1]) == [5, 6, 7, 8, 9]
    singles = graph.agents('s.yaml', range(5), 1)
    assert [faults.robots_of(s) for s in singles] == [[0], [1], [2], [3], [4]]


def args(**kw):
    base = dict(kill_agents=None, restart_planner=None, gossip_drop=None, gossip_delay=None, replan=False,
                replan_kl=faults.DEFAULT_KL_THRESHOLD_BITS)
    base.update(kw)
    return argparse.Namespace(**base)


def test_options_are_checked():
    s = load_named_scenario('quickstart')          # horizon 8 h = 28 800 s
    f = faults.Faults.from_args(args(kill_agents='0.2@14400', gossip_drop=0.3, replan=True), s)
    assert f.kill == (0.2, 14400.0)
    assert f.agent_parameters() == {'fault_gossip_drop': 0.3}
    assert f.planner_parameters()['replan'] is True and f.monitor_parameters() == {'publish_estimate': True}
    for bad in (dict(kill_agents='0.2'), dict(kill_agents='1.5@10'), dict(kill_agents='0.2@30000'),
                dict(restart_planner=-1.0), dict(gossip_drop=1.0), dict(gossip_delay=-0.1), dict(replan_kl=0.0)):
        with pytest.raises(ValueError):
            faults.Faults.from_args(args(**bad), s)
    from dataclasses import replace
    with pytest.raises(ValueError, match='planned policy'):
        faults.Faults.from_args(args(replan=True), replace(s, policy='sgd'))
    p = argparse.ArgumentParser()
    faults.add_options(p)
    ns = p.parse_args(['--kill-agents', '0.2@100', '--replan'])
    assert ns.kill_agents == '0.2@100' and ns.replan and ns.replan_kl == faults.DEFAULT_KL_THRESHOLD_BITS


def test_latest_plan_is_the_highest_version(tmp_path):
    assert faults.latest_plan(tmp_path) == (tmp_path / 'plan.npz', 0, None)
    for n in (1, 2, 10):
        (tmp_path / f'plan_v{n}.npz').write_bytes(b'')
        (tmp_path / f'plan_v{n}.json').write_text(json.dumps({'planned_agents': 20 - n}))
    assert faults.latest_plan(tmp_path) == (tmp_path / 'plan_v10.npz', 10, 10)


def estimate(**kw):
    d = np.random.default_rng(0).random((4, 6))
    d /= d.sum() * (6.0 / 6 * 4.0 / 4)
    base = dict(t=360.0, x_min=0.0, x_max=6.0, y_min=0.0, y_max=4.0, density=d, agents_alive=8, agents_lost=2)
    base.update(kw)
    return codecs.DensityEstimate(**base)


def test_estimate_round_trip_and_strict_decoding():
    e = estimate()
    back = codecs.decode_density_estimate(codecs.encode_density_estimate(e))
    np.testing.assert_array_equal(back.density, e.density)
    assert (back.t, back.agents_alive, back.agents_lost) == (360.0, 8, 2)
    bad = [estimate(t=-1.0), estimate(agents_alive=0), estimate(agents_lost=-1), estimate(agents_alive=2.5),
           estimate(x_max=0.0), estimate(density=e.density * 2), estimate(density=-e.density)]
    for b in bad:
        with pytest.raises(codecs.DecodeError):
            codecs.decode_density_estimate(codecs.encode_density_estimate(b))
    msg = codecs.encode_density_estimate(e)
    msg.data = list(msg.data[:-1])
    with pytest.raises(codecs.LayoutError):
        codecs.decode_density_estimate(msg)
    msg = codecs.encode_density_estimate(e)
    msg.data = list(msg.data)
    msg.data[-1] = float('nan')
    with pytest.raises(codecs.NonFiniteError):
        codecs.decode_density_estimate(msg)
    msg = codecs.encode_density_estimate(e)
    msg.layout.dim[0].label = 't'
    with pytest.raises(codecs.LayoutError):
        codecs.decode_density_estimate(msg)


def test_apply_adds_parameters_to_the_run_graph(tmp_path):
    s = load_named_scenario('quickstart')
    nodes = graph.run_graph(s, tmp_path / 's.yaml', tmp_path, range(10), 5, 60.0)
    f = faults.Faults.from_args(args(gossip_drop=0.3, gossip_delay=0.2, replan=True, replan_kl=4.0), s)
    out = f.apply(nodes)
    assert out.planner.parameters['replan'] is True and out.planner.parameters['replan_kl_threshold'] == 4.0
    assert {n.name: n.parameters.get('publish_estimate') for n in out.core} == {'monitor': True, 'sim_clock': None}
    assert all(n.parameters['fault_gossip_drop'] == 0.3 and n.parameters['fault_gossip_delay'] == 0.2
               for n in out.agent_processes)
    assert [faults.robots_of(n) for n in f.agent_specs] == [list(range(5)), list(range(5, 10))]
    assert '-p' in out.planner.command() and 'replan:=true' in out.planner.command()
    plain = faults.Faults.from_args(args(), s).apply(nodes)
    assert plain == nodes


def test_planner_id_in_the_plan_header(tmp_path):
    density = np.full((2, 3, 4), 1.0 / 12.0)
    plan = codecs.DensityPlan(np.array([0.0, 60.0]), 0.0, 4.0, 0.0, 3.0, density, version=3, planner_id=2 ** 52)
    back = codecs.decode_plan(codecs.encode_plan(plan))
    assert (back.version, back.planner_id) == (3, 2 ** 52)
    velocity = codecs.PlanVelocity(plan.times, 0.0, 4.0, 0.0, 3.0, np.zeros((1, 2, 3, 4)), 3, 2 ** 52)
    assert codecs.decode_plan_velocity(codecs.encode_plan_velocity(velocity)).belongs_to(back)
    from dataclasses import replace
    assert not replace(velocity, planner_id=5).belongs_to(back)
    for bad in (0.5, -1.0, 2.0 ** 53):
        msg = codecs.encode_plan(plan)
        msg.data = list(msg.data)
        msg.data[codecs.PLAN_HEADER.index('planner_id')] = bad
        with pytest.raises(codecs.FieldError, match='planner_id'):
            codecs.decode_plan(msg)
    a, b = tmp_path / 'a.yaml', tmp_path / 'b.yaml'
    a.write_text('name: a\n')
    b.write_text('name: b\n')
    ids = {faults.run_planner_id(a, 5), faults.run_planner_id(a, 6), faults.run_planner_id(b, 5)}
    assert len(ids) == 3 and all(1 <= i <= 2 ** 52 for i in ids)
    assert faults.run_planner_id(a, 5) == faults.run_planner_id(a, 5)
    s = load_named_scenario('quickstart')
    nodes = graph.run_graph(s, a, tmp_path, range(4), 2, 60.0)
    out = faults.Faults.from_args(args(), s).apply(nodes, planner_id=42)
    assert all(n.parameters.get('planner_id') == 42 for n in (out.planner, out.core[0], *out.agent_processes))
    assert 'planner_id' not in out.core[1].parameters       # the sim_clock reads no plan


def test_summary_lists_the_replans(tmp_path):
    s = load_named_scenario('quickstart')
    f = faults.Faults.from_args(args(replan=True), s)
    (tmp_path / 'plan_v2.json').write_text(json.dumps({'plan_version': 2, 'reason': 'kl', 'replanned_at_s': 9.0}))
    (tmp_path / 'plan_v1.json').write_text(json.dumps({'plan_version': 1, 'reason': 'robots_lost',
                                                       'planned_agents': 8, 'replanned_at_s': 3.0}))
    replans = f.summary(tmp_path)['replans']
    assert [r['reason'] for r in replans] == ['robots_lost', 'kl'] and replans[0]['planned_agents'] == 8


def test_restart_without_a_planner_is_ignored(capsys):
    s = load_named_scenario('quickstart')
    f = faults.Faults.from_args(args(restart_planner=10.0), s)

    class AgentsOnly:               # `doc-swarm agents`: no planner among its processes
        core: dict = {}
    f.on_tick(AgentsOnly(), 20.0)
    f.on_tick(AgentsOnly(), 30.0)
    assert capsys.readouterr().err.count('ignored') == 1
    assert f.summary()['planner_restarted_at_s'] is None
