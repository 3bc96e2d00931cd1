"""The one registry of swarm policies: what each is, and the properties the rest of the code asks.

Everything that lists, validates or branches on a policy reads it here (the scenario schema, the
baselines, the CLI's ``--policy`` choices, ``compare``), so the names exist in one place and in one
order: :data:`POLICIES`. A row also names the module that implements the policy on the agents
(``behaviour``, resolved by :func:`doc_agents.behaviours.behaviour`): adding a policy is that module
and one row here (README, "Policies").
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Policy:
    """name; description (one line); moves: the robots move (False: sensors placed and kept still);
    planned: steered by the planner's ℘* (needs the planner node); goal_samples: each robot heads for
    its own goal state sampled from g (or, on a coverage scenario, from the static optimum of 8.3);
    static_deployment: positions sampled once from a fixed deployment density (8.3);
    global_information: the robots' controls use every robot's state (here: all start positions, for
    the goal assignment), not only what their radio neighbours tell them; behaviour: ``module:attribute``
    of its :class:`doc_agents.behaviours.PolicyBehaviour` (goal builder and controller) — a name, not
    an import, so this package stays below doc_agents."""
    name: str
    description: str
    moves: bool
    planned: bool
    goal_samples: bool
    static_deployment: bool
    global_information: bool
    behaviour: str


_REGISTRY = (
    Policy('doc', "DOC: steer down ½(℘̂ − ℘*)² + U_rep (5.5) toward the planner's optimal density, ℘̂ from "
                  "gossiped kernels of radio neighbours", moves=True, planned=True, goal_samples=False,
           static_deployment=False, global_information=False, behaviour='doc_agents.behaviours:PLANNED'),
    Policy('sgd', 'stochastic gradient descent (8.3): goal samples of g, greedy closest-pair assignment over '
                  "every robot's start, straight-line pull + U_rep", moves=True, planned=False,
           goal_samples=True, static_deployment=False, global_information=True, behaviour='doc_agents.baselines:SGD'),
    Policy('assignment', "goal samples of g, Hungarian assignment of minimum total squared distance over every "
                         "robot's start (CAPT), straight-line pull + U_rep", moves=True, planned=False,
           goal_samples=True, static_deployment=False, global_information=True,
           behaviour='doc_agents.baselines:ASSIGNMENT'),
    Policy('navfn', "goal samples of g, Hungarian assignment of minimum total geodesic distance over every "
                    "robot's start, descent of the geodesic distance to the goal + U_rep (navigation function)",
           moves=True, planned=False, goal_samples=True, static_deployment=False, global_information=True,
           behaviour='doc_agents.navfn:NAVFN'),
    Policy('uniform', 'static deployment: sensors placed uniformly over W, at least r from obstacles (8.3)',
           moves=False, planned=False, goal_samples=False, static_deployment=True, global_information=False,
           behaviour='doc_agents.baselines:UNIFORM'),
    Policy('grid', 'static deployment: sensors placed from a lattice Gaussian mixture, components overlapping '
                   'obstacles removed (8.3)', moves=False, planned=False, goal_samples=False,
           static_deployment=True, global_information=False, behaviour='doc_agents.baselines:GRID'),
    Policy('random', 'static deployment: sensors placed from a Gaussian mixture with random means at least r '
                     'from obstacles (8.3)', moves=False, planned=False, goal_samples=False,
           static_deployment=True, global_information=False, behaviour='doc_agents.baselines:RANDOM'),
)

REGISTRY = {p.name: p for p in _REGISTRY}
POLICIES = tuple(p.name for p in _REGISTRY)
GOAL_POLICIES = tuple(p.name for p in _REGISTRY if p.goal_samples)


def policy_info(name: str) -> Policy:
    """The :class:`Policy` called ``name``; ValueError naming the choices otherwise."""
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f'policy must be one of {POLICIES}, got {name!r}') from None


def policy_table_markdown() -> str:
    """The README's table of policies (a test keeps the two identical)."""
    yes_no = lambda flag: 'yes' if flag else 'no'   # noqa: E731
    global_note = "yes: every robot's start (goal assignment)"
    lines = ['| policy | what the robots do | moves | uses the planner | global information |', '|---|---|---|---|---|']
    for p in _REGISTRY:
        lines.append(f'| `{p.name}` | {p.description} | {yes_no(p.moves)} | {yes_no(p.planned)} | '
                     f'{global_note if p.global_information else "no"} |')
    return '\n'.join(lines)
