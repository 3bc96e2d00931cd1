"""Baseline policies and deployments (dissertation 7.2.3 and 8.3), decentralised by seed.

Every random draw comes from :func:`seeded_rng` (scenario seed + a purpose string), so every agent
computes the same initial poses, goal samples and assignments as everyone else without a server:
agent i takes row i of the arrays returned here.

* ``sgd`` — goal states sampled from g; each agent heads for the closest goal not already taken,
  resolved greedily in global order of increasing distance (the closest start–goal pair claims
  first), then steers down U = w_a‖s − q‖ + w_b·U_rep with (7.5) (:mod:`doc_agents.control`).
* ``assignment`` — the same goal samples, optimal assignment (Hungarian, minimum total *squared*
  distance: the CAPT choice, whose straight-line paths do not cross), same steering.
* ``navfn`` — the same goal samples, Hungarian assignment of minimum total *geodesic* distance
  (around obstacles, :mod:`doc_agents.navfn`), then descent of the geodesic distance to the own goal
  plus U_rep, same (7.5): what a user would pick over sgd when obstacles stand between ℘₀ and g.
* ``uniform``, ``grid``, ``random`` — static deployments: positions sampled (finite-mixture
  sampling, rejecting points outside W or closer than ``clearance`` r to an obstacle); the grid and
  random mixtures have the seed's component counts as scenario keys (``baselines.grid_components``:
  lattice components kept off the obstacles, ``baselines.random_components``). By default the
  sensors are **placed** there and stay (the paper's deployments are static sensor positions);
  ``static_mode='drive'`` instead starts them from the initial distribution and drives them to the
  deployment points (Hungarian assignment), like ``assignment``.

Bounds are (x_min, x_max, y_min, y_max); units are the caller's. Policy names and properties:
:mod:`doc_msgs_py.policies`, whose rows name the :class:`~doc_agents.behaviours.PolicyBehaviour`
(goal builder + controller) defined at the end of this module (navfn's: :mod:`doc_agents.navfn`).
"""
from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
from scipy.spatial.distance import cdist

from doc_planner.gmm import GMM, as_gmm, sample_gmm
from doc_planner.obstacles import obstacle_distance

from .behaviours import PolicyBehaviour, SetupContext, behaviour
from .control import goal_potential


def seeded_rng(seed: int, purpose: str) -> np.random.Generator:
    """Generator for one purpose ('initial', 'goals', 'deployment', 'agent/3', ...) of a scenario seed."""
    return np.random.default_rng([int(seed), zlib.crc32(purpose.encode())])


def acceptable(points, bounds, obstacles=(), clearance: float = 0.0) -> np.ndarray:
    """(N,) True for points inside W and farther than ``clearance`` from every obstacle (outside them)."""
    p = np.atleast_2d(points)
    ok = (p[:, 0] >= bounds[0]) & (p[:, 0] <= bounds[1]) & (p[:, 1] >= bounds[2]) & (p[:, 1] <= bounds[3])
    if obstacles is not None and len(obstacles):
        rho, _ = obstacle_distance(p, obstacles)
        ok &= rho > clearance
    return ok


def _rejection_sample(draw, n: int, bounds, obstacles, clearance, max_rounds: int = 200) -> np.ndarray:
    """n accepted points from ``draw(k) -> (k, 2)``, drawing in vectorised batches."""
    out, have = np.empty((n, 2)), 0
    for _ in range(max_rounds):
        if have == n:
            return out
        batch = draw(max(2 * (n - have), 16))
        good = batch[acceptable(batch, bounds, obstacles, clearance)][: n - have]
        out[have:have + good.shape[0]] = good
        have += good.shape[0]
    if have < n:
        raise RuntimeError(f'rejection sampling accepted only {have} of {n} points: the distribution '
                           'has almost no mass in the free workspace')
    return out


def sample_gmm_in(gmm, n: int, rng, bounds, obstacles=(), clearance: float = 0.0) -> np.ndarray:
    """Finite-mixture sampling [56] (:func:`doc_planner.gmm.sample_gmm`) with the rejection above."""
    return _rejection_sample(lambda k: sample_gmm(gmm, k, rng), n, bounds, obstacles, clearance)


def sample_uniform(n: int, rng, bounds, obstacles=(), clearance: float = 0.0) -> np.ndarray:
    """Uniform over W, rejecting points within ``clearance`` of obstacles."""
    lo, hi = np.array([bounds[0], bounds[2]]), np.array([bounds[1], bounds[3]])
    return _rejection_sample(lambda k: rng.uniform(lo, hi, size=(k, 2)), n, bounds, obstacles, clearance)


def sample_density_grid(x, y, density, n: int, rng, bounds, obstacles=(), clearance: float = 0.0):
    """Samples of a gridded density (ny, nx) on cell centres x, y: cell ∝ density, uniform in the cell."""
    x, y, dens = np.asarray(x, float), np.asarray(y, float), np.clip(np.asarray(density, float), 0, None)
    dx, dy = x[1] - x[0], y[1] - y[0]
    p = dens.ravel() / dens.sum()

    def draw(k):
        iy, ix = np.unravel_index(rng.choice(p.size, size=k, p=p), dens.shape)
        return np.column_stack([x[ix] + dx * (rng.random(k) - 0.5), y[iy] + dy * (rng.random(k) - 0.5)])

    return _rejection_sample(draw, n, bounds, obstacles, clearance)


def _lattice(bounds, cols: int, rows: int):
    """Means (rows·cols, 2) at the cell centres of a cols × rows partition of W and σ = spacing/4
    per axis (neighbouring blobs meet at 2σ)."""
    spacing = np.array([(bounds[1] - bounds[0]) / cols, (bounds[3] - bounds[2]) / rows])
    gx = bounds[0] + (np.arange(cols) + 0.5) * spacing[0]
    gy = bounds[2] + (np.arange(rows) + 0.5) * spacing[1]
    return np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2), spacing / 4.0


def _kept(means, sigma, obstacles, clearance) -> np.ndarray:
    """Components not overlapping an obstacle: mean farther than clearance + max σ from every one."""
    if obstacles is None or not len(obstacles):
        return np.ones(means.shape[0], bool)
    rho, _ = obstacle_distance(means, obstacles)
    return rho > clearance + sigma.max()


def grid_lattice(bounds, z: int = 16, obstacles=(), clearance: float = 0.0) -> tuple:
    """(cols, rows) of the grid deployment's lattice: z components must remain after removing those
    overlapping obstacles (seed 8.3: "z = 17 ... where the components overlapping the obstacles
    were removed").

    Rule: among lattices whose cells have an aspect ratio within [2/3, 3/2] (so the blobs stay
    round), the one whose kept count is closest to z; ties go to the fewest lattice points, then to
    the squarest cells. Without obstacles on a square W and a square z this is √z × √z.
    """
    z = int(z)
    if z < 1:
        raise ValueError(f'grid deployment needs z >= 1 components, got {z}')
    width, height = bounds[1] - bounds[0], bounds[3] - bounds[2]
    best, best_key = None, None
    top = 4 * int(np.ceil(np.sqrt(z))) + 4
    for cols in range(1, top + 1):
        for rows in range(1, top + 1):
            aspect = (width / cols) / (height / rows)
            if not 2 / 3 <= aspect <= 3 / 2:
                continue
            means, sigma = _lattice(bounds, cols, rows)
            kept = int(_kept(means, sigma, obstacles, clearance).sum())
            key = (abs(kept - z), cols * rows, abs(np.log(aspect)))
            if best_key is None or key < best_key:
                best, best_key = (cols, rows), key
    if best is None:
        raise ValueError(f'no lattice with near-square cells fits W {bounds}')
    return best


def grid_mixture(bounds, z: int = 16, obstacles=(), clearance: float = 0.0) -> GMM:
    """Grid deployment density: the lattice of :func:`grid_lattice` (4 × 4 for z = 16 on a square W
    without obstacles), the components overlapping obstacles removed, equal weights.

    Means at the cell centres of a cols × rows partition of W, σ = spacing/4 per axis. A component
    overlaps an obstacle when its mean lies closer than clearance + max σ to it.
    """
    cols, rows = grid_lattice(bounds, z, obstacles, clearance)
    means, sigma = _lattice(bounds, cols, rows)
    means = means[_kept(means, sigma, obstacles, clearance)]
    covs = np.broadcast_to(np.diag(sigma ** 2), (means.shape[0], 2, 2))
    return GMM(np.full(means.shape[0], 1.0 / means.shape[0]), means, covs)


def random_mixture(bounds, z: int, rng, obstacles=(), clearance: float = 0.0) -> GMM:
    """Random deployment density: z equally weighted components, means uniform over W at least
    ``clearance`` (the sensor range r, seed 8.3) from obstacles, σ = spacing/4 of a ⌈√z⌉ × ⌈z/⌈√z⌉⌉
    lattice over W (the grid deployment's blob size for z components)."""
    cols = int(np.ceil(np.sqrt(z)))
    _, sigma = _lattice(bounds, cols, int(np.ceil(z / cols)))
    means = sample_uniform(z, rng, bounds, obstacles, clearance)
    return GMM(np.full(z, 1.0 / z), means, np.broadcast_to(np.diag(sigma ** 2), (z, 2, 2)).copy())


def greedy_goal_assignment(starts, goals) -> np.ndarray:
    """Goal index per start: each takes the closest goal not already taken, the globally closest
    start–goal pair first (the SGD rule of 8.3). Needs len(goals) ≥ len(starts). One-off setup."""
    d = cdist(np.asarray(starts, float), np.asarray(goals, float))
    n, m = d.shape
    if m < n:
        raise ValueError(f'{n} agents need at least as many goals, got {m}')
    choice, taken, left = np.full(n, -1), np.zeros(m, bool), n
    for flat in np.argsort(d, axis=None, kind='stable'):
        i, j = divmod(int(flat), m)
        if choice[i] < 0 and not taken[j]:
            choice[i], taken[j], left = j, True, left - 1
            if left == 0:
                break
    return choice


def optimal_goal_assignment(starts, goals) -> np.ndarray:
    """Goal index per start minimising the total squared distance (Hungarian; CAPT)."""
    return _hungarian(cdist(np.asarray(starts, float), np.asarray(goals, float), 'sqeuclidean'))


def geodesic_goal_assignment(starts, goals, navigation) -> np.ndarray:
    """Goal index per start minimising the total geodesic distance (Hungarian on
    ``navigation.cost_matrix``, :class:`doc_agents.navfn.NavigationField`). A start with no free
    path to a goal pays, for that pair, more than any reachable assignment could cost in total."""
    cost = navigation.cost_matrix(starts, goals)
    finite = np.isfinite(cost)
    if not finite.all():
        cost = np.where(finite, cost, (cost[finite].sum() if finite.any() else 0.0) + 1.0 +
                        cdist(np.asarray(starts, float), np.asarray(goals, float)))
    return _hungarian(cost)


def _hungarian(cost) -> np.ndarray:
    # imported here: an agent process of any other policy never loads scipy.optimize
    from scipy.optimize import linear_sum_assignment
    rows, cols = linear_sum_assignment(cost)
    choice = np.full(cost.shape[0], -1)
    choice[rows] = cols
    return choice


def initial_poses(n: int, initial, seed: int, bounds, obstacles=(), clearance: float = 0.0):
    """(n, 3) initial poses [x, y, θ]: positions sampled from ℘₀, headings uniform in (−π, π]."""
    rng = seeded_rng(seed, 'initial')
    xy = sample_gmm_in(as_gmm(initial), n, rng, bounds, obstacles, clearance)
    theta = np.pi - rng.uniform(0.0, 2.0 * np.pi, n)
    return np.column_stack([xy, theta])


def sample_goal_states(goal, n: int, rng, bounds, obstacles=(), clearance: float = 0.0) -> np.ndarray:
    """n goal states from ``goal``: a GMM (anything :func:`doc_planner.gmm.as_gmm` takes), a gridded density ``(x, y, density)``, or given
    points (M, 2) (returned as they are)."""
    if isinstance(goal, GMM) or hasattr(goal, 'weights'):
        return sample_gmm_in(as_gmm(goal), n, rng, bounds, obstacles, clearance)
    if isinstance(goal, tuple) and len(goal) == 3:
        return sample_density_grid(*goal, n, rng, bounds, obstacles, clearance)
    return np.asarray(goal, dtype=float).reshape(-1, 2)


@dataclass(frozen=True)
class BaselinePlan:
    """What each agent needs: row i of ``initial_poses`` (N, 3) and of ``goals`` (N, 2) (None for
    ``doc`` and placed static deployments); ``moving`` False for sensors placed and kept still;
    ``navigation`` the :class:`~doc_agents.navfn.NavigationField` of the goals (``navfn`` only; each
    goal registered under its robot's row)."""
    policy: str
    initial_poses: np.ndarray
    goals: np.ndarray | None
    moving: bool
    navigation: object = None


def baseline_plan(policy: str, n: int, seed: int, bounds, initial, goal=None, obstacles=(),
                  clearance: float = 0.0, grid_components: int = 16, random_components: int = 16,
                  static_mode: str = 'placed', navigation_cells: tuple | None = None) -> BaselinePlan:
    """Initial poses and goals for ``policy`` (one of :data:`doc_msgs_py.policies.POLICIES`),
    identical on every agent: the seeded initial poses, then the policy's own goal builder
    (:func:`doc_agents.behaviours.behaviour`).

    ``goal``: goal description for the goal-sample policies (see :func:`sample_goal_states`).
    ``grid_components``: components the grid deployment keeps off the obstacles
    (:func:`grid_lattice`); ``random_components``: components of the random deployment.
    ``navigation_cells``: (nx, ny) of the ``navfn`` grid over W (:func:`doc_agents.navfn.navigation_grid`).
    """
    ctx = SetupContext(policy, n, seed, bounds, initial, goal, obstacles, clearance, grid_components,
                       random_components, static_mode, navigation_cells)
    return behaviour(policy).targets(ctx, initial_poses(n, initial, seed, bounds, obstacles, clearance))


def sampled_goals(ctx: SetupContext) -> np.ndarray:
    """(n, 2) goal states of a goal-sample policy, drawn from ``ctx.goal`` with the seed's 'goals' stream."""
    if ctx.goal is None:
        raise ValueError(f'policy {ctx.policy!r} needs a goal distribution or goal points')
    return sample_goal_states(ctx.goal, ctx.n, seeded_rng(ctx.seed, 'goals'), ctx.bounds, ctx.obstacles,
                              ctx.clearance)


def straight_pull(points, goals, navigation, obstacles, w_a, w_b, eta, rho0):
    """The controller of the straight-line baselines: :func:`doc_agents.control.goal_potential`."""
    return goal_potential(points, goals, obstacles, w_a, w_b, eta, rho0)


def _assigned_goals(assign):
    """Goal builder: goal samples of g, robot i takes goal ``assign(starts, goals)[i]``."""
    def targets(ctx: SetupContext, poses):
        goals = sampled_goals(ctx)
        return BaselinePlan(ctx.policy, poses, goals[assign(poses[:, :2], goals)], True)
    return targets


def _deployment(points_of):
    """Goal builder of a static deployment: ``points_of(ctx, rng)`` (n, 2) sampled once; placed there
    (``static_mode='placed'``) or driven there from ℘0 by a Hungarian assignment (``'drive'``)."""
    def targets(ctx: SetupContext, poses):
        points = points_of(ctx, seeded_rng(ctx.seed, 'deployment'))
        if ctx.static_mode == 'placed':
            return BaselinePlan(ctx.policy, np.column_stack([points, poses[:, 2]]), None, False)
        if ctx.static_mode != 'drive':
            raise ValueError(f"static_mode must be 'placed' or 'drive', got {ctx.static_mode!r}")
        return BaselinePlan(ctx.policy, poses, points[optimal_goal_assignment(poses[:, :2], points)], True)
    return targets


def _uniform_points(ctx, rng):
    return sample_uniform(ctx.n, rng, ctx.bounds, ctx.obstacles, ctx.clearance)


def _grid_points(ctx, rng):
    mix = grid_mixture(ctx.bounds, ctx.grid_components, ctx.obstacles, ctx.clearance)
    return sample_gmm_in(mix, ctx.n, rng, ctx.bounds, ctx.obstacles, ctx.clearance)


def _random_points(ctx, rng):
    mix = random_mixture(ctx.bounds, int(ctx.random_components), rng, ctx.obstacles, ctx.clearance)
    return sample_gmm_in(mix, ctx.n, rng, ctx.bounds, ctx.obstacles, ctx.clearance)


# The behaviours the policy registry (doc_msgs_py.policies) names; navfn's is in doc_agents.navfn.
SGD = PolicyBehaviour(_assigned_goals(greedy_goal_assignment), straight_pull)
ASSIGNMENT = PolicyBehaviour(_assigned_goals(optimal_goal_assignment), straight_pull)
UNIFORM = PolicyBehaviour(_deployment(_uniform_points), straight_pull)
GRID = PolicyBehaviour(_deployment(_grid_points), straight_pull)
RANDOM = PolicyBehaviour(_deployment(_random_points), straight_pull)
