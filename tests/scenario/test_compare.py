"""`doc-swarm compare` runs each policy through the real launcher and tabulates mean ± std."""
import json
import subprocess

import pytest
import yaml

from doc_planner.procs import ros2_run_command
from tests.ros.test_agents_lockstep import SCENARIO

pytestmark = [pytest.mark.ros, pytest.mark.scenario]


def test_compare_small_navigation(tmp_path):
    path = tmp_path / 'small.yaml'
    path.write_text(yaml.safe_dump(dict(SCENARIO, planner={'method': 'indirect', 'max_iter': 60})))
    out = tmp_path / 'cmp'
    result = subprocess.run(ros2_run_command('doc_planner', 'doc-swarm', args=[
        'compare', str(path), '--policies', 'doc,assignment,uniform', '--repeats', '2', '--out', str(out)]),
        capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    data = json.loads((out / 'compare.json').read_text())
    table = {e['label']: e for e in data['table']}
    assert set(table) == {'doc-indirect', 'assignment', 'uniform'}
    assert all(e['runs'] == 2 and not e['failed'] for e in table.values())
    # Different seeds per repeat: the two doc runs start from different samples of ℘0.
    doc_runs = [r for r in data['rows'] if r['label'] == 'doc-indirect']
    assert doc_runs[0]['J'] != doc_runs[1]['J']
    # Moving to the goal beats a static deployment spread over the whole workspace.
    assert table['doc-indirect']['kl_goal_final'][0] < table['uniform']['kl_goal_final'][0]
    assert table['assignment']['kl_goal_final'][0] < table['uniform']['kl_goal_final'][0]
    assert table['doc-indirect']['planner_runtime_s'][0] > 0 and table['uniform']['planner_runtime_s'][0] == 0
    assert (out / 'compare.png').stat().st_size > 10_000
    assert 'doc-indirect' in result.stdout and '±' in result.stdout
