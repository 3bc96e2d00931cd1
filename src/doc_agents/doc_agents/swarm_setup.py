"""Scenario → what an agent process needs (pure, no ROS): the AgentConfig in scenario units, the
seeded initial poses/goals of every robot, obstacles, currents, and the SI ↔ scenario-unit maps.

Every agent computes the same :class:`SwarmSetup` from the scenario and its seed, so initial poses
and baseline goal assignments agree across the swarm without a server; robot i takes row i.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from doc_msgs_py.policies import policy_info
from doc_msgs_py.scenario import Scenario
from doc_planner.currents import current_velocity
from doc_planner.plan_field import PlanField
from doc_msgs_py.units import scaled_gmm, scaled_obstacles

from .baselines import BaselinePlan, baseline_plan, seeded_rng
from .core import AgentConfig, AgentCore
from .navfn import navigation_grid

# Kernels older than this many ticks are dropped (must exceed the multi-hop gossip latency; the
# bench measures ≤ 21 rounds to full knowledge at N = 500).
MAX_AGE_TICKS = 40


@dataclass(frozen=True)
class SwarmSetup:
    scenario: Scenario
    config: AgentConfig
    baseline: BaselinePlan
    obstacles: tuple
    L: float                 # metres per scenario length unit
    T: float                 # seconds per scenario time unit
    _plans: dict = field(default_factory=dict, repr=False, compare=False)   # (version, has u) → PlanField

    def drift(self):
        """Currents ν(q) in scenario units, or None."""
        components, L, T = self.scenario.currents, self.L, self.T
        if not components:
            return None
        return lambda pts: current_velocity(np.asarray(pts) * L, components) * T / L

    def make_core(self, robot_id: int, plan=None) -> AgentCore:
        if not 0 <= robot_id < self.baseline.initial_poses.shape[0]:
            raise ValueError(f'robot_id {robot_id} outside 0..{self.baseline.initial_poses.shape[0] - 1}')
        goal = None if self.baseline.goals is None else self.baseline.goals[robot_id]
        if self.baseline.navigation is not None:
            self.baseline.navigation.field(robot_id)       # its goal's distance field, once, at set-up
        return AgentCore(robot_id, self.config, self.baseline.initial_poses[robot_id], plan=plan,
                         obstacles=self.obstacles, goal=goal, moving=self.baseline.moving,
                         rng=seeded_rng(self.scenario.seed, f'agent/{robot_id}'), drift=self.drift(),
                         navigation=self.baseline.navigation)

    def plan_field(self, plan, velocity=None) -> PlanField:
        """A decoded DensityPlan (SI) — with its PlanVelocity if given — as a PlanField in scenario
        units. One object per plan version (with or without u), so the agents of one host share it (and are stepped
        together, :func:`core.step_cores`)."""
        if velocity is not None and not velocity.belongs_to(plan):
            raise ValueError(f'plan velocity v{velocity.version} does not match plan v{plan.version} '
                             '(version, grid or times)')
        key = (plan.version, velocity is not None)
        if key not in self._plans:
            u = None if velocity is None else velocity.velocity * self.T / self.L
            self._plans[key] = PlanField(plan.times / self.T, plan.x / self.L, plan.y / self.L,
                                         plan.density * self.L ** 2, version=plan.version, velocity=u)
        return self._plans[key]

    # SI (wire) ↔ scenario units (core) for kernel rows ⟨id, stamp, x, y, θ, v⟩

def baseline_goal(scenario: Scenario, policy: str, goal_density=None):
    """Goal description (scenario units) for the goal-sample policies (sgd, assignment, navfn:
    :data:`doc_msgs_py.policies.GOAL_POLICIES`): the scenario's ``goal`` GMM, or
    ``goal_density`` = (x, y, density) in SI — for coverage, the static optimum of the cost at T_f
    (:mod:`doc_planner.static_goal`, seed 8.3). None for the other policies."""
    L = scenario.units.length
    if not policy_info(policy).goal_samples:
        return None
    if goal_density is not None:
        x, y, density = goal_density
        return (np.asarray(x) / L, np.asarray(y) / L, np.asarray(density) * L ** 2)
    if scenario.goal is not None:
        return scaled_gmm(scenario.goal, L)
    raise ValueError(f'policy {policy!r} on {scenario.name} (no `goal` in the scenario) needs a goal density: '
                     'parameter goal_density:=FILE.npz, written by `doc-swarm plan SCENARIO --static-goal`')


def swarm_setup(scenario: Scenario, policy: str | None = None, gossip_variant: str = 'push_pull',
                goal_density=None) -> SwarmSetup:
    """``goal_density``: (x, y, density) in SI for the goal-sample policies (see :func:`baseline_goal`)."""
    s = scenario
    L, T = s.units.length, s.units.time
    policy = policy or s.policy
    bounds = tuple(v / L for v in s.workspace)
    obstacles = scaled_obstacles(s)
    clearance = 0.0
    if s.objective.coverage is not None and obstacles:
        clearance = s.objective.coverage.sensor_range / L     # 8.3: deployments keep r from obstacles
    a, c = s.agents, s.control
    config = AgentConfig(
        model=a.model, speed=a.speed * T / L, max_turn_rate=a.max_turn_rate * T,
        noise_sigma=a.noise_sigma * np.sqrt(T) / L, comm_radius=a.comm_radius / L, bandwidth=a.kde_bandwidth / L,
        lookahead=a.lookahead / T, control_dt=s.time.control_dt / T, w_a=c.w_a, w_r=c.w_r,
        eta=c.eta, rho0=None if c.rho0 is None else c.rho0 / L, goal_w_a=c.sgd_w_a, goal_w_b=c.sgd_w_b, policy=policy,
        max_age=min(a.max_kernel_age, MAX_AGE_TICKS * s.time.tick) / T, bounds=bounds,
        attraction=c.attraction, support_pull=c.support_pull, feedforward=c.feedforward,
        feedback_gain=c.feedback_gain, gossip_variant=gossip_variant)
    goal = baseline_goal(s, policy, goal_density)
    b = s.baselines
    baseline = baseline_plan(policy, a.count, s.seed, bounds, scaled_gmm(s.initial, L), goal=goal,
                             obstacles=obstacles, clearance=clearance, grid_components=b.grid_components,
                             random_components=b.random_components,
                             navigation_cells=navigation_grid(bounds, (s.nx, s.ny), config.influence_distance))
    return SwarmSetup(s, config, baseline, obstacles, L, T)
