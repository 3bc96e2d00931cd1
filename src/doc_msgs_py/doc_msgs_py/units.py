"""The scenario's own units (README "Writing your own scenario": `units.length`, `units.time`).

A loaded :class:`~doc_msgs_py.scenario.Scenario` is SI. The planner, the agents' cores and the scorer
work in the scenario's units (e.g. km and h), because the seed's cost weights and gains are stated in
them; these are the one place geometry is converted, shared by every package.
"""
from __future__ import annotations

from doc_msgs_py.scenario import CircleObstacle, GMMSpec, PolygonObstacle, Scenario


def scaled_obstacles(scenario: Scenario) -> tuple:
    """The scenario's obstacles with lengths divided by ``units.length``."""
    L = scenario.units.length
    return tuple(CircleObstacle(o.center / L, o.radius / L) if isinstance(o, CircleObstacle)
                 else PolygonObstacle(o.points / L) for o in scenario.obstacles)


def scaled_gmm(spec: GMMSpec, L: float) -> GMMSpec:
    """A Gaussian mixture in lengths of ``L``: means / L, covariances / L²."""
    return GMMSpec(spec.weights, spec.means / L, spec.covs / L ** 2)
