"""Policies as data: a row of doc_msgs_py.policies plus its module is all a new policy needs, and no
source branches on a policy's name."""
import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from doc_agents.baselines import BaselinePlan, straight_pull
from doc_agents.behaviours import PolicyBehaviour, behaviour
from doc_msgs_py import policies
from doc_msgs_py.policies import POLICIES, Policy

SRC = Path(__file__).resolve().parents[2] / 'src'


def _centroid_targets(ctx, poses):
    """Every robot heads for the centroid of the swarm's start positions."""
    return BaselinePlan(ctx.policy, poses, np.tile(poses[:, :2].mean(axis=0), (ctx.n, 1)), True)


# A policy defined outside the package, as a user's module would be: goal builder + controller.
CENTROID = PolicyBehaviour(_centroid_targets, straight_pull)


def test_every_registered_policy_names_a_behaviour():
    for name in POLICIES:
        b = behaviour(name)
        assert isinstance(b, PolicyBehaviour)
        assert (b.steer is None) == policies.REGISTRY[name].planned


def test_a_policy_registered_in_one_place_runs_in_process(monkeypatch):
    from doc_msgs_py.scenario_files import load_named_scenario
    from doc_swarm.inprocess import run_scenario
    row = Policy('centroid', 'robots meet at the centroid of their starts', moves=True, planned=False,
                 goal_samples=False, static_deployment=False, global_information=True,
                 behaviour=f'{__name__}:CENTROID')
    monkeypatch.setitem(policies.REGISTRY, 'centroid', row)
    s = load_named_scenario('quickstart')
    s = dataclasses.replace(s, time=dataclasses.replace(s.time, horizon=4 * 3600.0))
    result = run_scenario(s, 'centroid', agents=6)
    start, end = result.positions[0], result.positions[-1]
    centroid = start.mean(axis=0)
    # 1 km/h for 4 h from ≤ 3 km away: every robot is at the centroid (within its U_rep jostle)
    assert np.linalg.norm(start - centroid, axis=1).max() > 300.0
    assert np.linalg.norm(end - centroid, axis=1).max() < 50.0
    assert result.report['policy'] == 'centroid' and result.report['kl_goal_final'] is not None
    with pytest.raises(ValueError, match='centroid'):
        behaviour('centroid-typo')


def test_no_source_compares_a_policy_with_a_name():
    """`policy == 'navfn'` and the like are what the registry replaces: none may come back."""
    names = set(POLICIES)
    offenders = []
    for path in SRC.rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.Compare):
                continue
            sides = [node.left, *node.comparators]
            literal = any(isinstance(n, ast.Constant) and n.value in names for n in sides)
            about_policy = any('policy' in ast.unparse(n) for n in sides if not isinstance(n, ast.Constant))
            if literal and about_policy:
                offenders.append(f'{path.relative_to(SRC)}:{node.lineno}: {ast.unparse(node)}')
    assert offenders == []
