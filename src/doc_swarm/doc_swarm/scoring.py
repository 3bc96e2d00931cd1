"""Scoring what the swarm actually does (the monitor's pure core, no ROS).

From the true agent positions and controls: the centralised KDE ℘̂ on the planner's grid (5.10),
KL(℘̂‖g) (7.2), KL(℘̂‖℘*(t)), obstacle violations, and at the plan frame times the Lagrangian
L(t_k) of the planner's own cost terms evaluated on (℘̂, û), so the running J = Σ dt_k L(t_k) uses
the planner's quadrature and is directly comparable with the plan's J. The terms are the plan's own
(:func:`doc_planner.cost_registry.scored_terms`): a term on the direct method's mixture means, the
formation error (7.6), is evaluated on the means of a z-component EM fit of ℘̂. û is the kernel-weighted
(Nadaraya–Watson) average of the agents' controls: their velocity over ground minus the current
ν(x_i) (7.8), since the planner's u is the velocity relative to the flow. At the end, the track-detection Monte
Carlo of tables 8.1/8.2 on the recorded positions, and (navigation scenarios) the robots trapped away
from the goal: farther than two kernel widths from every cell where g exceeds 1 % of its peak — a
robot stalled behind an obstacle, where sgd's straight pull and U_rep balance. Everything is
computed in scenario units.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from doc_msgs_py.scenario import Scenario

from doc_planner.costs import KLTerm, kl_divergence
from doc_planner.currents import current_velocity
from doc_planner.kde import kde_on_grid
from doc_planner.obstacles import inside_obstacles
from doc_planner.plan_field import PlanField
from doc_msgs_py.units import scaled_obstacles
from doc_planner.planning import build_problem, scale_scenario
from doc_planner.cost_registry import scored_terms
from doc_planner.problem import lagrangian_value

# Where ℘̂ carries less than this fraction of its peak, û is not defined by any agent and is 0
# (it is multiplied by ℘̂ in every cost term anyway).
VELOCITY_SUPPORT = 1e-9
# A robot is trapped when farther than this many kernel widths (agents.kde_bandwidth) from every
# cell where g exceeds GOAL_MASS_FRACTION of its peak: beyond the reach of its own kernel's bulk, so
# it adds nothing to ℘̂ where g has mass.
TRAPPED_KERNEL_WIDTHS = 2.0
GOAL_MASS_FRACTION = 0.01


def goal_mass_cells(centres: np.ndarray, goal_density: np.ndarray, fraction: float = GOAL_MASS_FRACTION):
    """Cell centres (M, 2) where the goal density exceeds ``fraction`` of its peak; ``centres``
    (ny·nx, 2) row-major as :meth:`doc_planner.grid.Grid.centres`, ``goal_density`` (ny, nx)."""
    g = np.asarray(goal_density, float).ravel()
    return np.asarray(centres, float)[g > fraction * g.max()]


def trapped_robots(positions, mass_centres, radius: float) -> np.ndarray:
    """(N,) True for each robot at ``positions`` (N, 2) farther than ``radius`` from every point of
    ``mass_centres`` (M, 2); NaN rows (robots not heard) are False."""
    pts = np.atleast_2d(np.asarray(positions, float))
    heard = np.isfinite(pts).all(axis=1)
    out = np.zeros(pts.shape[0], bool)
    if heard.any():
        dist, _ = cKDTree(np.asarray(mass_centres, float)).query(pts[heard])
        out[heard] = dist > radius
    return out


@dataclass
class SwarmScorer:
    scenario: Scenario
    plan: object = None                  # doc_msgs_py.codecs.DensityPlan (SI) or None
    history_t: list = field(default_factory=list)
    history_xy: list = field(default_factory=list)
    frame_lagrangian: dict = field(default_factory=dict)   # plan frame k → (L, per-term dict)
    frame_coverage: dict = field(default_factory=dict)     # plan frame k → P_s(t_k) (8.14), coverage only
    kl_goal: list = field(default_factory=list)
    kl_plan: list = field(default_factory=list)
    violations: int = 0

    def __post_init__(self):
        s = self.scenario
        self.scaled = scale_scenario(s)
        self.problem = build_problem(s, self.scaled)
        self.terms = scored_terms(s, self.problem)    # the plan's terms, mixture terms on a fit of ℘̂
        self.L, self.T = s.units.length, s.units.time
        self.grid = self.scaled.grid
        self.bandwidth = s.agents.kde_bandwidth / self.L
        self.goal = None if self.scaled.goal_density is None else KLTerm(self.scaled.goal_density, self.grid.cell_area)
        self.obstacles = scaled_obstacles(s)
        self._obstacle_cells = self.grid.obstacle_mask()
        self.goal_mass = None if self.goal is None else goal_mass_cells(self.grid.centres(), self.goal.g)
        self.trapped_radius = TRAPPED_KERNEL_WIDTHS * self.bandwidth
        self.plan_field = None
        if self.plan is not None:
            self.plan_field = PlanField(self.plan.times / self.T, self.plan.x / self.L, self.plan.y / self.L,
                                        self.plan.density * self.L ** 2, version=self.plan.version)

    # ---------------------------------------------------------------- per tick
    def density(self, xy: np.ndarray) -> tuple:
        """℘̂ on the grid from positions in scenario units, and the raw KDE (the weights of the
        velocity average). ℘̂ lives where the planner's ℘ does: on the free cells (kernels of agents
        beside an obstacle or a wall leak into it; that mass is an artefact of the estimator, and
        inside an obstacle U_rep (5.3) is ~10⁶ times its value at ρ₀/2), renormalised to 1."""
        raw, _ = kde_on_grid(self.grid.x, self.grid.y, xy, self.bandwidth)
        p = np.where(self._obstacle_cells, 0.0, raw)
        return p / self.grid.integrate(p), raw

    def velocity_field(self, xy: np.ndarray, velocity: np.ndarray, raw: np.ndarray) -> np.ndarray:
        """û (2, ny, nx): Σ_i K(x − x_i) v_i / Σ_i K(x − x_i); ``raw`` is the unnormalised KDE."""
        u = np.zeros((2,) + self.grid.shape)
        for axis in range(2):
            weighted, _ = kde_on_grid(self.grid.x, self.grid.y, xy, self.bandwidth, values=velocity[:, axis])
            u[axis] = np.where(raw > VELOCITY_SUPPORT * raw.max(), weighted / np.maximum(raw, 1e-300), 0.0)
        return u

    def tick(self, t_s: float, positions_m: np.ndarray, velocity_ms: np.ndarray) -> dict:
        """Score one tick (SI in: positions (N, 2) m, velocities over ground (N, 2) m/s in the map
        frame); returns the per-tick numbers (scenario units for costs).

        Rows are robots in a fixed order (the history's columns); NaN rows are robots lost at this
        tick, left out of every estimate.
        """
        self.history_t.append(float(t_s))
        self.history_xy.append(np.asarray(positions_m, float).copy())
        present = np.isfinite(positions_m).all(axis=1)
        xy = np.asarray(positions_m, float)[present] / self.L
        velocity_ms = np.asarray(velocity_ms, float)[present]
        p, raw = self.density(xy)
        out = {'t': float(t_s), 'agents_heard': float(xy.shape[0])}
        if self.goal is not None:
            out['kl_goal'] = float(kl_divergence(p, self.goal.g, self.grid.cell_area, self.goal.floor))
            self.kl_goal.append(out['kl_goal'])
        if self.plan_field is not None:
            target = self.plan_field.frame(t_s / self.T)
            target = target / self.grid.integrate(target)
            plan_term = KLTerm(target, self.grid.cell_area)
            out['kl_plan'] = float(kl_divergence(p, plan_term.g, self.grid.cell_area, plan_term.floor))
            self.kl_plan.append(out['kl_plan'])
        if self.goal_mass is not None:
            out['robots_trapped'] = float(trapped_robots(xy, self.goal_mass, self.trapped_radius).sum())
        inside = int(inside_obstacles(xy, self.obstacles).sum()) if self.obstacles else 0
        self.violations += inside
        out['obstacle_violations'] = float(self.violations)
        k = self._frame_index(t_s / self.T)
        if k is not None:
            control = velocity_ms - current_velocity(xy * self.L, self.scenario.currents)
            u = self.velocity_field(xy, control * self.T / self.L, raw)
            L_k, per_term = lagrangian_value(self.terms, k, p, u)
            self.frame_lagrangian[k] = (L_k, per_term)
            out['lagrangian'] = L_k
            sensing = next((t for t in self.problem.terms if t.name == 'coverage'), None)
            if sensing is not None:         # P_s (8.14) itself: its cost term may carry weight 0
                out['coverage'] = self.frame_coverage[k] = float(sensing.coverage.probability(k, p))
        out['cost_J'] = self.running_cost()[0]
        return out

    def _frame_index(self, t: float):
        """Plan frame k whose time t_k this tick (in scenario time units) lands on, else None."""
        times = self.problem.times
        k = int(np.argmin(np.abs(times - t)))
        tick = self.scenario.time.tick / self.T
        return k if abs(times[k] - t) < 0.5 * tick and k not in self.frame_lagrangian else None

    def final_scores(self, rng: np.random.Generator) -> dict:
        """The run's scores in report.json form (README "The report"): the monitor's final report and
        the in-process runner's both take these; ``rng`` draws the track-detection Monte Carlo."""
        detected, total = self.track_detections(rng)
        J, terms = self.running_cost()
        return {
            'kl_goal_initial': self.kl_goal[0] if self.kl_goal else None,
            'kl_goal_final': self.kl_goal[-1] if self.kl_goal else None,
            'kl_plan_mean': float(np.mean(self.kl_plan)) if self.kl_plan else None,
            'cost_J': J, 'cost_terms': terms,
            'lagrangian': {str(self.problem.times[k]): v[0] for k, v in sorted(self.frame_lagrangian.items())},
            'coverage_mean': self.coverage_mean(),
            'track_detections': int(detected), 'track_targets': int(total),
            'obstacle_violations': int(self.violations),
            **self.trapped_summary(),       # robots_trapped, robots_trapped_fraction (None for coverage)
        }

    def coverage_mean(self):
        """Mean P_s (8.14) of ℘̂ over the scored plan frames, or None (navigation, or no frame yet)."""
        return float(np.mean(list(self.frame_coverage.values()))) if self.frame_coverage else None

    def running_cost(self) -> tuple:
        """J = Σ_{k≥1 scored} dt_k L(t_k) (the planner's right-end rule) and its per-term split."""
        dts = np.diff(self.problem.times)
        J, terms = 0.0, {}
        for k, (L_k, per_term) in self.frame_lagrangian.items():
            if k >= 1:
                J += dts[k - 1] * L_k
                for name, value in per_term.items():
                    terms[name] = terms.get(name, 0.0) + dts[k - 1] * value
        return J, terms

    # ---------------------------------------------------------------- end of run
    def trapped_summary(self) -> dict:
        """``robots_trapped`` (count) and ``robots_trapped_fraction`` (of the robots heard) at the last
        scored tick; both None on a coverage scenario (no g) or before any tick."""
        if self.goal_mass is None or not self.history_xy:
            return {'robots_trapped': None, 'robots_trapped_fraction': None}
        xy = self.history_xy[-1] / self.L
        heard = int(np.isfinite(xy).all(axis=1).sum())
        n = int(trapped_robots(xy, self.goal_mass, self.trapped_radius).sum())
        return {'robots_trapped': n, 'robots_trapped_fraction': n / heard if heard else None}

    def track_detections(self, rng: np.random.Generator) -> tuple:
        """(detected, total) target tracks over [T0, Tf] from the recorded positions (tables 8.1/8.2)."""
        cv = self.scenario.objective.coverage
        if cv is None or not self.history_t:
            return 0, 0
        from doc_planner.coverage import Sensing, TargetTracks
        from .tracks import count_track_detections
        n = max(r.shape[0] for r in self.history_xy)
        # Absent robots are NaN: count_track_detections drops a sensor from the pieces its missing
        # sample bounds (a stand-in position would be interpolated across the workspace).
        positions = np.full((len(self.history_xy), n, 2), np.nan)
        for i, r in enumerate(self.history_xy):
            positions[i, :r.shape[0]] = r / self.L
        times = np.array(self.history_t) / self.T
        x_min, x_max, y_min, y_max = (v / self.L for v in self.scenario.workspace)
        tracks = TargetTracks.from_spec(cv, self.L, self.T, times[0] if times.size else 0.0, self.problem.times[-1])
        return count_track_detections(positions, times, tracks, Sensing.from_spec(cv, None, self.L), cv.targets_mc,
                                      rng, workspace=(x_min, x_max, y_min, y_max))
