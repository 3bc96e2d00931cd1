"""How each cost term of the registry is built from a scenario: the planner's half of the one
cost-term registry (the contract half — names, weights' defaults, supported objectives and methods —
is :data:`doc_msgs_py.cost_terms.COST_TERMS`; a test keeps the two tables' names identical).

A term acts either on the density and control of a frame (a :class:`~doc_planner.problem.CostTerm`
in ``DOCProblem.terms``, which both methods and the monitor evaluate), or on the direct method's
mixture means (a :class:`~doc_planner.problem.MixtureTerm` in ``DOCProblem.mixture_terms``, e.g. the
formation error (7.6)); :func:`scored_terms` gives the monitor every term as a function of a density,
a mixture term through a z-component EM fit of ℘̂ (:class:`FittedMixtureTerm`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from doc_msgs_py.cost_terms import COST_TERMS
from doc_msgs_py.scenario import Scenario, check_cost_terms

from .costs import EnergyTerm, KLTerm, ObstacleTerm
from .gmm import fit_gmm


@dataclass(frozen=True)
class TermContext:
    """What a builder reads: the scenario, its pieces in scenario units
    (:class:`doc_planner.planning.ScaledScenario`) and the term's weight."""
    scenario: Scenario
    scaled: object
    weight: float


@dataclass(frozen=True)
class TermBuilder:
    """``build(ctx)`` → the term (None: nothing to charge, e.g. no obstacles); ``mixture``: it acts
    on the direct method's mixture means; ``at_zero_weight``: built even with weight 0 (the monitor
    reports the quantity itself, e.g. P_s)."""
    build: Callable[[TermContext], object]
    mixture: bool = False
    at_zero_weight: bool = False


def _kl(ctx):
    return KLTerm(ctx.scaled.goal_density, ctx.scaled.grid.cell_area, None, ctx.weight)


def _obstacle(ctx):
    grid, ob = ctx.scaled.grid, ctx.scenario.objective
    if not grid.obstacles:
        return None
    return ObstacleTerm.from_grid(grid, ob.obstacle_eta, ob.obstacle_rho0 / ctx.scaled.L, ctx.weight)


def _energy(ctx):
    return EnergyTerm(ctx.scaled.grid.cell_area, (1.0, 1.0), ctx.weight)


def _coverage(ctx):
    from .coverage import CoverageTerm, Sensing, TargetTracks
    s, L, T = ctx.scenario, ctx.scaled.L, ctx.scaled.T
    # tracks start at the scenario's t = 0, also in a remaining-horizon problem whose frames start
    # later (doc_planner.replan)
    cv = s.objective.coverage
    return CoverageTerm(ctx.scaled.grid, ctx.scaled.times, TargetTracks.from_spec(cv, L, T, t0=0.0),
                        Sensing.from_spec(cv, s.agents.count, L), weight=ctx.weight)


def _formation(ctx):
    from .direct import FormationTerm
    return FormationTerm(ctx.scenario.objective.formation_edge / ctx.scaled.L, ctx.weight)


BUILDERS = {
    'kl': TermBuilder(_kl),
    'coverage': TermBuilder(_coverage, at_zero_weight=True),
    'obstacle': TermBuilder(_obstacle),
    'energy': TermBuilder(_energy),
    'formation': TermBuilder(_formation, mixture=True),
}


def build_terms(scenario: Scenario, scaled) -> tuple:
    """(terms on (℘, u), mixture terms) of the scenario, in the registry's order; a term is built
    when its weight is > 0 (or ``at_zero_weight``) and the objective type has it."""
    terms, mixture = [], []
    weights, kind = scenario.objective.weights, scenario.objective.type
    for spec in COST_TERMS:
        builder = BUILDERS[spec.name]
        weight = float(weights[spec.name])
        if kind not in spec.objectives or not (weight > 0 or builder.at_zero_weight):
            continue
        term = builder.build(TermContext(scenario, scaled, weight))
        if term is not None:
            (mixture if builder.mixture else terms).append(term)
    return terms, mixture


def check_method(scenario: Scenario, method: str) -> None:
    """ScenarioError naming the key unless ``method`` supports every weighted term of the scenario."""
    check_cost_terms(scenario.objective, method)


class FittedMixtureTerm:
    """A :class:`~doc_planner.problem.MixtureTerm` evaluated on a density: its value on the means of
    a ``components``-component EM fit of ℘ on the grid (:func:`doc_planner.gmm.fit_gmm`, the fit the
    direct method seeds its frames with), so the monitor can score it on ℘̂. Evaluation only: it
    has no derivative (the fit is not differentiated) and is never handed to an optimiser."""

    def __init__(self, term, grid, components: int):
        self.term, self.name, self.weight = term, term.name, term.weight
        self.centres, self.cell_area, self.components = grid.centres(), grid.cell_area, int(components)

    def value(self, k, p, u) -> float:
        fit = fit_gmm(self.centres, np.ravel(p) * self.cell_area, self.components)
        return self.term.value_and_grad(fit.means)[0]


def scored_terms(scenario: Scenario, problem) -> list:
    """Every term of ``problem`` as a function of (℘, u) for the monitor: the (℘, u) terms as they
    are, the mixture terms through :class:`FittedMixtureTerm` with ``planner.components`` z."""
    fitted = [FittedMixtureTerm(t, problem.grid, scenario.planner.components) for t in problem.mixture_terms]
    return list(problem.terms) + fitted
