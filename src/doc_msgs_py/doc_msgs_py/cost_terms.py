"""The one registry of cost terms (the contract half): what each term of the Lagrangian is, which
objectives and planner methods it belongs to, and its default weight.

Everything that lists, defaults or validates a cost term reads it here: the scenario schema
(``objective.weights.<name>`` keys and their defaults), the loader (an unsupported (term, method)
or (term, objective) pair with a weight > 0 is a :class:`~doc_msgs_py.scenario.ScenarioError`), and
the planner, which builds each term from the scenario (:mod:`doc_planner.cost_registry`, the
implementation half — this package imports no planner code) and checks the method it is asked to
solve with against :data:`COST_TERMS` before solving (``doc-swarm plan --method`` can override the
file's method).
"""
from __future__ import annotations

from dataclasses import dataclass

PLANNER_METHODS = ('indirect', 'direct')
OBJECTIVES = ('navigation', 'coverage')


@dataclass(frozen=True)
class CostTermSpec:
    """name: the weight key ``objective.weights.<name>`` and the key of ``cost_terms`` in plan.json
    and report.json; symbol, meaning: the schema's text; defaults: weight per objective type for a
    file that leaves it out (a weight given as 0 stays 0: the term is dropped); objectives, methods:
    where a weight > 0 is allowed; why: what restricts ``methods`` (for the error message)."""
    name: str
    symbol: str
    meaning: str
    defaults: dict
    objectives: tuple = OBJECTIVES
    methods: tuple = PLANNER_METHODS
    why: str = ''


# Defaults: seed 7.2.1 (w_d = 20, w_r = 0.1, w_e = 1) and seed 8.3 (w_s = 1, w_r = 0.02 with
# obstacles, w_e = 0.1). Order = the order of the terms in L(t) (and of round-off in its sum).
COST_TERMS = (
    CostTermSpec('kl', 'w_d', 'KL(℘‖g) (7.2)', {'navigation': 20.0, 'coverage': 0.0}, objectives=('navigation',),
             why='it needs the goal density g'),
    CostTermSpec('coverage', 'w_s', '−P_s (8.15)', {'navigation': 0.0, 'coverage': 1.0}, objectives=('coverage',),
             why='it needs the targets of objective.coverage'),
    CostTermSpec('obstacle', 'w_r', '∫℘U_rep (5.3)', {'navigation': 0.1, 'coverage': 0.02}),
    CostTermSpec('energy', 'w_e', '∫℘uᵀRu (7.3)', {'navigation': 1.0, 'coverage': 0.1}),
    CostTermSpec('formation', 'w_S', 'formation error (7.6)', {'navigation': 0.0, 'coverage': 0.0}, methods=('direct',),
             why="it acts on the direct method's GMM means"),
)

TERMS = {t.name: t for t in COST_TERMS}
COST_TERM_NAMES = tuple(t.name for t in COST_TERMS)


def weight_defaults(objective_type: str) -> dict:
    """{term name: default weight} for an objective type."""
    return {t.name: t.defaults[objective_type] for t in COST_TERMS}


def schema_meaning(term: CostTermSpec) -> str:
    """The schema's meaning text of ``objective.weights.<name>``: symbol, what it weighs, and the
    methods when not every method supports it."""
    only = '' if term.methods == PLANNER_METHODS else f'; {" / ".join(term.methods)} method only'
    return f'{term.symbol}: {term.meaning}{only}'


def unsupported_term(weights: dict, objective_type: str, method: str):
    """The first term with a weight > 0 that ``objective_type`` or ``method`` does not support, as
    (key, problem) for a ScenarioError; None if every weighted term is supported."""
    for t in COST_TERMS:
        if not weights.get(t.name, 0.0) > 0:
            continue
        if objective_type not in t.objectives:
            return (f'objective.weights.{t.name}', f'a {objective_type} objective has no {t.name} term: '
                    f'{t.meaning} {t.why.removeprefix("it ")}; use 0, or objective.type {" / ".join(t.objectives)}')
        if method not in t.methods:
            return ('planner.method', f'{method} cannot optimise the {t.name} term: {t.meaning} '
                    f'{t.why.removeprefix("it ")}; use {" or ".join(t.methods)}, or objective.weights.{t.name}: 0')
    return None
