"""Scenario file v1 (README "Writing your own scenario"): YAML → typed, validated objects in SI units.

Every problem is reported as one line naming the key, e.g.
``agents.count: must be a positive integer, got -3``; the CLI prints it and exits 2 before anything
starts. Lengths convert with ``units.length`` (m or km), times with ``units.time`` (s or h); turn
rates are always rad/s. ``Scenario.units`` keeps the scale so the planner can work (and report
costs) in the scenario's own units, as the paper's weights assume.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .cost_terms import COST_TERM_NAMES, OBJECTIVES, PLANNER_METHODS, unsupported_term
from .geometry import inside_polygon
from .policies import POLICIES
from .scenario_schema import CONTROL_LAWS, DYNAMICS, PLANNER_STARTS, REQUIRED, WEIGHT_DEFAULTS, Derived, default, first_unknown_key

LENGTH_UNITS = {'m': 1.0, 'km': 1000.0}
TIME_UNITS = {'s': 1.0, 'min': 60.0, 'h': 3600.0}
MAX_AGENTS = 100_000
MAX_CELLS_PER_AXIS = 1024


class ScenarioError(ValueError):
    """An invalid scenario: ``key`` is the dotted path of the offending entry."""

    def __init__(self, key: str, problem: str):
        super().__init__(f'{key}: {problem}')
        self.key = key


@dataclass(frozen=True)
class Units:
    length_name: str
    time_name: str
    length: float            # metres per scenario length unit
    time: float              # seconds per scenario time unit


@dataclass(frozen=True)
class GMMSpec:
    weights: np.ndarray      # (z,), sum 1
    means: np.ndarray        # (z, 2) m
    covs: np.ndarray         # (z, 2, 2) m², SPD


@dataclass(frozen=True)
class PolygonObstacle:
    points: np.ndarray       # (m, 2) m, m ≥ 3, non-zero area


@dataclass(frozen=True)
class CircleObstacle:
    center: np.ndarray       # (2,) m
    radius: float            # m


@dataclass(frozen=True)
class CurrentComponent:
    """One additive term of the current field ν(q) (7.2.2); speeds m/s, lengths m.

    ``uniform``: constant ``velocity``; ``jet``: ``velocity`` scaled by a Gaussian profile of
    half-width ``width`` across the line through ``center`` along ``velocity``; ``vortex``:
    a Lamb–Oseen-like swirl of peak speed ``speed`` at radius ``width`` around ``center``.
    """

    type: str
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    center: np.ndarray = field(default_factory=lambda: np.zeros(2))
    width: float = 0.0
    speed: float = 0.0


@dataclass(frozen=True)
class TimeSpec:
    horizon: float           # s
    plan_dt: float           # s, plan frame spacing
    control_dt: float        # s, integration step
    tick: float              # s, sim_clock tick

    @property
    def frames(self) -> int:
        """K + 1 plan frames."""
        return int(round(self.horizon / self.plan_dt)) + 1


@dataclass(frozen=True)
class AgentSpec:
    count: int
    model: str               # unicycle | single_integrator
    speed: float             # m/s
    max_turn_rate: float     # rad/s
    noise_sigma: float       # m/√s, (7.8)
    comm_radius: float       # m
    kde_bandwidth: float     # m, √c
    lookahead: float         # s, δt of (5.1)
    max_kernel_age: float    # s, kernels older than this are dropped
    dynamics: str = 'embedded'   # embedded | external (odom in, cmd_vel out)


@dataclass(frozen=True)
class CoverageSpec:
    k: int
    sensor_range: float      # m
    target: GMMSpec
    heading_intervals: np.ndarray   # (n, 2) rad
    target_speed: float      # m/s
    targets_mc: int


@dataclass(frozen=True)
class ObjectiveSpec:
    type: str                # navigation | coverage
    weights: dict            # kl, coverage, obstacle, energy, formation (dimensionless)
    coverage: CoverageSpec | None
    formation_edge: float | None   # m, equilateral triangle edge for (7.6)
    obstacle_eta: float      # η of (5.3), planner cost
    obstacle_rho0: float     # ρ0 of (5.3), m


@dataclass(frozen=True)
class ControlSpec:
    law: str                 # 'doc' | 'paper': which defaults the four keys below took (scenario_schema.CONTROL_LAWS)
    w_a: float               # attraction weight of (5.5)
    w_r: float               # repulsion weight of (5.5)
    eta: float | None        # η of (5.3); None: scaled to the plan (doc_agents.control defaults)
    rho0: float | None       # m, ρ0 of (5.3); None: 2 × kde_bandwidth
    sgd_w_a: float
    sgd_w_b: float
    attraction: str          # 'pointwise' = (5.1) as printed; 'functional' = gradient of ∫½(℘̂ − ℘*)²
    support_pull: float      # weight of the pull back toward ℘*'s support (0 = off, the paper)
    feedforward: bool        # steer along the planner's u*(x, t) plus feedback (False = the paper)
    feedback_gain: float     # with feedforward: share of the speed given to the −∇U direction


@dataclass(frozen=True)
class BaselineSpec:
    grid_components: int = 16     # grid deployment: lattice components kept off the obstacles (seed 8.3)
    random_components: int = 16   # random deployment: mixture components (seed 8.3)


@dataclass(frozen=True)
class PlannerSpec:
    method: str              # indirect | direct
    components: int          # z of the direct method
    basis: int               # control basis functions per axis, indirect method
    max_iter: int
    tol: float
    starts: tuple | None = None          # multi-start candidates; None: the objective's default
    start_iterations: int | None = None  # iterations per start before the best continues; None: default


@dataclass(frozen=True)
class SimSpec:
    mode: str                # lockstep | free
    real_time_factor: float
    stale_timeout: float     # wall seconds before a silent agent is marked stale


@dataclass(frozen=True)
class Scenario:
    name: str
    units: Units
    workspace: tuple         # (x_min, x_max, y_min, y_max) m
    nx: int
    ny: int
    time: TimeSpec
    obstacles: tuple
    agents: AgentSpec
    initial: GMMSpec
    goal: GMMSpec | None
    currents: tuple
    objective: ObjectiveSpec
    control: ControlSpec
    planner: PlannerSpec
    sim: SimSpec
    policy: str
    seed: int
    baselines: BaselineSpec = field(default_factory=BaselineSpec)
    source: str = ''


# ---------------------------------------------------------------- readers

_MISSING = object()


def _get(d: dict, key: str, path: str, fallback=_MISSING):
    """``d[key]``; if absent, ``fallback`` or else the schema's default (error if it has none)."""
    if not isinstance(d, dict):
        raise ScenarioError(path or '(file)', f'must be a mapping, got {type(d).__name__}')
    if key in d:
        return d[key]
    if fallback is not _MISSING:
        return fallback
    dotted = f'{path}.{key}' if path else key
    value = default(re.sub(r'\[\d+\]', '[]', dotted))
    if value is REQUIRED:
        raise ScenarioError(dotted, 'is required')
    if isinstance(value, Derived):
        raise AssertionError(f'{dotted}: a derived default must be computed by the loader')
    return value


def _number(value, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(key, f'must be a finite number, got {value!r}')
    return float(value)


def _positive(value, key: str) -> float:
    v = _number(value, key)
    if v <= 0:
        raise ScenarioError(key, f'must be positive, got {value!r}')
    return v


def _optional_positive(value, key: str):
    return None if value is None else _positive(value, key)


def _non_negative(value, key: str) -> float:
    v = _number(value, key)
    if v < 0:
        raise ScenarioError(key, f'must be non-negative, got {value!r}')
    return v


def _boolean(value, key: str) -> bool:
    if not isinstance(value, bool):
        raise ScenarioError(key, f'must be true or false, got {value!r}')
    return value


def _positive_int(value, key: str, maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
        raise ScenarioError(key, f'must be a positive integer, got {value!r}')
    if maximum is not None and value > maximum:
        raise ScenarioError(key, f'must be at most {maximum}, got {value!r}')
    return value


def _choice(value, key: str, options) -> str:
    if value not in options:
        raise ScenarioError(key, f'must be one of {", ".join(options)}, got {value!r}')
    return value


def _vector(value, key: str, length: int) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != length:
        raise ScenarioError(key, f'must be a list of {length} numbers, got {value!r}')
    return np.array([_number(v, f'{key}[{i}]') for i, v in enumerate(value)])


def _interval(value, key: str) -> tuple:
    lo, hi = _vector(value, key, 2)
    if not hi > lo:
        raise ScenarioError(key, f'must be [low, high] with low < high, got {value!r}')
    return lo, hi


def _gmm(value, key: str, length: float, workspace) -> GMMSpec:
    comps = _get(value, 'gmm', key)
    key = f'{key}.gmm'
    if not isinstance(comps, list) or not comps:
        raise ScenarioError(key, f'must be a non-empty list of components, got {comps!r}')
    weights, means, covs = [], [], []
    for i, comp in enumerate(comps):
        ck = f'{key}[{i}]'
        w = _non_negative(_get(comp, 'weight', ck), f'{ck}.weight')
        mean = _vector(_get(comp, 'mean', ck), f'{ck}.mean', 2) * length
        cov_raw = _get(comp, 'cov', ck)
        if not isinstance(cov_raw, list) or len(cov_raw) != 2:
            raise ScenarioError(f'{ck}.cov', f'must be a 2×2 matrix, got {cov_raw!r}')
        cov = np.array([_vector(row, f'{ck}.cov[{r}]', 2) for r, row in enumerate(cov_raw)]) * length ** 2
        if not np.allclose(cov, cov.T, rtol=1e-9, atol=0.0):
            raise ScenarioError(f'{ck}.cov', f'must be symmetric, got {cov_raw!r}')
        if np.linalg.eigvalsh(cov).min() <= 0:
            raise ScenarioError(f'{ck}.cov', f'must be positive definite, got {cov_raw!r}')
        x_min, x_max, y_min, y_max = workspace
        if not (x_min <= mean[0] <= x_max and y_min <= mean[1] <= y_max):
            raise ScenarioError(f'{ck}.mean', f'must lie inside the workspace, got {comp["mean"]!r}')
        weights.append(w), means.append(mean), covs.append(cov)
    total = sum(weights)
    if abs(total - 1.0) > 1e-6:
        raise ScenarioError(key, f'weights must sum to 1, got {total:g}')
    return GMMSpec(np.array(weights), np.array(means), np.array(covs))


def _obstacle(value, key: str, length: float):
    kind = _choice(_get(value, 'type', key), f'{key}.type', ('polygon', 'circle'))
    if kind == 'circle':
        center = _vector(_get(value, 'center', key), f'{key}.center', 2) * length
        return CircleObstacle(center, _positive(_get(value, 'radius', key), f'{key}.radius') * length)
    pts_raw = _get(value, 'points', key)
    if not isinstance(pts_raw, list) or len(pts_raw) < 3:
        raise ScenarioError(f'{key}.points', f'a polygon needs at least 3 points, got {pts_raw!r}')
    pts = np.array([_vector(p, f'{key}.points[{i}]', 2) for i, p in enumerate(pts_raw)]) * length
    x, y = pts[:, 0], pts[:, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    if area <= 1e-12 * max(np.ptp(x), np.ptp(y), 1.0) ** 2:
        raise ScenarioError(f'{key}.points', 'polygon is degenerate (zero area)')
    return PolygonObstacle(pts)


def _current(value, key: str, length: float, time: float) -> CurrentComponent:
    kind = _choice(_get(value, 'type', key), f'{key}.type', ('uniform', 'jet', 'vortex'))
    speed_unit = length / time
    if kind == 'uniform':
        return CurrentComponent('uniform', velocity=_vector(_get(value, 'velocity', key),
                                                            f'{key}.velocity', 2) * speed_unit)
    center = _vector(_get(value, 'center', key), f'{key}.center', 2) * length
    width = _positive(_get(value, 'width', key), f'{key}.width') * length
    if kind == 'jet':
        return CurrentComponent('jet', velocity=_vector(_get(value, 'velocity', key), f'{key}.velocity', 2)
                                * speed_unit, center=center, width=width)
    return CurrentComponent('vortex', center=center, width=width,
                            speed=_number(_get(value, 'speed', key), f'{key}.speed') * speed_unit)


# ---------------------------------------------------------------- top level

def parse_scenario(data, source: str = '') -> Scenario:
    """Validate a scenario mapping (as loaded from YAML) and convert it to SI."""
    if not isinstance(data, dict):
        raise ScenarioError('(file)', f'must be a YAML mapping, got {type(data).__name__}')
    unknown = first_unknown_key(data)
    if unknown:
        raise ScenarioError(*unknown)
    name = _get(data, 'name', '')
    if not isinstance(name, str) or not name.strip():
        raise ScenarioError('name', f'must be a non-empty string, got {name!r}')
    u = data.get('units') or {}
    length_name = _choice(_get(u, 'length', 'units'), 'units.length', tuple(LENGTH_UNITS))
    time_name = _choice(_get(u, 'time', 'units'), 'units.time', tuple(TIME_UNITS))
    L, T = LENGTH_UNITS[length_name], TIME_UNITS[time_name]
    units = Units(length_name, time_name, L, T)

    ws = _get(data, 'workspace', '')
    x_min, x_max = (v * L for v in _interval(_get(ws, 'x', 'workspace'), 'workspace.x'))
    y_min, y_max = (v * L for v in _interval(_get(ws, 'y', 'workspace'), 'workspace.y'))
    workspace = (x_min, x_max, y_min, y_max)
    grid = _get(data, 'grid', '')
    nx = _positive_int(_get(grid, 'nx', 'grid'), 'grid.nx', MAX_CELLS_PER_AXIS)
    ny = _positive_int(_get(grid, 'ny', 'grid'), 'grid.ny', MAX_CELLS_PER_AXIS)
    if nx < 4 or ny < 4:
        raise ScenarioError('grid', f'needs at least 4 cells per axis, got nx={nx}, ny={ny}')

    tm = _get(data, 'time', '')
    horizon = _positive(_get(tm, 'horizon', 'time'), 'time.horizon') * T
    plan_dt = _positive(_get(tm, 'plan_dt', 'time'), 'time.plan_dt') * T
    control_dt = _positive(_get(tm, 'control_dt', 'time'), 'time.control_dt') * T
    tick = _positive(_get(tm, 'tick', 'time'), 'time.tick') * T
    frames = horizon / plan_dt
    if abs(frames - round(frames)) > 1e-6 * max(frames, 1.0) or round(frames) < 1:
        raise ScenarioError('time.plan_dt', f'must divide time.horizon into whole frames, got '
                                            f'{horizon / T:g}/{plan_dt / T:g}')
    if control_dt > tick:
        raise ScenarioError('time.control_dt', f'must not exceed time.tick ({tick / T:g}), got {control_dt / T:g}')
    if tick > horizon:
        raise ScenarioError('time.tick', f'must not exceed time.horizon, got {tick / T:g}')
    time = TimeSpec(horizon, plan_dt, control_dt, tick)

    obs_raw = data.get('obstacles') or []
    if not isinstance(obs_raw, list):
        raise ScenarioError('obstacles', f'must be a list, got {type(obs_raw).__name__}')
    obstacles = tuple(_obstacle(o, f'obstacles[{i}]', L) for i, o in enumerate(obs_raw))
    for i, (o, raw) in enumerate(zip(obstacles, obs_raw)):
        inside = _in_workspace(o.points if isinstance(o, PolygonObstacle) else o.center[None], workspace)
        if not inside.all():
            field_name = 'points' if isinstance(o, PolygonObstacle) else 'center'
            raise ScenarioError(f'obstacles[{i}].{field_name}', f'must lie inside the workspace, got {raw[field_name]!r}')

    ag = _get(data, 'agents', '')
    agents = AgentSpec(
        count=_positive_int(_get(ag, 'count', 'agents'), 'agents.count', MAX_AGENTS),
        model=_choice(_get(ag, 'model', 'agents'), 'agents.model', ('unicycle', 'single_integrator')),
        speed=_positive(_get(ag, 'speed', 'agents'), 'agents.speed') * L / T,
        max_turn_rate=_positive(_get(ag, 'max_turn_rate', 'agents'), 'agents.max_turn_rate'),
        noise_sigma=_non_negative(_get(ag, 'noise_sigma', 'agents'), 'agents.noise_sigma') * L / math.sqrt(T),
        comm_radius=_positive(_get(ag, 'comm_radius', 'agents'), 'agents.comm_radius') * L,
        kde_bandwidth=_positive(_get(ag, 'kde_bandwidth', 'agents'), 'agents.kde_bandwidth') * L,
        lookahead=_non_negative(_get(ag, 'lookahead', 'agents'), 'agents.lookahead') * T,
        max_kernel_age=_positive(_get(ag, 'max_kernel_age', 'agents', horizon / T), 'agents.max_kernel_age') * T,
        dynamics=_choice(_get(ag, 'dynamics', 'agents'), 'agents.dynamics', DYNAMICS),
    )

    initial = _gmm(_get(data, 'initial', ''), 'initial', L, workspace)
    goal = _gmm(data['goal'], 'goal', L, workspace) if data.get('goal') is not None else None
    for key, mixture in (('initial', initial), ('goal', goal)):
        _check_means_outside(mixture, key, obstacles)

    cur = data.get('currents') or {}
    comps = _get(cur, 'components', 'currents') if cur else []
    if not isinstance(comps, list):
        raise ScenarioError('currents.components', 'must be a list')
    currents = tuple(_current(c, f'currents.components[{i}]', L, T) for i, c in enumerate(comps))

    objective = _objective(_get(data, 'objective', ''), L, T, workspace, goal)
    ctl = data.get('control') or {}
    law = _choice(_get(ctl, 'law', 'control'), 'control.law', tuple(CONTROL_LAWS))
    law_default = CONTROL_LAWS[law]
    control = ControlSpec(
        law=law,
        w_a=_non_negative(_get(ctl, 'w_a', 'control'), 'control.w_a'),
        w_r=_non_negative(_get(ctl, 'w_r', 'control'), 'control.w_r'),
        eta=_optional_positive(ctl.get('eta'), 'control.eta'),
        rho0=None if ctl.get('rho0') is None else _positive(ctl['rho0'], 'control.rho0') * L,
        sgd_w_a=_non_negative(_get(ctl, 'sgd_w_a', 'control'), 'control.sgd_w_a'),
        sgd_w_b=_non_negative(_get(ctl, 'sgd_w_b', 'control'), 'control.sgd_w_b'),
        attraction=_choice(_get(ctl, 'attraction', 'control', law_default['attraction']), 'control.attraction',
                           ('pointwise', 'functional')),
        support_pull=_non_negative(_get(ctl, 'support_pull', 'control', law_default['support_pull']), 'control.support_pull'),
        feedforward=_boolean(_get(ctl, 'feedforward', 'control', law_default['feedforward']), 'control.feedforward'),
        feedback_gain=_non_negative(_get(ctl, 'feedback_gain', 'control', law_default['feedback_gain']), 'control.feedback_gain'),
    )
    pl = data.get('planner') or {}
    planner = PlannerSpec(
        method=_choice(_get(pl, 'method', 'planner'), 'planner.method', PLANNER_METHODS),
        components=_positive_int(_get(pl, 'components', 'planner'), 'planner.components', 64),
        basis=_positive_int(_get(pl, 'basis', 'planner'), 'planner.basis', 64),
        max_iter=_positive_int(_get(pl, 'max_iter', 'planner'), 'planner.max_iter'),
        tol=_positive(_get(pl, 'tol', 'planner'), 'planner.tol'),
        starts=_starts(pl.get('starts'), objective.type),
        start_iterations=None if pl.get('start_iterations') is None else
        _positive_int(pl['start_iterations'], 'planner.start_iterations'),
    )
    _check_objective(objective, planner)
    sm = data.get('sim') or {}
    sim = SimSpec(
        mode=_choice(_get(sm, 'mode', 'sim'), 'sim.mode', ('lockstep', 'free')),
        real_time_factor=_positive(_get(sm, 'real_time_factor', 'sim'), 'sim.real_time_factor'),
        stale_timeout=_positive(_get(sm, 'stale_timeout', 'sim'), 'sim.stale_timeout'),
    )
    bl = data.get('baselines') or {}
    baselines = BaselineSpec(
        grid_components=_positive_int(_get(bl, 'grid_components', 'baselines'), 'baselines.grid_components', 1024),
        random_components=_positive_int(_get(bl, 'random_components', 'baselines'), 'baselines.random_components',
                                        1024),
    )
    policy = _choice(_get(data, 'policy', ''), 'policy', POLICIES)
    seed = _get(data, 'seed', '')
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError('seed', f'must be a non-negative integer, got {seed!r}')
    return Scenario(name=name, units=units, workspace=workspace, nx=nx, ny=ny, time=time,
                    obstacles=obstacles, agents=agents, initial=initial, goal=goal, currents=currents,
                    objective=objective, control=control, planner=planner, sim=sim, policy=policy,
                    seed=seed, baselines=baselines, source=source)


def _objective(ob, L, T, workspace, goal) -> ObjectiveSpec:
    kind = _choice(_get(ob, 'type', 'objective'), 'objective.type', OBJECTIVES)
    w_raw = _get(ob, 'weights', 'objective', {})
    known = COST_TERM_NAMES
    if not isinstance(w_raw, dict):
        raise ScenarioError('objective.weights', 'must be a mapping')
    weights = {k: _non_negative(w_raw.get(k, WEIGHT_DEFAULTS[kind][k]), f'objective.weights.{k}') for k in known}
    if kind == 'navigation' and goal is None:
        raise ScenarioError('goal', 'is required when objective.type is navigation')
    coverage = None
    if kind == 'coverage':
        cv = _get(ob, 'coverage', 'objective')
        heading = _get(_get(cv, 'heading', 'objective.coverage'), 'intervals', 'objective.coverage.heading')
        if not isinstance(heading, list) or not heading:
            raise ScenarioError('objective.coverage.heading.intervals', 'must be a non-empty list of [low, high]')
        intervals = np.array([_interval(h, f'objective.coverage.heading.intervals[{i}]')
                              for i, h in enumerate(heading)])
        coverage = CoverageSpec(
            k=_positive_int(_get(cv, 'k', 'objective.coverage'), 'objective.coverage.k'),
            sensor_range=_positive(_get(cv, 'sensor_range', 'objective.coverage'),
                                   'objective.coverage.sensor_range') * L,
            target=_gmm(_get(cv, 'target', 'objective.coverage'), 'objective.coverage.target', L, workspace),
            heading_intervals=intervals,
            target_speed=_positive(_get(cv, 'target_speed', 'objective.coverage'),
                                   'objective.coverage.target_speed') * L / T,
            targets_mc=_positive_int(_get(cv, 'targets_mc', 'objective.coverage'),
                                     'objective.coverage.targets_mc', 1_000_000),
        )
    formation = ob.get('formation')
    edge = None
    if formation is not None:
        edge = _positive(_get(formation, 'edge', 'objective.formation'), 'objective.formation.edge') * L
    obst = ob.get('obstacle') or {}
    return ObjectiveSpec(
        type=kind, weights=weights, coverage=coverage, formation_edge=edge,
        obstacle_eta=_positive(_get(obst, 'eta', 'objective.obstacle'), 'objective.obstacle.eta'),
        obstacle_rho0=_positive(_get(obst, 'rho0', 'objective.obstacle'), 'objective.obstacle.rho0') * L,
    )


def _starts(value, objective_type: str):
    if value is None:
        return None
    if not isinstance(value, list) or not value:
        raise ScenarioError('planner.starts', f'must be a non-empty list of {", ".join(PLANNER_STARTS)}, got {value!r}')
    for i, name in enumerate(value):
        _choice(name, f'planner.starts[{i}]', PLANNER_STARTS)
        if name == 'target_path' and objective_type != 'coverage':
            raise ScenarioError(f'planner.starts[{i}]', 'target_path needs a coverage objective (it follows the targets)')
    return tuple(value)


def _in_workspace(points, workspace) -> np.ndarray:
    x_min, x_max, y_min, y_max = workspace
    p = np.atleast_2d(points)
    return (p[:, 0] >= x_min) & (p[:, 0] <= x_max) & (p[:, 1] >= y_min) & (p[:, 1] <= y_max)


def _check_means_outside(mixture: GMMSpec | None, key: str, obstacles) -> None:
    """A mixture component centred inside an obstacle puts its mass where no robot can be."""
    if mixture is None:
        return
    for j, o in enumerate(obstacles):
        if isinstance(o, PolygonObstacle):
            inside = inside_polygon(mixture.means, o.points)
        else:
            inside = np.linalg.norm(mixture.means - o.center, axis=1) <= o.radius
        if inside.any():
            raise ScenarioError(f'{key}.gmm[{int(np.argmax(inside))}].mean', f'lies inside obstacles[{j}]')


def _check_objective(objective: ObjectiveSpec, planner: PlannerSpec) -> None:
    """A formation weight needs its edge (7.6); every weighted term, a method and objective that
    support it (the cost-term registry, :func:`check_cost_terms`)."""
    if objective.weights['formation'] > 0 and objective.formation_edge is None:
        raise ScenarioError('objective.formation', 'is required when objective.weights.formation > 0')
    check_cost_terms(objective, planner.method)


def check_cost_terms(objective: ObjectiveSpec, method: str) -> None:
    """ScenarioError unless every term with a weight > 0 supports ``objective.type`` and ``method``
    (:data:`doc_msgs_py.cost_terms.COST_TERMS`); the planner calls it with the method it solves with."""
    problem = unsupported_term(objective.weights, objective.type, method)
    if problem is not None:
        raise ScenarioError(*problem)


def load_scenario(path) -> Scenario:
    """Read and validate a scenario file; raises ScenarioError naming the offending key."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ScenarioError('(file)', f'cannot read {path}: {exc.strerror}') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark else ''
        raise ScenarioError('(file)', f'not valid YAML{where}: {getattr(exc, "problem", exc)}') from None
    return parse_scenario(data, source=str(path))
