"""The launcher's progress line shows only the scores the run has."""
from doc_swarm.run_cli import progress_fields


def test_navigation_line_has_no_coverage_and_coverage_line_no_kl():
    nav = progress_fields({'t': 60.0, 'kl_goal': 12.345, 'cost_J': 812.4, 'robots_trapped': 3.0, 'agents_heard': 24.0})
    assert nav == 'KL 12.3  J 812.4  trapped 3  agents 24'
    cov = progress_fields({'t': 60.0, 'coverage': 0.4567, 'cost_J': -1.25, 'agents_heard': 100.0})
    assert cov == 'cov 0.457  J -1.25  agents 100'
    assert progress_fields({'kl_goal': float('nan'), 'agents_heard': 0.0}) == 'agents 0'


def test_plan_ready_line_says_when_a_plan_stopped_early_or_is_infeasible(tmp_path):
    from doc_msgs_py.codecs import KeyValueReport
    from doc_swarm.run_cli import plan_ready_line
    ok = KeyValueReport('planner', {'J': 5933.7, 'iterations': 120.0, 'feasible': 1.0}, 'ok', 'done')
    assert plan_ready_line(ok, tmp_path) == 'plan ready: J = 5933.7, 120 iterations'
    capped = KeyValueReport('planner', {'J': 8068.0, 'iterations': 200.0, 'feasible': 0.0, 'fv_residual_max': 0.31,
                                        'stopped_at_iteration_limit': 1.0}, 'warn', 'done')
    line = plan_ready_line(capped, tmp_path)
    assert 'stopped at the iteration limit' in line and 'INFEASIBLE (frames up to 0.31 L1' in line
    assert line.endswith(f'(see {tmp_path / "plan.json"})')
