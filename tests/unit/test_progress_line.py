"""The launcher's progress line shows only the scores the run has."""
from doc_planner.run_cli import progress_fields


def test_navigation_line_has_no_coverage_and_coverage_line_no_kl():
    nav = progress_fields({'t': 60.0, 'kl_goal': 12.345, 'cost_J': 812.4, 'robots_trapped': 3.0, 'agents_heard': 24.0})
    assert nav == 'KL 12.3  J 812.4  trapped 3  agents 24'
    cov = progress_fields({'t': 60.0, 'coverage': 0.4567, 'cost_J': -1.25, 'agents_heard': 100.0})
    assert cov == 'cov 0.457  J -1.25  agents 100'
    assert progress_fields({'kl_goal': float('nan'), 'agents_heard': 0.0}) == 'agents 0'
