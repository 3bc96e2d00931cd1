"""Every key of scenario file v1 — type, unit, default and meaning — defined once.

:mod:`doc_msgs_py.scenario` takes its defaults from :data:`SCHEMA` and rejects any key not listed
here (:func:`check_known_keys`, with the nearest valid key as a hint); the README's "Writing your own
scenario" table is :func:`schema_table_markdown` (a test keeps the two identical). A path ``a.b[].c``
is key ``c`` of every element of the list ``a.b``.
"""
from __future__ import annotations

import difflib
from dataclasses import dataclass

from .cost_terms import COST_TERMS, OBJECTIVES, schema_meaning, weight_defaults

REQUIRED = object()     # no default: the key must be given


@dataclass(frozen=True)
class Derived:
    """A default computed from other keys at load; ``text`` says how."""
    text: str


@dataclass(frozen=True)
class Key:
    path: str
    type: str
    unit: str
    default: object
    meaning: str


# Control defaults per `control.law`: 'doc' is the law that makes the swarm follow its plan (measured
# in the README, "Control defaults"); 'paper' is (5.1)/(7.5) as printed.
CONTROL_LAWS = {
    'doc': {'attraction': 'functional', 'support_pull': 1.0, 'feedforward': True, 'feedback_gain': 0.25},
    'paper': {'attraction': 'pointwise', 'support_pull': 0.0, 'feedforward': False, 'feedback_gain': 0.25},
}

# Who moves the robots (README "External dynamics"): the agent itself, or odometry/cmd_vel.
DYNAMICS = ('embedded', 'external')

# Multi-start candidates of the planner (README, the choices table): the method's own start, the swarm
# heading straight for the static optimum (8.3) or goal, and ℘0 following the targets' mean path.
PLANNER_STARTS = ('zero', 'static_goal', 'target_path')

# Cost weights per objective type, for any weight a file leaves out (a weight given as 0 stays 0): the
# cost-term registry's defaults (:mod:`doc_msgs_py.cost_terms`).
WEIGHT_DEFAULTS = {kind: weight_defaults(kind) for kind in OBJECTIVES}


def _weight_default(name: str) -> Derived:
    nav, cov = WEIGHT_DEFAULTS['navigation'][name], WEIGHT_DEFAULTS['coverage'][name]
    return Derived(f'{nav:g} (navigation), {cov:g} (coverage)')


def _law_default(name: str) -> Derived:
    doc, paper = CONTROL_LAWS['doc'][name], CONTROL_LAWS['paper'][name]
    fmt = lambda v: str(v).lower() if isinstance(v, bool) else f'{v:g}' if isinstance(v, float) else v  # noqa: E731
    return Derived(f'{fmt(doc)} (law doc), {fmt(paper)} (law paper)')


_GMM = ('weight', 'number', '1', REQUIRED, 'component weight; the weights sum to 1'), \
       ('mean', '[x, y]', 'length', REQUIRED, 'component mean, inside the workspace'), \
       ('cov', '2×2 matrix', 'length²', REQUIRED, 'component covariance, symmetric positive definite')


def _gmm_keys(prefix: str, what: str) -> list:
    return [Key(f'{prefix}.gmm', 'list', '', REQUIRED, f'{what}: Gaussian mixture components')] + \
        [Key(f'{prefix}.gmm[].{n}', t, u, d, m) for n, t, u, d, m in _GMM]


SCHEMA: tuple = tuple([
    Key('name', 'string', '', REQUIRED, 'scenario name (reports, plots)'),
    Key('units', 'mapping', '', Derived('m and s'), 'units of the file\'s numbers'),
    Key('units.length', 'm | km', '', 'm', 'length unit of every length in the file'),
    Key('units.time', 's | min | h', '', 's', 'time unit of every time in the file'),
    Key('workspace', 'mapping', '', REQUIRED, 'workspace W'),
    Key('workspace.x', '[low, high]', 'length', REQUIRED, 'workspace W along x'),
    Key('workspace.y', '[low, high]', 'length', REQUIRED, 'workspace W along y'),
    Key('grid', 'mapping', '', REQUIRED, 'planning grid'),
    Key('grid.nx', 'integer 4–1024', '', REQUIRED, 'planning grid cells along x'),
    Key('grid.ny', 'integer 4–1024', '', REQUIRED, 'planning grid cells along y'),
    Key('time', 'mapping', '', REQUIRED, 'times'),
    Key('time.horizon', 'number > 0', 'time', REQUIRED, 'final time T_f'),
    Key('time.plan_dt', 'number > 0', 'time', REQUIRED, 'plan frame spacing; divides the horizon'),
    Key('time.control_dt', 'number > 0', 'time', REQUIRED, 'integration step of the agents (seed: 3 s)'),
    Key('time.tick', 'number > 0', 'time', REQUIRED, 'sim_clock tick: one gossip round and one state report'),
    Key('obstacles', 'list', '', [], 'obstacles (polygons, circles)'),
    Key('obstacles[].type', 'polygon | circle', '', REQUIRED, 'obstacle shape'),
    Key('obstacles[].points', 'list of [x, y]', 'length', REQUIRED, 'polygon vertices (≥ 3, non-zero area)'),
    Key('obstacles[].center', '[x, y]', 'length', REQUIRED, 'circle centre'),
    Key('obstacles[].radius', 'number > 0', 'length', REQUIRED, 'circle radius'),
    Key('agents', 'mapping', '', REQUIRED, 'the robots'),
    Key('agents.count', 'integer ≥ 1', '', REQUIRED, 'number of robots N'),
    Key('agents.model', 'unicycle | single_integrator', '', 'unicycle', 'dynamics (7.1) or (7.8)'),
    Key('agents.speed', 'number > 0', 'length/time', REQUIRED,
        'unicycle constant speed v_c; single integrator top speed'),
    Key('agents.max_turn_rate', 'number > 0', 'rad/s', 0.52, 'ω_max of (7.5) (always rad/s)'),
    Key('agents.noise_sigma', 'number ≥ 0', 'length/√time', 0.0, 'σ of the noise in (7.8)'),
    Key('agents.comm_radius', 'number > 0', 'length', REQUIRED, 'radio range: gossip only within it'),
    Key('agents.kde_bandwidth', 'number > 0', 'length', REQUIRED, '√c of the kernel H = c·I (5.10)'),
    Key('agents.lookahead', 'number ≥ 0', 'time', 0.0, 'δt of the prediction (5.1)'),
    Key('agents.max_kernel_age', 'number > 0', 'time', Derived('time.horizon'),
        'kernels older than this are dropped (capped at 40 ticks)'),
    Key('agents.dynamics', ' | '.join(DYNAMICS), '', 'embedded',
        'embedded: each agent integrates its own model; external: it reads /robot_<i>/odom and publishes '
        '/robot_<i>/cmd_vel (the swarm_sim node, a simulator or real robots move it)'),
    Key('initial', 'mapping', '', REQUIRED, 'initial density ℘0'),
    *_gmm_keys('initial', 'initial density ℘0'),
    Key('goal', 'mapping', '', Derived('none; required for navigation'), 'goal density g'),
    *_gmm_keys('goal', 'goal density g'),
    Key('currents', 'mapping', '', Derived('none'), 'flow field ν(q) added to every robot\'s velocity'),
    Key('currents.components', 'list', '', [], 'additive terms of ν(q)'),
    Key('currents.components[].type', 'uniform | jet | vortex', '', REQUIRED, 'term shape'),
    Key('currents.components[].velocity', '[vx, vy]', 'length/time', REQUIRED,
        'uniform: the velocity; jet: peak velocity along its axis'),
    Key('currents.components[].center', '[x, y]', 'length', REQUIRED, 'jet: a point on its axis; vortex: centre'),
    Key('currents.components[].width', 'number > 0', 'length', REQUIRED, 'jet half-width; vortex core radius'),
    Key('currents.components[].speed', 'number', 'length/time', REQUIRED, 'vortex peak swirl speed'),
    Key('objective', 'mapping', '', REQUIRED, 'the cost the planner minimises'),
    Key('objective.type', 'navigation | coverage', '', REQUIRED, 'cost (7.3) or (8.15)'),
    Key('objective.weights', 'mapping', '', Derived('per weight'), 'cost weights (dimensionless)'),
    *[Key(f'objective.weights.{t.name}', 'number ≥ 0', '1', _weight_default(t.name), schema_meaning(t))
      for t in COST_TERMS],
    Key('objective.obstacle.eta', 'number > 0', '1', 1.0, 'η of the planner\'s U_rep (5.3)'),
    Key('objective.obstacle.rho0', 'number > 0', 'length', 1.0, 'ρ0 of the planner\'s U_rep (5.3)'),
    Key('objective.formation.edge', 'number > 0', 'length', REQUIRED, 'equilateral triangle edge of (7.6)'),
    Key('objective.coverage', 'mapping', '', Derived('required for coverage'), 'track coverage (8.9)–(8.14)'),
    Key('objective.coverage.k', 'integer ≥ 1', '', REQUIRED, 'sensors needed to detect a track'),
    Key('objective.coverage.sensor_range', 'number > 0', 'length', REQUIRED, 'sensor range r'),
    Key('objective.coverage.target', 'mapping', '', REQUIRED, 'target origins'),
    *_gmm_keys('objective.coverage.target', 'target origins'),
    Key('objective.coverage.heading', 'mapping', '', REQUIRED, 'target headings'),
    Key('objective.coverage.heading.intervals', 'list of [low, high]', 'rad', REQUIRED,
        'target headings, uniform over the union'),
    Key('objective.coverage.target_speed', 'number > 0', 'length/time', REQUIRED, 'target speed'),
    Key('objective.coverage.targets_mc', 'integer ≥ 1', '', 1000, 'Monte Carlo tracks for the detection count'),
    Key('control.law', 'doc | paper', '', 'doc', 'defaults of the four keys below: doc = the law that follows '
        'the plan; paper = (5.1) as printed'),
    Key('control.attraction', 'pointwise | functional', '', _law_default('attraction'),
        'pointwise = ∇ of (5.1); functional = gradient of ∫½(℘̂ − ℘*)² in the agent\'s own position'),
    Key('control.support_pull', 'number ≥ 0', '1', _law_default('support_pull'),
        'pull toward ℘*\'s support for agents where ℘* has underflowed (0 = off)'),
    Key('control.feedforward', 'true | false', '', _law_default('feedforward'),
        'steer along the planner\'s control u*(x, t) plus feedback'),
    Key('control.feedback_gain', 'number ≥ 0', '1', _law_default('feedback_gain'),
        'with feedforward: share of the speed along −∇U'),
    Key('control.w_a', 'number ≥ 0', '1', 1.0, 'attraction weight of (5.5)'),
    Key('control.w_r', 'number ≥ 0', '1', 1.0, 'repulsion weight of (5.5)'),
    Key('control.eta', 'number > 0', '1', Derived('scaled to the plan'), 'η of the agents\' U_rep (5.3)'),
    Key('control.rho0', 'number > 0', 'length', Derived('2 × agents.kde_bandwidth'),
        'ρ0 of the agents\' U_rep (5.3)'),
    Key('control.sgd_w_a', 'number ≥ 0', '1', 1.0, 'sgd baseline: weight of ‖s − q‖ (seed 8.3)'),
    Key('control.sgd_w_b', 'number ≥ 0', '1', 2.5, 'sgd baseline: weight of U_rep (seed 8.3)'),
    Key('planner.method', 'indirect | direct', '', 'indirect', 'DOC method: (6.9)–(6.12) or (6.1)–(6.8)'),
    Key('planner.components', 'integer 1–64', '', 6, 'z: GMM components per frame (direct)'),
    Key('planner.basis', 'integer 1–64', '', 6, 'control hat functions per axis (indirect)'),
    Key('planner.max_iter', 'integer ≥ 1', '', 200, 'optimiser iteration cap'),
    Key('planner.tol', 'number > 0', '1', 1e-6, 'optimiser tolerance'),
    Key('planner.starts', 'list of ' + ' | '.join(PLANNER_STARTS), '', Derived('all (coverage), [zero] (navigation)'),
        'starts the planner races; the lowest J continues (target_path: coverage only)'),
    Key('planner.start_iterations', 'integer ≥ 1', '', Derived('max(10, max_iter / 5)'),
        'iterations each start runs before the best continues'),
    Key('sim.mode', 'lockstep | free', '', 'lockstep', 'lockstep: a tick waits for every live agent'),
    Key('sim.real_time_factor', 'number > 0', '1', 1.0, 'free mode: sim seconds per wall second'),
    Key('sim.stale_timeout', 'number > 0', 'wall s', 10.0, 'a silent agent is marked stale after this'),
    Key('baselines.grid_components', 'integer ≥ 1', '', 16,
        'grid deployment: lattice components kept (those overlapping obstacles removed; seed 8.3)'),
    Key('baselines.random_components', 'integer ≥ 1', '', 16, 'random deployment: components (seed 8.3)'),
    Key('policy', 'see "Policies"', '', 'doc', 'policy every agent runs'),
    Key('seed', 'integer ≥ 0', '', 0, 'seed of every random draw (initial poses, goals, noise)'),
])

_BY_PATH = {k.path: k for k in SCHEMA}


def default(path: str):
    """The schema's default for ``path`` (REQUIRED or a :class:`Derived` for those without one)."""
    return _BY_PATH[path].default


def _children() -> dict:
    """Normalised mapping path → names of its keys ('' is the file's top level)."""
    out: dict = {}
    for path in _BY_PATH:
        parts = path.split('.')
        for i in range(len(parts)):
            parent = '.'.join(parts[:i])
            out.setdefault(parent, set()).add(parts[i].removesuffix('[]'))
    return out


_CHILDREN = _children()
_LIST_ITEMS = {p.rsplit('.', 1)[0] for p in _BY_PATH if '[].' in p}
_LEAVES = {p for p in _BY_PATH if not any(q.startswith(p + '.') or q.startswith(p + '[]') for q in _BY_PATH)}


def unknown_key_message(parent: str, key: str, shown_parent: str = '') -> str:
    """'unknown key' with the nearest valid sibling, or the section a misplaced key belongs in.

    ``parent`` is the normalised schema path of the mapping, ``shown_parent`` as written."""
    siblings = sorted(_CHILDREN.get(parent, ()))
    near = difflib.get_close_matches(str(key), siblings, n=1, cutoff=0.6) or \
        [k for k in siblings if k.startswith(str(key)) or str(key).startswith(k)][:1]
    if near:
        return f'unknown key (did you mean {".".join(filter(None, (shown_parent, near[0])))}?)'
    elsewhere = sorted(p for p in _BY_PATH if p.rsplit('.', 1)[-1] == key and '[]' not in p)
    if elsewhere:
        return f'unknown key here (it belongs in {elsewhere[0]})'
    return f'unknown key (valid: {", ".join(siblings)})'


def first_unknown_key(data, parent: str = '', shown: str = ''):
    """(dotted key as written, message) of the first key the schema lacks, or None.

    ``parent`` is the normalised schema path of ``data``, ``shown`` the path as written (with indices).
    """
    if isinstance(data, dict):
        for key, value in data.items():
            shown_key = f'{shown}.{key}' if shown else str(key)
            if key not in _CHILDREN.get(parent, ()):
                return shown_key, unknown_key_message(parent, key, shown)
            path = f'{parent}.{key}' if parent else key
            found = None if path in _LEAVES else first_unknown_key(value, path, shown_key)
            if found:
                return found
    elif isinstance(data, list) and f'{parent}[]' in _LIST_ITEMS:
        for i, item in enumerate(data):
            found = first_unknown_key(item, f'{parent}[]', f'{shown}[{i}]')
            if found:
                return found
    return None


def _fmt_default(value) -> str:
    if value is REQUIRED:
        return 'required'
    if isinstance(value, Derived):
        return value.text
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return 'none' if not value else str(value)
    return f'{value:g}' if isinstance(value, float) else str(value)


def schema_table_markdown() -> str:
    """The README's table of every scenario key."""
    lines = ['| key | type | unit | default | meaning |', '|---|---|---|---|---|']
    for k in SCHEMA:
        lines.append(f'| `{k.path}` | {k.type} | {k.unit} | {_fmt_default(k.default)} | {k.meaning} |')
    return '\n'.join(lines)
