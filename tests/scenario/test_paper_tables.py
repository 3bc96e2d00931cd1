"""The seed's claims on its own scenarios, at reduced N, through `doc-swarm compare` (the real launcher,
one process per agent, scored by the monitor).

Each test takes a shipped paper scenario with only the swarm size and the planner's iteration cap
lowered (CI's budget), runs the policies of one table, and asserts the seed's ordering:
navigation (Figs 7.1-7.16) — doc's KL(℘̂‖g) final/initial ≤ 0.3 and no obstacle violations;
Table 7.1 — indirect J ≤ direct J and doc J < sgd J; Table 8.1 — doc detects more tracks than every
static deployment; Table 8.2 — doc > sgd > the best static deployment in detections.
The full-scale tables (N = 500 / 100 / 250) are in the README, measured by the same command.
"""
import json
import subprocess

import pytest

from doc_planner.procs import ros2_run_command
from tests.conftest import DOMAIN_ID, processes_referring_to, write_scenario

pytestmark = [pytest.mark.ros, pytest.mark.scenario, pytest.mark.timeout(3000)]

AGENTS = 20          # the 20-50; one process each
PLAN_ITERATIONS = 40  # the shipped files cap at 200; the orderings already hold at this cap


def compare(tmp_path, name, policies, methods='indirect', **changes) -> dict:
    """Run `doc-swarm compare` on a reduced copy of a paper scenario; returns label → row."""
    path = write_scenario(tmp_path, name, **{'agents.count': AGENTS, 'planner.max_iter': PLAN_ITERATIONS,
                                             **changes})
    out = tmp_path / 'cmp'
    result = subprocess.run(ros2_run_command('doc_planner', 'doc-swarm', args=[
        'compare', str(path), '--policies', policies, '--methods', methods, '--out', str(out),
        '--domain-id', str(DOMAIN_ID)]), capture_output=True, text=True, timeout=3000)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert processes_referring_to(out) == [], 'a node outlived the comparison'
    data = json.loads((out / 'compare.json').read_text())
    rows = {r['label']: r for r in data['rows']}
    print(result.stdout)                      # the table, for the CI log
    return rows


def assert_navigates(row):
    assert row['agents_lost'] == 0, row
    assert row['kl_goal_final'] <= 0.3 * row['kl_goal_initial'], row
    assert row['obstacle_violations'] == 0, row


@pytest.mark.parametrize('name', ['ch7_obstacles', 'ch7_formation', 'ch7_no_currents'])
def test_navigation_reaches_the_goal_without_entering_obstacles(tmp_path, name):
    rows = compare(tmp_path, name, 'doc', methods='direct' if name != 'ch7_no_currents' else 'indirect')
    assert_navigates(next(iter(rows.values())))


def test_table_7_1_indirect_beats_direct_beats_sgd(tmp_path):
    rows = compare(tmp_path, 'ch7_currents', 'doc,sgd', methods='indirect,direct')
    for label in ('doc-indirect', 'doc-direct'):
        assert_navigates(rows[label])
    assert rows['doc-indirect']['J'] <= rows['doc-direct']['J'], rows
    assert rows['doc-direct']['J'] < rows['sgd']['J'], rows


def test_table_8_1_doc_detects_more_tracks_than_static_deployments(tmp_path):
    rows = compare(tmp_path, 'ch8_coverage', 'doc,uniform,grid,random', methods='direct')
    doc = rows['doc-direct']
    for static in ('uniform', 'grid', 'random'):
        assert doc['detections'] > rows[static]['detections'], rows
        assert doc['J'] < rows[static]['J'], rows
    assert all(r['agents_lost'] == 0 for r in rows.values())


def test_table_8_2_doc_beats_sgd_beats_the_best_static_deployment(tmp_path):
    rows = compare(tmp_path, 'ch8_coverage_obstacles', 'doc,sgd,uniform,grid,random')
    best_static = max(rows[s]['detections'] for s in ('uniform', 'grid', 'random'))
    assert rows['doc-indirect']['detections'] > rows['sgd']['detections'] > best_static, rows
    assert all(r['obstacle_violations'] == 0 and r['agents_lost'] == 0 for r in rows.values()), rows
