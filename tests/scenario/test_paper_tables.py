"""The seed's claims on its own scenarios, at reduced N (only the swarm size and the planner's iteration
cap lowered: CI's budget), each asserting the seed's ordering:
navigation (Figs 7.1-7.16) — doc's KL(℘̂‖g) final/initial ≤ 0.3 and no obstacle violations;
Table 7.1 — indirect J ≤ direct J and doc J < sgd J; Table 8.1 — doc detects more tracks than every
static deployment; Table 8.2 — doc and sgd beat every static J by > 0.8 and detect ≥ 150 tracks, doc
realises ≥ 80 % of its plan's J (doc < sgd is not separable at N = 20: see that test).
The full-scale tables (N = 500 / 100 / 250) are in the README, measured by `doc-swarm compare`.

Where each case runs:
* every table's ``doc`` rows go through `doc-swarm compare` — the real launcher, every robot its own
  node (5 per `agent_host` process, 4 processes gossiping over DDS), scored by the monitor;
* the baselines beside them (sgd, uniform, grid, random: no gossip, no plan) and the three
  navigation scenarios run in-process with the nodes' code (:mod:`doc_swarm.inprocess`: same
  control, gossip protocol and scores, no graph), which the seed's claims are about. Measured on
  2026-12-17, a fresh clone: these 15 cases through the launcher took 27 min of a 41-min suite
  (navigation 260 + 188 + 180 s; a static deployment ~25 s with start-up for 300 ticks of robots
  standing still).
One process per robot is tested by the launcher's killed-agent test (8 robots, 2 h).
"""
import json

import pytest

from doc_msgs_py.scenario import load_scenario
from doc_swarm import graph
from doc_swarm.inprocess import run_scenario
from tests.conftest import DOMAIN_ID, processes_referring_to, write_scenario

pytestmark = [pytest.mark.ros, pytest.mark.scenario, pytest.mark.timeout(3000)]

AGENTS = 20          # the 20-50
PLAN_ITERATIONS = 40  # the shipped files cap at 200; the orderings already hold at this cap


def reduced(tmp_path, name):
    """A copy of a shipped paper scenario with N = AGENTS and the planner capped at PLAN_ITERATIONS."""
    return write_scenario(tmp_path, name, **{'agents.count': AGENTS, 'planner.max_iter': PLAN_ITERATIONS})


def in_process(path, policies, method=None) -> dict:
    """Each policy run in-process on ``path`` (the nodes' code); label → row with compare's keys."""
    rows = {}
    for policy in policies.split(','):
        result = run_scenario(load_scenario(path), policy, method=method)
        r = result.report
        label = f'{policy}-{method}' if method else policy
        rows[label] = {'label': label, 'J': r['cost_J'], 'kl_goal_final': r['kl_goal_final'],
                       'kl_goal_initial': r['kl_goal_initial'], 'obstacle_violations': r['obstacle_violations'],
                       'agents_lost': 0, 'detections': r['track_detections'],
                       'plan_J': result.plan_summary.get('J')}
        print(label, {k: v for k, v in rows[label].items() if k != 'label'})
    return rows


def compare(tmp_path, processes, name, policies, methods='indirect', per_process=5) -> dict:
    """Run `doc-swarm compare` on a reduced copy of a paper scenario; returns label → row."""
    path = reduced(tmp_path, name)
    out = tmp_path / 'cmp'
    # Its own process group, stopped at teardown even if the test times out (fixture `processes`).
    proc = processes('compare', graph.cli_command(
        'compare', path, '--policies', policies, '--methods', methods, '--out', out,
        '--agents-per-process', per_process, '--domain-id', DOMAIN_ID))
    code = proc.popen.wait(timeout=2900)
    log = proc.log_path.read_text()
    assert code == 0, log[-4000:]
    assert processes_referring_to(out) == [], 'a node outlived the comparison'
    data = json.loads((out / 'compare.json').read_text())
    print(log[log.find('policy '):])          # the table, for the CI log
    return {r['label']: r for r in data['rows']}


def assert_navigates(row):
    assert row['agents_lost'] == 0, row
    assert row['kl_goal_final'] <= 0.3 * row['kl_goal_initial'], row
    assert row['obstacle_violations'] == 0, row


@pytest.mark.parametrize('name', ['ch7_obstacles', 'ch7_formation', 'ch7_no_currents'])
def test_navigation_reaches_the_goal_without_entering_obstacles(tmp_path, name):
    rows = in_process(reduced(tmp_path, name), 'doc', method='direct' if name != 'ch7_no_currents' else 'indirect')
    assert_navigates(next(iter(rows.values())))


def test_table_7_1_indirect_beats_direct_and_doc_beats_sgd(tmp_path, processes):
    """Table 7.1: indirect J ≤ direct J ≤ sgd J on the agents' J (and indirect ≤ direct on the plans'),
    and sgd ends far from g ("much worse"). Measured in-process at N = 20 (same code as the nodes):
    J indirect 6872, direct 9253, sgd 10169; KL(℘̂(T)‖g) 0.17, 1.85, 25.2 bits. Without the plan's
    velocity fed forward (control.feedforward: false) the doc robots lag the plan, which moves at
    their top speed, by ~4 h and J indirect was 10.5k > sgd's."""
    rows = compare(tmp_path, processes, 'ch7_currents', 'doc', methods='indirect,direct')
    rows |= in_process(reduced(tmp_path, 'ch7_currents'), 'sgd')
    for label in ('doc-indirect', 'doc-direct'):
        assert_navigates(rows[label])
        assert rows[label]['kl_goal_final'] < 0.75 * rows['sgd']['kl_goal_final'], rows
        assert rows[label]['J'] < rows['sgd']['J'], rows
    assert rows['doc-indirect']['J'] <= rows['doc-direct']['J'], rows
    assert rows['doc-indirect']['plan_J'] <= rows['doc-direct']['plan_J'], rows


def test_table_8_1_doc_detects_more_tracks_than_static_deployments(tmp_path, processes):
    rows = compare(tmp_path, processes, 'ch8_coverage', 'doc', methods='direct')
    rows |= in_process(reduced(tmp_path, 'ch8_coverage'), 'uniform,grid,random')
    doc = rows['doc-direct']
    for static in ('uniform', 'grid', 'random'):
        assert doc['detections'] > rows[static]['detections'], rows
        assert doc['J'] < rows[static]['J'], rows
    assert all(r['agents_lost'] == 0 for r in rows.values())


def test_table_8_2_moving_sensors_beat_every_static_deployment(tmp_path, processes):
    """Table 8.2 at N = 20 (p0 at (8, 5) km): doc and sgd both beat every static deployment on the
    cost J by more than 0.8, each detects ≥ 150 of the 1000 tracks, and the doc robots realise
    ≥ 80 % of their plan's J.

    Measured 2026-12-16 — this test over DDS (seed 1): J doc −1.53 (plan −1.70), sgd −1.50, uniform
    −0.024, grid −0.068, random −0.261; detections 284, 272, 0, 6, 28. In-process with the nodes'
    code (same caps), seeds 1/2/3: J doc −1.53/−1.76/−1.91, sgd −1.50/−1.75/−1.92; detections doc
    286/299/352, sgd 272/287/315; the statics over seeds 1-6: J +0.28 to −0.26, 0-28 detections.
    So the gaps are ≥ 1.24 in J and ≥ 240 tracks, and doc's J is 0.90-1.12 × its plan's. The seed's
    doc < sgd is NOT asserted here: at this N the two differ by ±1 % and change order between seeds
    (sgd lower on seed 3); at N = 250 doc's J is the lower by 23 % (README). With 20 sensors and
    k = 3 the statics see almost no track, so detections are held to a floor, not to the statics."""
    rows = compare(tmp_path, processes, 'ch8_coverage_obstacles', 'doc')
    rows |= in_process(reduced(tmp_path, 'ch8_coverage_obstacles'), 'sgd,uniform,grid,random')
    best_static_J = min(rows[s]['J'] for s in ('uniform', 'grid', 'random'))
    for label in ('doc-indirect', 'sgd'):
        assert rows[label]['J'] < best_static_J - 0.8, rows
        assert rows[label]['detections'] >= 150, rows
    doc = rows['doc-indirect']
    assert doc['plan_J'] < -1.0 and doc['J'] <= 0.8 * doc['plan_J'], doc
    assert all(r['obstacle_violations'] == 0 and r['agents_lost'] == 0 for r in rows.values()), rows
