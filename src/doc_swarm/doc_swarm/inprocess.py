"""A scenario run in one process with the code the nodes run (pure, no ROS).

What each node does, without the graph in between:

* planner node — :func:`doc_planner.planning.solve_scenario` (only for ``doc``; baselines need no
  plan), its arrays handed over as the decoded ``/doc/plan`` and ``/doc/plan/velocity`` would be
  (same SI arrays; nothing is encoded);
* launcher — for the goal-sample policies (``sgd``, ``assignment``, ``navfn``:
  :data:`doc_msgs_py.policies.GOAL_POLICIES`) on a scenario without ``goal`` (coverage), the static goal
  density of :func:`doc_planner.static_goal.scenario_static_goal` (seed 8.3), as ``run`` writes it;
* agent / agent_host nodes — :func:`doc_agents.swarm_setup.swarm_setup`, ``make_core`` per robot and,
  once the plan is there, ``set_plan(setup.plan_field(plan, velocity))`` (velocity only when the
  config feeds forward); per tick every robot steps from the previous tick to t
  (:class:`doc_agents.core.SwarmSim`, one vectorised :func:`~doc_agents.core.step_cores`), then
  ``doc`` robots gossip at t (:meth:`SwarmSim.gossip_round`: send, replies, all delivered before
  the next step — what ``take_pending`` achieves in the nodes); baselines do not gossip;
* sim_clock — ticks t = k·tick, k = 0 … until t ≥ horizon;
* monitor — :class:`doc_swarm.scoring.SwarmScorer` built with the plan (None for baselines),
  ``tick(t, positions, velocity over ground)`` at every tick from t = 0, and the report's numbers
  as ``monitor_node`` computes them at the horizon (track Monte Carlo seeded with the scenario seed).

Differences from a launcher run, by construction: integrator noise comes from one generator for the
swarm (a node draws from its own robot's), and the in-process radio delivers every message of a
round (DDS may deliver some a tick later).
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from doc_msgs_py.policies import policy_info
from doc_msgs_py.scenario import Scenario
from doc_planner.planning import solve_scenario
from doc_swarm.scoring import SwarmScorer

from doc_agents.baselines import seeded_rng
from doc_agents.core import SwarmSim
from doc_agents.swarm_setup import swarm_setup


@dataclass(frozen=True)
class PlanArrays:
    """The decoded plan as agents and monitor see it (SI): the fields they read of DensityPlan."""
    times: np.ndarray        # (K+1,) s
    x: np.ndarray            # (nx,) m, cell centres
    y: np.ndarray            # (ny,) m
    density: np.ndarray      # (K+1, ny, nx) 1/m²
    version: int = 0


@dataclass(frozen=True)
class PlanVelocityArrays:
    """The decoded plan velocity (SI): u* (K, 2, ny, nx) m/s of plan ``version``."""
    velocity: np.ndarray
    times: np.ndarray
    version: int = 0

    def belongs_to(self, plan: PlanArrays) -> bool:
        """Same version, grid and frames as ``plan`` (the codec's check)."""
        return (self.version == plan.version and self.velocity.shape[2:] == plan.density.shape[1:]
                and self.velocity.shape[0] + 1 == plan.density.shape[0] and np.allclose(self.times, plan.times))


@dataclass(frozen=True)
class Plan:
    """A solved plan: what the planner node publishes, its summary (plan.json) and wall time."""
    density: PlanArrays
    velocity: PlanVelocityArrays
    summary: dict
    wall_s: float


@dataclass
class InProcessResult:
    """Outcome of :func:`run_scenario` (like scipy's OptimizeResult): ``report`` has the monitor's
    report.json keys that apply in-process; ``positions`` (ticks, N, 2) m at ``times`` s."""
    policy: str
    report: dict
    times: np.ndarray
    positions: np.ndarray
    plan_wall_s: float = 0.0
    run_wall_s: float = 0.0
    plan_summary: dict = field(default_factory=dict)


def with_agents(scenario: Scenario, agents: int | None) -> Scenario:
    """The scenario with ``agents.count`` overridden (the launcher's ``--agents``)."""
    if agents is None:
        return scenario
    return dataclasses.replace(scenario, agents=dataclasses.replace(scenario.agents, count=int(agents)))


def make_plan(scenario: Scenario, method: str | None = None) -> Plan:
    """Solve as the planner node does and keep what it publishes (plan version 0)."""
    started = time.perf_counter()
    arrays, summary = solve_scenario(scenario, method=method)
    wall = time.perf_counter() - started
    times = np.asarray(arrays['t'], float)
    density = PlanArrays(times, np.asarray(arrays['x'], float), np.asarray(arrays['y'], float),
                         np.asarray(arrays['density'], float))
    return Plan(density, PlanVelocityArrays(np.asarray(arrays['velocity'], float), times), summary, wall)


def static_goal(scenario: Scenario) -> tuple:
    """(x, y, density) SI of the sgd/assignment goal on a coverage scenario, as the launcher computes it."""
    from doc_planner.static_goal import scenario_static_goal
    arrays, _ = scenario_static_goal(scenario)
    return arrays['x'], arrays['y'], arrays['density']


def _tick_times(scenario: Scenario) -> np.ndarray:
    """The sim_clock's times k·tick (s), k = 0 … the first at or past the horizon."""
    tick, horizon = scenario.time.tick, scenario.time.horizon
    n = int(np.ceil(horizon / tick - 1e-9 * max(1.0, horizon / tick)))
    return np.arange(n + 1) * tick


def run_scenario(scenario: Scenario, policy: str, *, agents: int | None = None, method: str | None = None,
                 plan: Plan | None = None, goal_density=None) -> InProcessResult:
    """Run ``policy`` on ``scenario`` (``agents`` overrides the count; ``method`` the planner's).

    ``plan``: a :func:`make_plan` result to reuse (doc only; solved here if None). ``goal_density``:
    a :func:`static_goal` result to reuse (goal-sample policies without a scenario goal; computed if None).
    """
    s = dataclasses.replace(with_agents(scenario, agents), policy=policy)
    method = method or s.planner.method
    planned = policy_info(policy).planned
    if planned and plan is None:
        plan = make_plan(s, method)
    if not planned:
        plan = None
    goal_samples = policy_info(policy).goal_samples
    if goal_samples and s.goal is None and goal_density is None:
        goal_density = static_goal(s)
    setup = swarm_setup(s, policy, goal_density=goal_density if goal_samples and s.goal is None else None)
    cores = [setup.make_core(i) for i in range(s.agents.count)]
    if plan is not None:
        velocity = plan.velocity if setup.config.feedforward else None
        field_ = setup.plan_field(plan.density, velocity)
        for core in cores:
            core.set_plan(field_)
    sim = SwarmSim(cores, seeded_rng(s.seed, 'inprocess'))
    scorer = SwarmScorer(s, None if plan is None else plan.density)
    L, T = setup.L, setup.T
    times = _tick_times(s)
    started = time.perf_counter()
    last = None
    for k, t in enumerate(times):
        if k > 0:
            sim.step(times[k - 1] / T, (t - times[k - 1]) / T)
            if planned:
                sim.gossip_round(t / T)
        poses = np.array([c.pose for c in cores])
        velocity_ms = np.array([c.velocity for c in cores]) * (L / T)
        last = scorer.tick(float(t), poses[:, :2] * L, velocity_ms)
    report = _report(s, scorer, last, method if planned else 'none', time.perf_counter() - started)
    return InProcessResult(policy, report, np.array(scorer.history_t), np.array(scorer.history_xy),
                           plan.wall_s if plan is not None else 0.0, report['wall_time_s'],
                           dict(plan.summary) if plan is not None else {})


def _report(s: Scenario, sc: SwarmScorer, last: dict, method: str, wall: float) -> dict:
    """The monitor's final report for the keys that apply (its scores: ``SwarmScorer.final_scores``)."""
    return {'scenario': s.name, 'policy': s.policy, 'method': method, 'agents': s.agents.count, 'seed': s.seed,
            'sim_time_s': last['t'], 'wall_time_s': wall, **sc.final_scores(np.random.default_rng(s.seed))}
