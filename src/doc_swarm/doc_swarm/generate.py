"""Random scenarios drawn from a documented distribution (pure; `doc-swarm generate`).

:func:`generate_scenario` (kind, seed) returns a scenario mapping — the YAML a user would write, km
and h, no ``control:`` block (the schema's defaults must work) — that
:func:`doc_msgs_py.scenario.parse_scenario` accepts. The same seed gives the same mapping.

The distribution (U = uniform; every draw from ``numpy.random.default_rng([seed, kind])``):

* workspace [0, Lx] × [0, Ly], Lx, Ly ~ U[8, 20] km (navigation) or U[8, 14] km (coverage), 0.5 km
  steps; grid nx = ny ~ U{24..32} (navigation) or 24 (coverage), cells ≤ 0.83 km. Coverage is kept
  smaller because planning P_s (8.14) costs FFTs on r/4 sub-cells per track heading node;
* agents: N ~ U{20..60}; model unicycle or single integrator (½ each), speed ~ U[0.5, 0.7] km/h,
  ω_max 0.52 rad/s; noise σ ~ U[0.05, 0.12] km/√h for half the single integrators (the unicycle
  (7.1) has none); comm_radius ~ U[3, 4] km; kde_bandwidth = 1.1 cells clipped to [0.45, 0.9] km;
  lookahead = one tick;
* currents (30 %): one uniform, jet or vortex component with peak speed ~ U[0.15, 0.3]·speed;
* navigation: start and goal GMMs with 2–3 components each (multimodal), σ per axis ~ U[0.5, 1.1]
  km, random orientation, Dirichlet(3) weights floored at 0.15; start modes 1.2–2.5 km around a start centre, goal
  modes 4–12 km from it; modes of one GMM ≥ 2.5 σ_max apart, ≥ max(1.5 σ_max, 0.8) km from the walls;
  weights kl 20, obstacle 0.1, energy 1 (seed 7.2.1), η 1, ρ0 1 km; indirect planner, 80 iterations;
* coverage: target-origin GMM with 1–2 components (σ ~ U[0.7, 1.2] km) around a target centre,
  headings uniform on one interval of half-width U[0.15, 0.35] rad about the direction to W's centre
  (± 0.3 rad), target speed U[0.15, 0.25] km/h, k ∈ {1, 2, 3} (p 0.2/0.5/0.3), r ~ U[0.5, 0.65] km,
  1000 Monte Carlo tracks; ℘0 with 1–3 components 3–6 km from the target centre; weights coverage 1,
  obstacle 0.02, energy 0.1 (seed 8.3); indirect planner, 40 iterations;
* obstacles: 1–4, each a circle (r ~ U[0.5, 1.8] km) or a convex polygon (3–6 vertices, radius
  U[0.6, 2.0] km), inside W; 60 % centred near the line between the start and a goal (or target)
  mode, the rest anywhere. None covers the start or goal mass: every mean of either GMM lies more
  than 2 σ_max outside every obstacle and < 0.5 % of 4000 samples of either GMM fall inside one;
  rejected obstacles are redrawn;
* horizon: D = the largest geodesic distance (:mod:`doc_planner.geodesic`, through free cells)
  from a start-mass cell (℘0 ≥ 5 % of its peak) to a goal mode's mass (each component ≥ 5 % of its
  peak; the worst mode, since KL needs every mode filled) or, for coverage, to the target origins'
  region; horizon = MARGIN·D/(speed − peak current) + SLACK_H, at least MIN_HORIZON_H, rounded up
  to whole plan frames (plan_dt 1 h, 2 h when that gives > 30 frames); obstacle sets that leave
  some of that mass unreachable are redrawn;
* time: tick = plan_dt / k, k the largest of 1, 2, 4, 5, 10 with ≤ 150 ticks per run;
  control_dt = tick / ⌈tick / 0.02 h⌉ (≤ 72 s; ω_max·control_dt ≫ π either way, so the unicycle's
  heading still settles within a step, as at the shipped 3 s).
"""
from __future__ import annotations

import math

import numpy as np
import yaml

KINDS = ('navigation', 'coverage')
MARGIN = 1.5            # horizon = MARGIN × travel time of the geodesic distance + SLACK_H
SLACK_H = 2.0
MIN_HORIZON_H = 8.0
MASS_LEVEL = 0.05       # a cell carries "mass" where the density is ≥ this fraction of its peak
MAX_TICKS = 150
MAX_CONTROL_DT_H = 0.02
MAX_FRAMES_AT_1H = 30
INSIDE_FRACTION = 0.005  # largest share of a GMM's samples allowed inside obstacles
MASS_SAMPLES = 4000


def _r(x, digits: int = 3) -> float:
    return float(round(float(x), digits))


def _cov(rng, lo: float, hi: float) -> list:
    sig = rng.uniform(lo, hi, 2)
    phi = rng.uniform(0.0, np.pi)
    rot = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
    c = rot @ np.diag(sig ** 2) @ rot.T
    off = _r(c[0, 1], 4)
    return [[_r(c[0, 0], 4), off], [off, _r(c[1, 1], 4)]]


def _sigma_max(cov) -> float:
    return float(np.sqrt(np.linalg.eigvalsh(np.array(cov, float)).max()))


def _weights(rng, z: int) -> list:
    w = [max(float(v), 0.15) for v in rng.dirichlet(np.full(z, 3.0))]
    total = sum(w)
    w = [_r(v / total, 3) for v in w]
    w[-1] = _r(1.0 - sum(w[:-1]), 6)
    return w


def _modes(rng, z, centre_fn, bounds, sig_lo, sig_hi, tries: int = 500):
    """z GMM components, means from ``centre_fn()`` kept off the walls and apart; None on failure."""
    x1, y1 = bounds
    comps = []
    for _ in range(tries):
        if len(comps) == z:
            break
        cov = _cov(rng, sig_lo, sig_hi)
        s = _sigma_max(cov)
        mean = np.asarray(centre_fn(), float)
        wall = max(1.5 * s, 0.8)
        if not (wall <= mean[0] <= x1 - wall and wall <= mean[1] <= y1 - wall):
            continue
        if any(np.linalg.norm(mean - np.array(c['mean'])) < 2.5 * max(s, _sigma_max(c['cov'])) for c in comps):
            continue
        comps.append({'mean': [_r(mean[0]), _r(mean[1])], 'cov': cov})
    if len(comps) < z:
        return None
    return [{'weight': w, **c} for w, c in zip(_weights(rng, z), comps)]


def _around(rng, centre, lo, hi):
    def draw():
        a = rng.uniform(0, 2 * np.pi)
        return np.asarray(centre) + rng.uniform(lo, hi) * np.array([np.cos(a), np.sin(a)])
    return draw


def _obstacle(rng, centre, bounds) -> dict | None:
    x1, y1 = bounds
    if rng.random() < 0.5:
        r = rng.uniform(0.5, 1.8)
        if not (r < centre[0] < x1 - r and r < centre[1] < y1 - r):
            return None
        return {'type': 'circle', 'center': [_r(centre[0]), _r(centre[1])], 'radius': _r(r)}
    k = int(rng.integers(3, 7))
    angles = np.sort(rng.uniform(0, 2 * np.pi, k))
    if np.max(np.diff(np.concatenate([angles, [angles[0] + 2 * np.pi]]))) >= np.pi:
        return None                     # the centre would lie outside the polygon
    radius = rng.uniform(0.6, 2.0) * rng.uniform(0.7, 1.0, k)
    pts = np.asarray(centre) + radius[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
    if pts.min() <= 0 or (pts[:, 0] >= x1).any() or (pts[:, 1] >= y1).any():
        return None
    return {'type': 'polygon', 'points': [[_r(p[0]), _r(p[1])] for p in pts]}


def _clear_of(obstacle: dict, gmms: list, rng) -> bool:
    """No mean within 2 σ_max of the obstacle (signed distance) and < INSIDE_FRACTION of samples inside."""
    from doc_msgs_py.scenario import CircleObstacle, PolygonObstacle
    from doc_planner.gmm import GMM, sample_gmm
    from doc_planner.obstacles import inside_obstacles, obstacle_distance
    obs = (CircleObstacle(np.array(obstacle['center'], float), obstacle['radius']) if obstacle['type'] == 'circle'
           else PolygonObstacle(np.array(obstacle['points'], float)),)
    for comps in gmms:
        means = np.array([c['mean'] for c in comps], float)
        covs = np.array([c['cov'] for c in comps], float)
        rho, _ = obstacle_distance(means, obs)
        if (rho <= 2.0 * np.array([_sigma_max(c) for c in covs])).any():
            return False
        pts = sample_gmm(GMM(np.array([c['weight'] for c in comps], float), means, covs), MASS_SAMPLES, rng)
        if inside_obstacles(pts, obs).mean() >= INSIDE_FRACTION:
            return False
    return True


def _obstacles(rng, bounds, start, goal_modes, gmms) -> list:
    out = []
    count = int(rng.integers(1, 5))
    for _ in range(400):
        if len(out) == count:
            break
        if rng.random() < 0.6:
            a = np.array(start)
            b = np.array(goal_modes[int(rng.integers(len(goal_modes)))]['mean'])
            c = a + rng.uniform(0.3, 0.7) * (b - a) + rng.normal(0.0, 1.0, 2)
        else:
            c = rng.uniform([0, 0], bounds)
        ob = _obstacle(rng, c, bounds)
        if ob is not None and _clear_of(ob, gmms, rng):
            out.append(ob)
    return out


def _draw_currents(rng, bounds, speed) -> dict | None:
    if rng.random() >= 0.3:
        return None
    kind = rng.choice(['uniform', 'jet', 'vortex'])
    peak = rng.uniform(0.15, 0.3) * speed
    a = rng.uniform(0, 2 * np.pi)
    vel = [_r(peak * np.cos(a)), _r(peak * np.sin(a))]
    centre = [_r(v) for v in rng.uniform([0, 0], bounds)]
    if kind == 'uniform':
        comp = {'type': 'uniform', 'velocity': vel}
    elif kind == 'jet':
        comp = {'type': 'jet', 'center': centre, 'velocity': vel, 'width': _r(rng.uniform(1.0, 2.5))}
    else:
        comp = {'type': 'vortex', 'center': centre, 'width': _r(rng.uniform(2.0, 4.0)),
                'speed': _r(peak * rng.choice([-1.0, 1.0]))}
    return {'components': [comp]}


def reach_distance(mapping: dict) -> float:
    """D of the module docstring (scenario length units): worst start-mass cell to the worst goal
    mode's mass (navigation) or to the target origins' region (coverage), through free cells;
    inf if some of it is unreachable."""
    from doc_msgs_py.scenario import parse_scenario
    from doc_planner.geodesic import geodesic_distance
    from doc_planner.gmm import gmm_density
    from doc_msgs_py.units import scaled_gmm
    from doc_planner.planning import scale_scenario
    s = parse_scenario(mapping)
    sc = scale_scenario(s)
    grid = sc.grid
    free = ~grid.obstacle_mask()
    start = free & (sc.initial_density >= MASS_LEVEL * sc.initial_density.max())
    if s.goal is not None:
        spec = scaled_gmm(s.goal, s.units.length)
        targets = [gmm_density(grid.centres(), [1.0], spec.means[i:i + 1], spec.covs[i:i + 1]).reshape(grid.shape)
                   for i in range(spec.weights.size)]
    else:
        spec = scaled_gmm(s.objective.coverage.target, s.units.length)
        targets = [gmm_density(grid.centres(), spec.weights, spec.means, spec.covs).reshape(grid.shape)]
    worst = 0.0
    for g in targets:
        region = free & (g >= MASS_LEVEL * g.max())
        if not region.any() or not start.any():
            return math.inf
        worst = max(worst, float(geodesic_distance(free, grid.dx, grid.dy, region)[start].max()))
    return worst


def _peak_current(mapping: dict) -> float:
    if 'currents' not in mapping:
        return 0.0
    from doc_msgs_py.scenario import parse_scenario
    from doc_planner.currents import current_velocity
    from doc_planner.planning import scale_scenario
    s = parse_scenario(mapping)
    grid = scale_scenario(s).grid
    L, T = s.units.length, s.units.time
    flow = current_velocity(grid.centres() * L, s.currents) * T / L
    return float(np.linalg.norm(flow, axis=1).max())


def _time_block(horizon_raw: float) -> dict:
    plan_dt = 1.0 if horizon_raw <= MAX_FRAMES_AT_1H else 2.0
    horizon = plan_dt * math.ceil(max(horizon_raw, MIN_HORIZON_H) / plan_dt - 1e-9)
    frames = int(round(horizon / plan_dt))
    k = max(v for v in (1, 2, 4, 5, 10) if v * frames <= MAX_TICKS or v == 1)
    tick = plan_dt / k
    control_dt = tick / math.ceil(tick / MAX_CONTROL_DT_H - 1e-9)
    return {'horizon': _r(horizon, 6), 'plan_dt': _r(plan_dt, 6), 'control_dt': _r(control_dt, 9),
            'tick': _r(tick, 9)}


def _base(rng, kind: str, seed: int) -> dict:
    top = 20.0 if kind == 'navigation' else 14.0
    lx, ly = (float(v) for v in np.round(rng.uniform(8.0, top, 2) * 2) / 2)
    n = int(rng.integers(24, 33)) if kind == 'navigation' else 24
    cell = max(lx, ly) / n
    model = 'unicycle' if rng.random() < 0.5 else 'single_integrator'
    speed = _r(rng.uniform(0.5, 0.7), 2)
    noise = _r(rng.uniform(0.05, 0.12)) if model == 'single_integrator' and rng.random() < 0.5 else 0.0
    return {
        'name': f'generated_{kind}_{seed}',
        'units': {'length': 'km', 'time': 'h'},
        'workspace': {'x': [0.0, lx], 'y': [0.0, ly]},
        'grid': {'nx': n, 'ny': n},
        'agents': {'count': int(rng.integers(20, 61)), 'model': model, 'speed': speed, 'max_turn_rate': 0.52,
                   'noise_sigma': noise, 'comm_radius': _r(rng.uniform(3.0, 4.0), 2),
                   'kde_bandwidth': _r(float(np.clip(1.1 * cell, 0.45, 0.9)), 2)},
    }


def generate_scenario(kind: str, seed: int, max_tries: int = 50) -> dict:
    """A valid scenario mapping of ``kind`` ('navigation' | 'coverage') for ``seed`` (module docstring)."""
    if kind not in KINDS:
        raise ValueError(f'kind must be one of {KINDS}, got {kind!r}')
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f'seed must be a non-negative integer, got {seed!r}')
    rng = np.random.default_rng([int(seed), KINDS.index(kind)])
    for _ in range(max_tries):
        m = _base(rng, kind, int(seed))
        bounds = (m['workspace']['x'][1], m['workspace']['y'][1])
        m['time'] = _time_block(MIN_HORIZON_H)            # placeholder until the horizon is known
        if kind == 'navigation':
            centre = rng.uniform([2.0, 2.0], np.array(bounds) - 2.0)
            start = _modes(rng, int(rng.integers(2, 4)), _around(rng, centre, 1.2, 2.5), bounds, 0.5, 1.1)
            goal = _modes(rng, int(rng.integers(2, 4)), _around(rng, centre, 4.0, 12.0), bounds, 0.5, 1.1)
            if start is None or goal is None:
                continue
            m['initial'], m['goal'] = {'gmm': start}, {'gmm': goal}
            pairs, objective = goal, {
                'type': 'navigation', 'weights': {'kl': 20.0, 'obstacle': 0.1, 'energy': 1.0},
                'obstacle': {'eta': 1.0, 'rho0': 1.0}}
            planner = {'method': 'indirect', 'basis': 6, 'max_iter': 80}
        else:
            origin = rng.uniform([2.0, 2.0], np.array(bounds) - 2.0)
            targets = _modes(rng, int(rng.integers(1, 3)), _around(rng, origin, 0.0, 1.5), bounds, 0.7, 1.2)
            start = _modes(rng, int(rng.integers(1, 4)), _around(rng, origin, 3.0, 6.0), bounds, 0.5, 1.1)
            if start is None or targets is None:
                continue
            to_centre = np.array(bounds) / 2 - origin
            heading = math.atan2(to_centre[1], to_centre[0]) + rng.normal(0.0, 0.3)
            half = rng.uniform(0.15, 0.35)
            m['initial'] = {'gmm': start}
            pairs, objective = targets, {
                'type': 'coverage', 'weights': {'coverage': 1.0, 'obstacle': 0.02, 'energy': 0.1},
                'obstacle': {'eta': 1.0, 'rho0': 1.0},
                'coverage': {'k': int(rng.choice([1, 2, 3], p=[0.2, 0.5, 0.3])),
                             'sensor_range': _r(rng.uniform(0.5, 0.65), 2),
                             'target': {'gmm': targets},
                             'heading': {'intervals': [[_r(heading - half), _r(heading + half)]]},
                             'target_speed': _r(rng.uniform(0.15, 0.25), 2), 'targets_mc': 1000}}
            centre = np.mean([c['mean'] for c in start], axis=0)
            planner = {'method': 'indirect', 'basis': 6, 'max_iter': 40}
        obstacles = _obstacles(rng, bounds, centre, pairs, [start, pairs])
        if not obstacles:
            continue
        m['obstacles'] = obstacles
        currents = _draw_currents(rng, bounds, m['agents']['speed'])
        if currents is not None:
            m['currents'] = currents
        m['objective'] = objective
        m['planner'] = planner
        m['sim'] = {'mode': 'lockstep', 'stale_timeout': 60.0}
        m['seed'] = int(seed)
        distance = reach_distance(m)
        drift = _peak_current(m)
        if not math.isfinite(distance) or drift >= 0.5 * m['agents']['speed']:
            continue
        m['time'] = _time_block(MARGIN * distance / (m['agents']['speed'] - drift) + SLACK_H)
        m['agents']['lookahead'] = m['time']['tick']
        return _ordered(m)
    raise RuntimeError(f'no valid {kind} scenario for seed {seed} in {max_tries} draws')


ORDER = ('name', 'units', 'workspace', 'grid', 'time', 'obstacles', 'agents', 'initial', 'goal', 'currents',
         'objective', 'planner', 'sim', 'seed')


def _ordered(m: dict) -> dict:
    return {k: m[k] for k in ORDER if k in m}


def scenario_yaml(mapping: dict, kind: str, seed: int) -> str:
    """The mapping as a YAML file with a header saying where it came from."""
    header = (f'# Generated by `doc-swarm generate --kind {kind} --seed {seed}` (doc_swarm.generate):\n'
              '# a draw from the distribution in that module\'s docstring; no control block (schema defaults).\n'
              f'# horizon = {MARGIN} x geodesic reach distance / (speed - peak current) + {SLACK_H} h, whole plan frames.\n')
    return header + yaml.safe_dump(mapping, sort_keys=False, default_flow_style=None, width=120)
