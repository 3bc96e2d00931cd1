"""`doc-swarm compare` runs each policy through the real launcher and tabulates mean ± std."""
import json
import subprocess

import pytest
import yaml

from doc_swarm import graph
from tests.ros.test_agents_lockstep import SCENARIO

pytestmark = [pytest.mark.ros, pytest.mark.scenario]


def test_compare_small_navigation(tmp_path):
    path = tmp_path / 'small.yaml'
    path.write_text(yaml.safe_dump(dict(SCENARIO, planner={'method': 'indirect', 'max_iter': 60})))
    out = tmp_path / 'cmp'
    result = subprocess.run(graph.cli_command('compare', path, '--policies', 'doc,assignment,uniform', '--repeats', 2,
                                      '--out', out),
        capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    data = json.loads((out / 'compare.json').read_text())
    table = {e['label']: e for e in data['table']}
    assert set(table) == {'doc-indirect', 'assignment', 'uniform'}
    assert all(e['runs'] == 2 and not e['failed'] for e in table.values())
    # Different seeds per repeat: the two doc runs start from different samples of ℘0.
    doc_runs = [r for r in data['rows'] if r['label'] == 'doc-indirect']
    assert doc_runs[0]['J'] != doc_runs[1]['J']
    # What DOC achieves here, on each repeat (in-process with the nodes' code, seeds 1 and 2 of this
    # scenario, 2026-12-16: KL(℘̂‖g) 23.4 → 2.04 and 22.4 → 1.41 bits, ratio 0.09 / 0.06; mean KL to
    # its plan 0.23 / 0.07 bits; the uniform spread's 18.8 / 20.9 bits are 9× / 15× doc's): it ends
    # near g and follows ℘*(t) on the way, while a static spread stays where it was placed.
    # On this obstacle-free 1-h hop the plan is a straight move at top speed, which assignment also
    # makes (1.89 / 1.44 bits): only reaching g is asserted for it — doc's advantage over moving
    # baselines needs obstacles or currents (Table 7.1, tests/scenario/test_paper_tables.py).
    for row in data['rows']:
        label = row['label']
        if label in ('doc-indirect', 'assignment'):
            assert row['kl_goal_final'] <= 0.2 * row['kl_goal_initial'], row
        if label == 'doc-indirect':      # the run's own report has the KL to the plan
            report = json.loads((out / f"doc-indirect-r{row['repeat']}" / 'report.json').read_text())
            assert report['kl_plan_mean'] < 0.6, report
        if label == 'uniform':
            assert row['kl_goal_final'] == pytest.approx(row['kl_goal_initial'], abs=1e-9), row   # never moved
    for doc, uniform in zip(doc_runs, [r for r in data['rows'] if r['label'] == 'uniform']):
        assert uniform['kl_goal_final'] > 4 * doc['kl_goal_final'], (doc, uniform)
    assert table['doc-indirect']['planner_runtime_s'][0] > 0 and table['uniform']['planner_runtime_s'][0] == 0
    assert (out / 'compare.png').stat().st_size > 10_000
    assert 'doc-indirect' in result.stdout and '±' in result.stdout
