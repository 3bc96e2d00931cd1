"""What a policy of the registry does on the agents: its goal builder and its controller (no ROS).

Each row of :data:`doc_msgs_py.policies.REGISTRY` names, in ``Policy.behaviour``, the
``module:attribute`` of its :class:`PolicyBehaviour` (e.g. ``doc_agents.baselines:SGD``);
:func:`behaviour` imports that module on first use, so an agent process loads only the module of the
policy it runs, and core, baselines and swarm set-up never branch on a policy's name.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

from doc_msgs_py.policies import policy_info


@dataclass(frozen=True)
class SetupContext:
    """What a goal builder reads, identical on every agent (scenario units): ``n`` robots, scenario
    ``seed``, ``bounds`` (x_min, x_max, y_min, y_max), ``initial`` ℘0 (GMM-like), ``goal`` for the
    goal-sample policies (:func:`doc_agents.baselines.sample_goal_states`), ``obstacles``,
    ``clearance`` r from obstacles (8.3), the grid / random deployments' component counts,
    ``static_mode`` 'placed' | 'drive' and ``navigation_cells`` (nx, ny) of a navigation grid."""
    policy: str
    n: int
    seed: int
    bounds: tuple
    initial: object
    goal: object = None
    obstacles: tuple = ()
    clearance: float = 0.0
    grid_components: int = 16
    random_components: int = 16
    static_mode: str = 'placed'
    navigation_cells: tuple | None = None


@dataclass(frozen=True)
class PolicyBehaviour:
    """``targets(ctx, poses)`` → :class:`doc_agents.baselines.BaselinePlan` from the seeded initial
    poses (N, 3): the goal builder. ``steer(points, goals, navigation, obstacles, w_a, w_b, eta, rho0)``
    → (U (N,), ∇U (N, 2)) toward the goals: the controller; None for a planned policy, which steers
    down the DOC potential (5.5) of :mod:`doc_agents.core`. ``needs_navigation``: its moving robots
    need the plan's ``navigation`` field (:class:`doc_agents.navfn.NavigationField`)."""
    targets: Callable
    steer: Callable | None = None
    needs_navigation: bool = False


def _planned_targets(ctx: SetupContext, poses):
    from .baselines import BaselinePlan
    return BaselinePlan(ctx.policy, poses, None, True)


# ``doc``: no goals, every robot moves, steered by the planner's ℘* (core's DOC law).
PLANNED = PolicyBehaviour(_planned_targets)


@lru_cache(maxsize=None)
def behaviour(policy: str) -> PolicyBehaviour:
    """The :class:`PolicyBehaviour` the registry names for ``policy`` (ValueError for an unknown one)."""
    module, _, attribute = policy_info(policy).behaviour.partition(':')
    found = getattr(importlib.import_module(module), attribute)
    if not isinstance(found, PolicyBehaviour):
        raise TypeError(f'{policy_info(policy).behaviour} is not a PolicyBehaviour')
    return found
