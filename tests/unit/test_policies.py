"""The one policy registry: every place that lists or branches on policies reads it."""
import argparse
import ast
from pathlib import Path

import pytest

from doc_msgs_py.policies import GOAL_POLICIES, POLICIES, REGISTRY, policy_info

SRC = Path(__file__).resolve().parents[2] / 'src'


def test_registry_properties():
    assert POLICIES == ('doc', 'sgd', 'assignment', 'navfn', 'uniform', 'grid', 'random')
    assert GOAL_POLICIES == ('sgd', 'assignment', 'navfn')
    static = [n for n in POLICIES if REGISTRY[n].static_deployment]
    assert static == ['uniform', 'grid', 'random']
    assert [n for n in POLICIES if REGISTRY[n].planned] == ['doc']
    assert [n for n in POLICIES if not REGISTRY[n].moves] == static
    # the goal assignments use every robot's start: sgd's greedy rule and both Hungarian ones
    assert [n for n in POLICIES if REGISTRY[n].global_information] == ['sgd', 'assignment', 'navfn']
    for name in POLICIES:
        p = policy_info(name)
        assert p.name == name and p.description and '\n' not in p.description
        assert not (p.goal_samples and p.static_deployment)
    with pytest.raises(ValueError, match='navfn'):
        policy_info('nope')
    with pytest.raises(AttributeError):
        REGISTRY['sgd'].moves = False          # frozen


def test_cli_choices_come_from_the_registry():
    from doc_swarm import compare_cli, run_cli
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    run_cli.add_parser(sub)
    compare_cli.add_parser(sub)
    run = sub.choices['run']
    action = next(a for a in run._actions if a.dest == 'policy')
    assert tuple(action.choices) == POLICIES
    compare = sub.choices['compare']
    assert next(a for a in compare._actions if a.dest == 'policies').default == ','.join(POLICIES)


def test_no_other_tuple_of_policy_names_in_the_sources():
    """A literal tuple/list holding three or more policy names outside policies.py is a second registry."""
    names = set(POLICIES)
    offenders = []
    for path in SRC.rglob('*.py'):
        if path.name == 'policies.py':
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
                values = [e.value for e in node.elts if isinstance(e, ast.Constant)]
                if sum(v in names for v in values) >= 3:
                    offenders.append(f'{path.relative_to(SRC)}:{node.lineno}')
    assert offenders == []
    from doc_msgs_py import scenario
    assert scenario.POLICIES is POLICIES
