"""Everything one agent does per tick, without ROS: :class:`AgentCore`; many at once: :class:`SwarmSim`.

Per control step τ (``control_dt``, the paper's 3 s) of :meth:`AgentCore.step`:

1. refresh the own kernel row ⟨id, τ, x, y, θ_v, |v|⟩ (θ_v, |v|: direction and magnitude of the
   inertial velocity, currents included, used to predict the kernel);
2. ``doc``: predict every known kernel to τ + δt (5.1) — from its own stamp, i.e. dead reckoning
   across the gossip latency, then the lookahead δt — and evaluate U (5.5) and ∇U at the agent's own
   predicted position x + v·δt, which is exactly its own predicted kernel centre. Everything is then
   taken at τ + δt, and the agent's own kernel contributes a constant to ℘̂ there and nothing to ∇℘̂
   (an agent cannot lower U by moving relative to its own kernel).
   ``attraction='functional'`` (beyond the paper) replaces ∇U_att by the gradient of the global
   mismatch ∫½(℘̂ − ℘*)² with respect to the agent's own position (its kernel moves with it,
   :func:`~doc_agents.control.mismatch_gradient`); measured to hold a static plan's spread where
   the pointwise law (5.1) lets constant-speed agents disperse (see tests/unit/test_agents_core.py).
   ``sgd`` / ``assignment``: ∇U of U = w_a‖s − q‖ + w_b·U_rep at the current position; ``navfn``:
   the same with the geodesic distance D(q) to the goal for ‖s − q‖ (:mod:`doc_agents.navfn`);
3. steer along −∇U: unicycle with (7.5) at constant speed, single integrator at speed v_max.
   ``feedforward`` (beyond the paper, ``doc``): steer along u*(x, τ) + feedback_gain·speed·(−∇U)/‖∇U‖
   instead, u* the planner's control field (:func:`~doc_agents.control.feedforward_velocity`); the
   single integrator then moves at that velocity's speed, saturated at v_max;
4. integrate the dynamics (:mod:`doc_agents.dynamics`) and clip into the workspace if ``bounds``.

A ``doc`` agent without a plan yet stays put (speed 0) and reports ``waiting_for_plan``; placed
static deployments never move. Before the first tick the row velocity is the commanded one.
The same vectorised function :func:`advance` runs one agent (N = 1) and a whole :class:`SwarmSim`.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .behaviours import behaviour
from .control import (DEFAULT_W_A, DEFAULT_W_R, SGD_W_A, SGD_W_B, attractive_potential,  # noqa: F401
                      attractive_potential_gradient, combined_potential, default_eta_doc,
                      default_eta_functional, default_eta_goal, feedforward_velocity, goal_potential,
                      integrator_velocity, navigation_potential, slide_along_obstacles,
                      mismatch_gradient, repulsive_field, speed_command, turn_rate)
from .dynamics import clip_to_workspace, integrator_step, unicycle_step
from .gossip import VARIANTS, GossipAgent, GossipConfig, InProcessRadio, gossip_round
from doc_planner.kde import kde, predict_centres
from doc_planner.obstacles import ObstacleSet, obstacle_distance
from doc_msgs_py.kernels import ID, SPEED, STAMP, THETA, X, Y
from doc_msgs_py.policies import policy_info
from .truncation import near_kernel_state
from doc_planner.kde import TRUNCATION_BANDWIDTHS

MODELS = ('unicycle', 'single_integrator')
ATTRACTIONS = ('pointwise', 'functional')


@dataclass(frozen=True)
class AgentConfig:
    """Agent parameters. Defaults are the paper's chapter-8 values in km and h (convert for SI).

    speed: v_c of the unicycle / v_max of the single integrator (L/T). max_turn_rate: ω_max in rad/T
    (0.52 rad/s = 1872 rad/h). noise_sigma: σ of (7.8) in L/√T. bandwidth: √c of H = c·I (L).
    lookahead: δt of (5.1) (T). control_dt: integration step (3 s). w_a, w_r, eta, rho0: (5.3)–(5.5);
    eta/rho0 None = the defaults of :mod:`doc_agents.control` (ρ₀ = 2·bandwidth). goal_w_a, goal_w_b,
    goal_eta: the SGD/assignment potential of 8.3. max_age: kernels/peers older than this are
    dropped — must exceed the gossip latency (rounds to full knowledge × tick). heading_gain: gain
    of (7.5), None = 1/control_dt. slow_radius: optional slow-down near a goal (0 = off).
    attraction: 'pointwise' = (5.1) as printed (default), 'functional' = gradient of the global
    mismatch (module docstring). support_pull: weight of the pull toward the plan's support for
    agents outside it (beyond the paper, 0 = off; :func:`support_pull_gradient`). dead_reckoning:
    predict kernels from their stamp (True) or only over δt. feedforward: steer along the plan's
    control field plus feedback (beyond the paper; needs a plan with ``velocity``), feedback_gain the
    feedback's share of the speed. kde_cutoff: kernels farther than this many bandwidths are left
    out of the control's ℘̂ (inf: all; :mod:`doc_agents.truncation`). bounds: workspace
    (x_min, x_max, y_min, y_max) to clip positions into, or None. gossip_variant: see
    :data:`doc_agents.gossip.VARIANTS`.
    """
    model: str = 'unicycle'
    speed: float = 0.5
    max_turn_rate: float = 0.52 * 3600.0
    noise_sigma: float = 0.0
    comm_radius: float = 4.0
    bandwidth: float = 0.5
    lookahead: float = 0.05
    control_dt: float = 3.0 / 3600.0
    w_a: float = DEFAULT_W_A
    w_r: float = DEFAULT_W_R
    eta: float | None = None
    rho0: float | None = None
    goal_w_a: float = SGD_W_A
    goal_w_b: float = SGD_W_B
    goal_eta: float | None = None
    policy: str = 'doc'
    max_age: float = 0.5
    max_future: float = np.inf
    heading_gain: float | None = None
    slow_radius: float = 0.0
    attraction: str = 'pointwise'
    support_pull: float = 0.0
    dead_reckoning: bool = True
    feedforward: bool = False
    feedback_gain: float = 0.5
    bounds: tuple | None = None
    gossip_variant: str = 'push_pull'
    kde_cutoff: float = TRUNCATION_BANDWIDTHS

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(f'model must be one of {MODELS}, got {self.model!r}')
        if self.attraction not in ATTRACTIONS:
            raise ValueError(f'attraction must be one of {ATTRACTIONS}, got {self.attraction!r}')
        policy_info(self.policy)            # ValueError naming the registry's policies
        if self.gossip_variant not in VARIANTS:
            raise ValueError(f'gossip_variant must be one of {tuple(VARIANTS)}, got {self.gossip_variant!r}')
        for name in ('speed', 'max_turn_rate', 'comm_radius', 'bandwidth', 'control_dt'):
            if not getattr(self, name) > 0:
                raise ValueError(f'{name} must be > 0, got {getattr(self, name)}')

    @property
    def planned(self) -> bool:
        """The policy steers by the planner's ℘* (:data:`doc_msgs_py.policies.REGISTRY`), not toward goals."""
        return policy_info(self.policy).planned

    @property
    def influence_distance(self) -> float:
        """ρ₀ actually used."""
        return 2.0 * self.bandwidth if self.rho0 is None else self.rho0

    def gossip_config(self) -> GossipConfig:
        return GossipConfig(comm_radius=self.comm_radius, max_age=self.max_age, max_future=self.max_future,
                            **VARIANTS[self.gossip_variant])


@dataclass(frozen=True)
class NeighbourKernels:
    """The kernels each agent's ℘̂ (5.10) sums: ``centres`` (N, K, 2) already predicted to the
    evaluation time, ``mask`` (N, K) valid entries, ``bandwidth`` √c of H = c·I, ``count`` (N,) each
    N_i when the rows are only the near ones (None: the mask's count)."""
    centres: np.ndarray
    mask: np.ndarray
    bandwidth: float
    count: np.ndarray | None = None


@dataclass(frozen=True)
class Repulsion:
    """U_rep (5.3)–(5.4): the ``obstacles`` and η, ρ₀."""
    obstacles: tuple
    eta: float
    rho0: float


def doc_potential(points, kernels: NeighbourKernels, plan, t_eval, repulsion: Repulsion, w_a, w_r):
    """U (5.5) = w_a·U_att (5.1) + w_r·U_rep and its gradient at ``points`` (N, 2) for N agents, ℘̂ from
    ``kernels`` (predicted to ``t_eval`` = t + δt) and ℘* = ``plan`` at ``t_eval``.
    Returns U (N,) and ∇U (N, 2).
    """
    pts = np.asarray(points, dtype=float)
    k = kernels
    p_hat, g_hat = kde(pts[:, None, :], k.centres, k.bandwidth, k.mask, count=k.count)
    p_hat, g_hat = p_hat[:, 0], g_hat[:, 0]
    p_star, g_star = plan.value_and_gradient(pts, t_eval)
    u_rep, g_rep = repulsive_field(pts, repulsion.obstacles, repulsion.eta, repulsion.rho0)
    value = combined_potential(attractive_potential(p_hat, p_star), u_rep, w_a, w_r)
    grad = combined_potential(attractive_potential_gradient(p_hat, g_hat, p_star, g_star), g_rep, w_a, w_r)
    return value, grad


def functional_attraction_gradient(points, kernels: NeighbourKernels, smoothed_plan, t_eval, repulsion: Repulsion,
                                   w_a, w_r):
    """w_a·∇[(℘̂ − ℘*) ∗ K_H] + w_r·∇U_rep at ``points`` (N, 2) (the ``functional`` attraction).

    ``smoothed_plan`` is ``plan.smoothed(bandwidth)``; the agents' kernels are evaluated with
    bandwidth √2·h (K_H ∗ K_H). Arguments as in :func:`doc_potential`; returns (N, 2).
    """
    pts = np.asarray(points, dtype=float)
    k = kernels
    _, g_hat = kde(pts[:, None, :], k.centres, np.sqrt(2.0) * k.bandwidth, k.mask, count=k.count)
    _, g_star = smoothed_plan.value_and_gradient(pts, t_eval)
    _, g_rep = repulsive_field(pts, repulsion.obstacles, repulsion.eta, repulsion.rho0)
    return combined_potential(mismatch_gradient(g_hat[:, 0], g_star), g_rep, w_a, w_r)


def support_pull_gradient(points, support, t_eval, weight: float, scale: float):
    """∇ of weight·scale·d(x), d the distance to the plan's support at t_eval (0 inside it).

    Beyond the paper: far from ℘*'s support the attraction of (5.1) underflows to zero and an agent
    has no direction; this term steers it back toward the nearest support cell and vanishes inside
    the support, where (5.1) governs. ``scale`` gives it the magnitude of the attraction gradient
    near the support (see :func:`_direction`), so ``weight`` is dimensionless.
    """
    _, grad = support.value_and_gradient(points, t_eval)
    return weight * scale * grad


@dataclass
class SwarmState:
    """Stacked state of N agents for :func:`advance`: poses (N, 3), inertial velocity (N, 2),
    padded kernel rows (N, K, 6) with ``mask`` (N, K) and the own-row index ``own`` (N,); ``goals``
    (N, 2) of a goal-following policy, ``moving`` (N,) bool (False: placed sensor, held still; None:
    all move)."""
    poses: np.ndarray
    velocity: np.ndarray
    kernels: np.ndarray
    mask: np.ndarray
    own: np.ndarray
    count: np.ndarray | None = None      # N_i per agent when ``kernels`` holds only the near ones
    goals: np.ndarray | None = None
    moving: np.ndarray | None = None


@dataclass(frozen=True)
class Surroundings:
    """What the N agents of one :func:`advance` share: the ``plan`` ℘* (a PlanField, or None), its
    ``smoothed_plan`` = ``plan.smoothed(bandwidth)`` (functional attraction) and ``support`` =
    ``plan.support_distance()`` (``support_pull``) — computed from the plan when None —, the
    ``obstacles``, the currents ν(q) ``drift``, and ``navigation`` = (NavigationField, its ``stacked``
    fields of the N agents' goals) for a policy that steers on one (navfn)."""
    plan: object = None
    obstacles: tuple = ()
    drift: object = None
    smoothed_plan: object = None
    support: object = None
    navigation: tuple | None = None


def _direction(config: AgentConfig, state: SwarmState, t: float, world: Surroundings):
    """−∇U per agent (N, 2) and distance to goal (None for ``doc``)."""
    xy, plan, obstacles = state.poses[:, :2], world.plan, world.obstacles
    rho0 = config.influence_distance
    if config.planned:
        k = state.kernels
        horizon = (t + config.lookahead - k[..., STAMP]) if config.dead_reckoning else config.lookahead
        centres = predict_centres(k[..., [X, Y]], k[..., THETA], k[..., SPEED], np.maximum(horizon, 0.0))
        # The own predicted centre *is* the evaluation point (x + v·δt): taking it from the array makes
        # the own kernel's gradient exactly 0, not round-off that would swamp a faint far-off ℘*.
        x_eval = centres[np.arange(xy.shape[0]), state.own]
        kernels = NeighbourKernels(centres, state.mask, config.bandwidth, state.count)
        t_eval = t + config.lookahead
        if config.attraction == 'functional':
            eta = default_eta_functional(plan.max_density, rho0) if config.eta is None else config.eta
            grad = functional_attraction_gradient(x_eval, kernels, world.smoothed_plan, t_eval,
                                                  Repulsion(obstacles, eta, rho0), config.w_a, config.w_r)
            scale = plan.max_density / config.bandwidth          # |∇(℘* ∗ K_H)| near the support
        else:
            eta = default_eta_doc(plan.max_density, rho0) if config.eta is None else config.eta
            _, grad = doc_potential(x_eval, kernels, plan, t_eval, Repulsion(obstacles, eta, rho0),
                                    config.w_a, config.w_r)
            scale = plan.max_density ** 2 / config.bandwidth     # |℘*·∇℘*| near the support
        if config.support_pull > 0 and world.support is not None:
            grad = grad + support_pull_gradient(x_eval, world.support, t_eval, config.support_pull, scale)
        return -grad, None
    eta = default_eta_goal(rho0) if config.goal_eta is None else config.goal_eta
    steer = behaviour(config.policy).steer          # the policy's controller (doc_agents.behaviours)
    _, grad = steer(xy, state.goals, world.navigation, obstacles, config.goal_w_a, config.goal_w_b, eta, rho0)
    return -grad, np.linalg.norm(state.goals - xy, axis=1)


def advance(config: AgentConfig, state: SwarmState, t: float, dt: float, world: Surroundings = Surroundings(),
            rng=None) -> SwarmState:
    """Integrate N agents from t to t + dt in equal substeps ≤ ``control_dt`` (modifies ``state``).

    ``state`` carries the agents' goals and which move (:class:`SwarmState`), ``world`` what they
    share (:class:`Surroundings`); ``rng`` draws the integrator noise.
    """
    plan, obstacles, drift = world.plan, world.obstacles, world.drift
    if config.planned and config.attraction == 'functional' and plan is not None \
            and world.smoothed_plan is None:
        world = replace(world, smoothed_plan=plan.smoothed(config.bandwidth))
    if config.planned and config.support_pull > 0 and plan is not None and world.support is None:
        world = replace(world, support=plan.support_distance())
    moving = state.moving
    n_sub = max(1, int(np.ceil(dt / config.control_dt - 1e-9)))
    h = dt / n_sub
    n = state.poses.shape[0]
    go = np.ones(n, bool) if moving is None else np.asarray(moving, bool)
    if config.planned and plan is None:
        go = np.zeros(n, bool)
    rows = np.arange(n)
    full = (state.kernels, state.mask, state.own)
    if config.planned and go.any():      # O(kernels near each robot) per substep
        state.kernels, state.mask, state.own, state.count = near_kernel_state(config, *full, t, dt)
    for k in range(n_sub):
        tau = t + k * h
        _write_own(state, rows, tau)
        if not go.any():
            state.velocity[:] = 0.0
            continue
        direction, dist = _direction(config, state, tau, world)
        speed = np.where(go, np.broadcast_to(speed_command(config.speed, dist, config.slow_radius), (n,)), 0.0)
        if config.planned and config.feedforward:
            plan_control = plan.control(state.poses[:, :2], tau)
            if obstacles:
                rho, away = obstacle_distance(state.poses[:, :2], obstacles, within=config.influence_distance)
                plan_control = slide_along_obstacles(plan_control, rho, away, config.influence_distance)
            direction = feedforward_velocity(plan_control, direction, speed, config.feedback_gain)
            if config.model == 'single_integrator':     # the plan's speed, saturated at v_max
                speed = np.minimum(speed, np.linalg.norm(direction, axis=1))
        if config.model == 'unicycle':
            omega = np.where(go, turn_rate(state.poses[:, 2], direction, config.max_turn_rate, h,
                                           config.heading_gain), 0.0)
            state.poses = unicycle_step(state.poses, speed, omega, h, drift)
            body = speed[:, None] * np.column_stack([np.cos(state.poses[:, 2]), np.sin(state.poses[:, 2])])
        else:
            body = integrator_velocity(direction, speed)
            state.poses[:, :2] = integrator_step(state.poses[:, :2], body, h, config.noise_sigma, rng, drift)
            moving_now = np.linalg.norm(body, axis=1) > 0
            state.poses[moving_now, 2] = np.arctan2(body[moving_now, 1], body[moving_now, 0])
        if config.bounds is not None:
            state.poses[:, :2] = clip_to_workspace(state.poses[:, :2], config.bounds)
        state.velocity = body + (np.asarray(drift(state.poses[:, :2]), float) if drift is not None else 0.0)
    state.kernels, state.mask, state.own, state.count = (*full, None)
    _write_own(state, rows, t + dt)
    return state


def _write_own(state: SwarmState, rows, stamp: float) -> None:
    v = state.velocity
    own = state.kernels[rows, state.own]
    own[:, STAMP] = stamp
    own[:, X], own[:, Y] = state.poses[:, 0], state.poses[:, 1]
    own[:, THETA] = np.where(np.abs(v).sum(axis=1) > 0, np.arctan2(v[:, 1], v[:, 0]), state.poses[:, 2])
    own[:, SPEED] = np.linalg.norm(v, axis=1)
    state.kernels[rows, state.own] = own


class AgentCore:
    """One agent: pose, dynamics, kernel set, gossip and policy — all an agent node needs.

    ``initial_pose`` [x, y, θ]; ``plan`` a :class:`~doc_planner.plan_field.PlanField` (or None until
    one arrives); ``goal`` [x, y] for ``sgd``/``assignment`` (or a driven static deployment);
    ``moving`` False for a placed static sensor; ``rng`` for gossip partner choice and noise
    (derive it from the scenario seed, e.g. ``seeded_rng(seed, f'agent/{id}')``); ``drift`` currents;
    ``navigation`` the :class:`~doc_agents.navfn.NavigationField` holding this robot's goal field
    under its ``robot_id`` (``navfn``; shared by the cores of a host).
    """

    def __init__(self, robot_id: int, config: AgentConfig, initial_pose, plan=None, obstacles=(),
                 goal=None, moving: bool = True, rng=None, drift=None, t0: float = 0.0, navigation=None):
        if not config.planned and moving and goal is None:
            raise ValueError(f'a moving agent with policy {config.policy!r} needs a goal')
        self.robot_id = int(robot_id)
        self.config = config
        self.obstacles = ObstacleSet(obstacles)     # packed once: distances at every substep
        self.goal = None if goal is None else np.asarray(goal, dtype=float).reshape(2)
        if behaviour(config.policy).needs_navigation and moving and navigation is None:
            raise ValueError(f'policy {config.policy!r} needs the navigation field of its goal')
        self.navigation = navigation
        self.moving = bool(moving)
        self.rng = np.random.default_rng() if rng is None else rng
        self.drift = drift
        self.plan = self.smoothed_plan = self.support = None
        self.gossip = GossipAgent(self.robot_id, config.gossip_config(), self.rng)
        self._pose = np.asarray(initial_pose, dtype=float).reshape(3).copy()
        heading = np.array([np.cos(self._pose[2]), np.sin(self._pose[2])])
        self._velocity = config.speed * heading if moving else np.zeros(2)
        self.set_plan(plan)
        if config.planned and plan is None:
            self._velocity = np.zeros(2)
        self._store_own(t0)

    # -- state ---------------------------------------------------------------------------------
    @property
    def pose(self) -> np.ndarray:
        return self._pose.copy()

    @property
    def velocity(self) -> np.ndarray:
        """Inertial velocity (2,) (currents included)."""
        return self._velocity.copy()

    @property
    def status(self) -> str:
        if self.config.planned and self.plan is None:
            return 'waiting_for_plan'
        return 'moving' if self.moving else 'static'

    @property
    def counters(self):
        return self.gossip.counters

    def kernel_rows(self) -> np.ndarray:
        return self.gossip.kernels.rows

    def set_plan(self, plan) -> bool:
        """Adopt ``plan`` unless it is older (lower ``version``) than the current one; True if adopted."""
        if plan is None or (self.plan is not None and plan.version < self.plan.version):
            return False
        if self.config.planned and self.config.feedforward and plan.velocity is None:
            raise ValueError('control.feedforward needs a plan with its velocity field')
        self.plan = plan
        self.smoothed_plan = plan.smoothed(self.config.bandwidth) if self.config.attraction == 'functional' \
            else None
        self.support = plan.support_distance() if self.config.support_pull > 0 else None
        return True

    def _store_own(self, stamp: float) -> None:
        v = self._velocity
        theta = float(np.arctan2(v[1], v[0])) if np.any(v) else float(self._pose[2])
        self.gossip.set_own(stamp, self._pose[0], self._pose[1], theta, float(np.hypot(*v)))

    # -- per tick ------------------------------------------------------------------------------
    def state(self) -> SwarmState:
        rows = self.gossip.kernels.rows
        own = int(np.searchsorted(rows[:, ID], self.robot_id))
        return SwarmState(self._pose[None].copy(), self._velocity[None].copy(), rows[None],
                          np.ones((1, rows.shape[0]), bool), np.array([own]))

    def step(self, t: float, dt: float) -> np.ndarray:
        """Integrate from t to t + dt (substeps ≤ control_dt) with the current kernel-set KDE."""
        step_cores([self], t, dt)
        return self.pose

    def adopt_state(self, pose, velocity, stamp: float) -> None:
        """Pose (x, y, θ) and inertial velocity (vx, vy), scenario units, set from outside this core —
        a vectorised step over many cores, or a robot's measured odometry — and the own kernel row
        restamped ``stamp``."""
        self._pose, self._velocity = np.array(pose, dtype=float), np.array(velocity, dtype=float)
        self._store_own(stamp)

    def outgoing(self, t: float) -> list:
        """Gossip messages to publish this round (beacon, maybe a push)."""
        return self.gossip.outgoing(t)

    def receive(self, messages, t: float) -> list:
        """Handle one message or a batch; returns replies. Outcomes in ``counters`` / ``last_status``."""
        return self.gossip.receive(messages, t)

    @property
    def last_status(self) -> list:
        return self.gossip.last_status


class SwarmSim:
    """N :class:`AgentCore` stepped together (one vectorised :func:`advance`) with in-process gossip.

    All cores must share one config, plan, obstacle set and drift. Integrator noise is drawn from the
    simulator's ``rng`` (not the cores'), so a swarm run and N single-core runs differ in noise only.
    """

    def __init__(self, cores: list, rng: np.random.Generator, loss_prob: float = 0.0):
        self.cores = list(cores)
        self.config = self.cores[0].config
        if any(c.config != self.config for c in self.cores):
            raise ValueError('SwarmSim needs one shared AgentConfig')
        self.rng = rng
        self.radio = InProcessRadio(self.config.comm_radius, rng, loss_prob,
                                    overhear=VARIANTS[self.config.gossip_variant]['overhear'])

    @property
    def positions(self) -> np.ndarray:
        return np.array([c.pose[:2] for c in self.cores])

    def gossip_round(self, t: float) -> tuple:
        """Every core sends, receivers reply; returns (messages, deliveries, bytes)."""
        return gossip_round([c.gossip for c in self.cores], self.radio, t)

    def step(self, t: float, dt: float) -> None:
        step_cores(self.cores, t, dt, self.rng)

    def run(self, t0: float, t1: float, tick: float, record: bool = False):
        """Alternate gossip rounds and steps from t0 to t1; returns positions (T, N, 2) if ``record``."""
        history, t = [], t0
        n_ticks = int(round((t1 - t0) / tick))
        for _ in range(n_ticks):
            self.gossip_round(t)
            self.step(t, tick)
            t += tick
            if record:
                history.append(self.positions)
        return np.array(history) if record else None


def step_cores(cores: list, t: float, dt: float, rng=None) -> None:
    """Step several :class:`AgentCore` (one shared config, plan, obstacles, drift) in one vectorised
    :func:`advance` — for a multi-agent host or :class:`SwarmSim`. Each core's own kernel set is
    used for its own KDE (sets are padded to a common length and masked). Noise from ``rng``
    (default: the first core's)."""
    first = cores[0]
    if any(c.config != first.config or c.plan is not first.plan or c.navigation is not first.navigation
           for c in cores[1:]):
        raise ValueError('step_cores needs cores sharing one AgentConfig, one plan and one navigation field')
    states = [c.state() for c in cores]
    k = max(s.kernels.shape[1] for s in states)
    n = len(states)
    kernels, mask = np.zeros((n, k, 6)), np.zeros((n, k), bool)
    for i, s in enumerate(states):
        kernels[i, :s.kernels.shape[1]] = s.kernels[0]
        mask[i, :s.kernels.shape[1]] = True
    goals = None if first.goal is None else np.array([c.goal for c in cores])
    state = SwarmState(np.concatenate([s.poses for s in states]), np.concatenate([s.velocity for s in states]),
                       kernels, mask, np.concatenate([s.own for s in states]), goals=goals,
                       moving=np.array([c.moving for c in cores]))
    navigation = None
    if first.navigation is not None and goals is not None:
        navigation = (first.navigation, first.navigation.stacked([c.robot_id for c in cores]))
    world = Surroundings(first.plan, first.obstacles, first.drift, first.smoothed_plan, first.support, navigation)
    state = advance(first.config, state, t, dt, world, first.rng if rng is None else rng)
    for i, c in enumerate(cores):
        c.adopt_state(state.poses[i], state.velocity[i], t + dt)
