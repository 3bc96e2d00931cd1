"""The one cost-term registry: contract table (doc_msgs_py.cost_terms) and builders (doc_planner.cost_registry)."""
import dataclasses
import itertools

import numpy as np
import pytest

from doc_msgs_py import cost_terms
from doc_msgs_py.scenario import ScenarioError, parse_scenario
from doc_msgs_py.scenario_files import load_named_scenario
from doc_planner.cost_registry import BUILDERS, FittedMixtureTerm, build_terms, scored_terms
from doc_planner.gmm import gmm_density
from doc_planner.planning import build_problem, scale_scenario, solve_problem
from doc_planner.problem import lagrangian, lagrangian_value

from tests.unit.test_scenario import with_change


def test_every_declared_term_has_a_builder_and_nothing_else_does():
    assert set(BUILDERS) == set(cost_terms.COST_TERM_NAMES)
    assert cost_terms.COST_TERM_NAMES == ('kl', 'coverage', 'obstacle', 'energy', 'formation')


def test_an_unsupported_method_is_an_error_from_the_registry_data(monkeypatch):
    """Restricting a term in the table is all it takes: the loader then rejects the pair."""
    parse_scenario(with_change('planner.method', 'indirect'))                # energy 0.1 > 0, fine
    restricted = tuple(dataclasses.replace(t, methods=('direct',), why='it is restricted here')
                       if t.name == 'energy' else t for t in cost_terms.COST_TERMS)
    monkeypatch.setattr(cost_terms, 'COST_TERMS', restricted)
    with pytest.raises(ScenarioError, match=r'^planner\.method: indirect cannot optimise the energy term: '
                                            r'∫℘uᵀRu \(7\.3\) is restricted here; use direct, or '
                                            r'objective\.weights\.energy: 0$'):
        parse_scenario(with_change('planner.method', 'indirect'))
    parse_scenario(with_change('objective.weights', {'coverage': 1, 'energy': 0}))   # weight 0 needs no method


def test_a_term_outside_its_objective_is_an_error():
    with pytest.raises(ScenarioError, match=r'^objective\.weights\.kl: a coverage objective has no kl term'):
        parse_scenario(with_change('objective.weights', {'coverage': 1, 'kl': 3}))


def test_the_solver_checks_the_method_it_is_given():
    """`doc-swarm plan --method indirect` on a formation scenario: the file's method was direct, the
    override is checked before any iteration (before: the formation term was silently dropped)."""
    s = load_named_scenario('ch7_formation')
    problem = build_problem(s)
    assert [t.name for t in problem.mixture_terms] == ['formation']
    with pytest.raises(ScenarioError, match=r'^planner\.method: indirect cannot optimise the formation term'):
        solve_problem(s, problem, 'indirect')
    from doc_planner.indirect import solve_indirect
    with pytest.raises(ValueError, match='formation'):
        solve_indirect(problem, max_iter=1)


def test_builders_follow_the_weights_and_the_objective():
    s = load_named_scenario('quickstart')
    terms, mixture = build_terms(s, scale_scenario(s))
    assert [(t.name, t.weight) for t in terms] == [('kl', 20.0), ('obstacle', 0.1), ('energy', 1.0)]
    assert mixture == []
    c = parse_scenario(with_change('objective.weights', {'coverage': 0, 'energy': 0.1}))
    terms, _ = build_terms(c, scale_scenario(c))
    assert [(t.name, t.weight) for t in terms] == [('coverage', 0.0), ('obstacle', 0.02), ('energy', 0.1)]


def test_the_monitor_scores_the_formation_on_a_fit_of_the_density():
    """S (7.6) of ℘̂ = three blobs: 0 on the goal's equilateral triangle (edge 2 km), and the pair sum
    Σ|‖μ_m − μ_l‖ − a| computed here from the blobs' own centres when they are not."""
    s = load_named_scenario('ch7_formation')
    problem = build_problem(s)
    scored = scored_terms(s, problem)
    assert [t.name for t in scored] == ['kl', 'obstacle', 'energy', 'formation']
    fitted = scored[-1]
    assert isinstance(fitted, FittedMixtureTerm) and fitted.weight == 20.0
    grid = problem.grid
    u = np.zeros((2,) + grid.shape)
    for centres, a in ((s.goal.means / 1000.0, 2.0), (np.array([[11.0, 7.5], [13.5, 7.5], [12.5, 10.5]]), 2.0)):
        p = gmm_density(grid.centres(), np.full(3, 1 / 3), centres, np.full((3, 2, 2), 0.1 * np.eye(2)))
        p = p.reshape(grid.shape) / grid.integrate(p.reshape(grid.shape))
        expected = sum(abs(np.linalg.norm(centres[i] - centres[j]) - a)
                       for i, j in itertools.combinations(range(3), 2))
        # EM on the grid recovers the blob centres to a fraction of a cell; smoothing costs ≤ 3·1e-3·a
        assert fitted.value(1, p, u) == pytest.approx(expected, abs=0.05)
        L, per_term = lagrangian_value(scored, 1, p, u)
        L_rest, _, _, _ = lagrangian(problem.terms, 1, p, u)
        assert per_term['formation'] == pytest.approx(20.0 * fitted.value(1, p, u))
        assert L == pytest.approx(L_rest + per_term['formation'])


def test_the_monitor_reports_every_term_the_plan_has():
    from doc_swarm.scoring import SwarmScorer
    s = load_named_scenario('ch7_formation')
    scorer = SwarmScorer(s)
    assert [t.name for t in scorer.terms] == ['kl', 'obstacle', 'energy', 'formation']
    # a tick on a plan frame scores the formation of where the robots are: three tight clusters on
    # a 2 km triangle (positions in metres) → S ≈ 0; the same clusters 1.5× as far apart → S ≈ 3 × 1 km
    rng = np.random.default_rng(0)
    for spread, expected in ((1.0, 0.0), (1.5, 3.0)):
        scorer = SwarmScorer(s)
        centre = s.goal.means.mean(axis=0)
        clusters = centre + spread * (s.goal.means - centre)
        xy = np.repeat(clusters, 40, axis=0) + rng.normal(scale=150.0, size=(120, 2))
        out = scorer.tick(0.0, xy, np.zeros_like(xy))
        S = scorer.frame_lagrangian[0][1]['formation'] / 20.0
        # the KDE near the east wall is renormalised onto W, pulling that cluster's fitted mean in a little
        assert S == pytest.approx(expected, abs=0.3), out
