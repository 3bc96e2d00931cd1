"""Baselines (README "Policies", seed 8.3): seeded reproducibility, sampling statistics (Monte Carlo), obstacle
clearance, and assignments against brute force."""
from itertools import permutations
from types import SimpleNamespace

import numpy as np
import pytest

from doc_msgs_py.policies import POLICIES, REGISTRY
from doc_planner.geodesic import METRIC_ERROR
from doc_planner.gmm import as_gmm
from doc_agents.baselines import (baseline_plan, geodesic_goal_assignment, greedy_goal_assignment, grid_lattice,
                                  grid_mixture, initial_poses, optimal_goal_assignment, random_mixture,
                                  sample_density_grid, sample_gmm_in, sample_uniform, seeded_rng)
from doc_agents.core import AgentConfig, AgentCore, SwarmSim, step_cores
from doc_agents.navfn import NavigationField
from doc_planner.obstacles import obstacle_distance

BOUNDS = (0.0, 16.0, 0.0, 16.0)
BOX = SimpleNamespace(points=np.array([[6.0, 6.0], [9.0, 6.0], [9.0, 9.0], [6.0, 9.0]]))
DISC = SimpleNamespace(center=np.array([12.0, 4.0]), radius=1.5)
G0 = as_gmm([{'weight': 1.0, 'mean': [3, 12], 'cov': [[1, 0], [0, 1]]}])
GOAL = as_gmm([{'weight': 0.3, 'mean': [12, 12], 'cov': [[1, 0.3], [0.3, 0.5]]},
                      {'weight': 0.7, 'mean': [4, 3], 'cov': [[0.8, 0], [0, 1.5]]}])


def test_gmm_sampling_statistics():
    x = sample_gmm_in(GOAL, 60000, np.random.default_rng(0), (-50, 50, -50, 50))
    mean = 0.3 * np.array([12, 12]) + 0.7 * np.array([4, 3])
    second = sum(w * (np.array(c) + np.outer(m, m)) for w, m, c in
                 ((0.3, [12, 12], [[1, 0.3], [0.3, 0.5]]), (0.7, [4, 3], [[0.8, 0], [0, 1.5]])))
    np.testing.assert_allclose(x.mean(axis=0), mean, atol=0.05)
    np.testing.assert_allclose(np.cov(x.T), second - np.outer(mean, mean), rtol=0.03)


def test_samplers_respect_workspace_and_clearance():
    rng = np.random.default_rng(1)
    for pts in (sample_gmm_in(GOAL, 2000, rng, BOUNDS, (BOX, DISC), 0.55),
                sample_uniform(2000, rng, BOUNDS, (BOX, DISC), 0.55)):
        assert pts.shape == (2000, 2)
        assert np.all((pts >= 0) & (pts <= 16))
        assert obstacle_distance(pts, (BOX, DISC))[0].min() > 0.55
    u = sample_uniform(20000, rng, BOUNDS)
    np.testing.assert_allclose(u.mean(axis=0), [8, 8], atol=0.1)
    np.testing.assert_allclose(u.var(axis=0), 16 ** 2 / 12, rtol=0.03)


def test_density_grid_sampling_follows_the_density():
    x = np.arange(0.5, 16, 1.0)
    xx, yy = np.meshgrid(x, x)
    dens = np.where(xx < 8, 3.0, 1.0)                 # left half three times as likely
    pts = sample_density_grid(x, x, dens, 40000, np.random.default_rng(2), BOUNDS)
    assert abs((pts[:, 0] < 8).mean() - 0.75) < 0.01
    assert np.all((pts >= 0) & (pts <= 16))


def test_grid_and_random_mixtures():
    mix = grid_mixture(BOUNDS, 16)
    expected = np.array([[x, y] for y in (2, 6, 10, 14) for x in (2, 6, 10, 14)], float)
    np.testing.assert_allclose(mix.means, expected)
    np.testing.assert_allclose(mix.covs[0], np.eye(2))              # σ = spacing/4 = 1
    assert np.allclose(mix.weights, 1 / 16)
    rnd = random_mixture(BOUNDS, 20, np.random.default_rng(3), (BOX, DISC), 0.55)
    assert rnd.means.shape == (20, 2) and obstacle_distance(rnd.means, (BOX, DISC))[0].min() > 0.55


def _kept_by_lattice(bounds, obstacles, clearance, top=20):
    """{(cols, rows): components kept}, for lattices with near-square cells, computed point by point."""
    out = {}
    w, h = bounds[1] - bounds[0], bounds[3] - bounds[2]
    for cols in range(1, top + 1):
        for rows in range(1, top + 1):
            if not 2 / 3 <= (w / cols) / (h / rows) <= 3 / 2:
                continue
            sigma = max(w / cols, h / rows) / 4
            means = np.array([[bounds[0] + (i + 0.5) * w / cols, bounds[2] + (j + 0.5) * h / rows]
                              for i in range(cols) for j in range(rows)])
            out[cols, rows] = int((obstacle_distance(means, obstacles)[0] > clearance + sigma).sum()) \
                if obstacles else len(means)
    return out


@pytest.mark.parametrize('z', [9, 16, 17])
def test_grid_deployment_keeps_z_components_off_the_obstacles(z):
    """Seed 8.3: z components remain after removing those overlapping obstacles; the lattice is the
    smallest (fewest points) with near-square cells that keeps exactly z, or the closest count."""
    obstacles, clearance = (BOX, DISC), 0.55
    mix = grid_mixture(BOUNDS, z, obstacles, clearance)
    sigma = np.sqrt(mix.covs[0].diagonal()).max()
    assert np.all(obstacle_distance(mix.means, obstacles)[0] > clearance + sigma)
    assert np.allclose(mix.weights, 1 / mix.weights.size)
    kept = _kept_by_lattice(BOUNDS, obstacles, clearance)
    closest = min(abs(k - z) for k in kept.values())
    assert abs(mix.weights.size - z) == closest
    smallest = min(c * r for (c, r), k in kept.items() if abs(k - z) == closest)
    cols, rows = grid_lattice(BOUNDS, z, obstacles, clearance)
    assert cols * rows == smallest and kept[cols, rows] == mix.weights.size
    assert grid_mixture(BOUNDS, z).weights.size == z or not any(k == z for k in
                                                               _kept_by_lattice(BOUNDS, (), 0.0).values())


def test_baseline_plan_takes_the_component_counts():
    a = baseline_plan('grid', 200, 7, BOUNDS, G0, obstacles=(BOX, DISC), clearance=0.55, grid_components=9)
    b = baseline_plan('grid', 200, 7, BOUNDS, G0, obstacles=(BOX, DISC), clearance=0.55, grid_components=20)
    assert not np.array_equal(a.initial_poses, b.initial_poses)
    r1 = baseline_plan('random', 50, 7, BOUNDS, G0, random_components=3)
    r2 = baseline_plan('random', 50, 7, BOUNDS, G0, random_components=30)
    assert not np.array_equal(r1.initial_poses, r2.initial_poses)


def brute_force_greedy(starts, goals):
    """Repeatedly take the closest (start, goal) pair among the unassigned ones."""
    free_s, free_g, out = set(range(len(starts))), set(range(len(goals))), {}
    while free_s:
        i, j = min(((i, j) for i in free_s for j in free_g),
                   key=lambda p: (np.linalg.norm(starts[p[0]] - goals[p[1]]), p[0], p[1]))
        out[i] = j
        free_s.remove(i)
        free_g.remove(j)
    return np.array([out[i] for i in range(len(starts))])


def test_assignments_against_brute_force():
    rng = np.random.default_rng(4)
    for _ in range(5):
        starts, goals = rng.uniform(0, 10, (6, 2)), rng.uniform(0, 10, (7, 2))
        np.testing.assert_array_equal(greedy_goal_assignment(starts, goals), brute_force_greedy(starts, goals))
        best = min(permutations(range(7), 6),
                   key=lambda p: sum(np.sum((starts[i] - goals[j]) ** 2) for i, j in enumerate(p)))
        got = optimal_goal_assignment(starts, goals)
        cost = lambda a: sum(np.sum((starts[i] - goals[j]) ** 2) for i, j in enumerate(a))  # noqa: E731
        assert cost(got) == pytest.approx(cost(best)) and len(set(got)) == 6
    with pytest.raises(ValueError):
        greedy_goal_assignment(np.zeros((3, 2)), np.zeros((2, 2)))


def test_plans_are_reproducible_from_the_seed_alone():
    kw = dict(goal=GOAL, obstacles=(BOX, DISC), clearance=0.55, navigation_cells=(48, 48))
    for policy in POLICIES:
        a = baseline_plan(policy, 30, 7, BOUNDS, G0, **kw)
        b = baseline_plan(policy, 30, 7, BOUNDS, G0, **kw)
        c = baseline_plan(policy, 30, 8, BOUNDS, G0, **kw)
        np.testing.assert_array_equal(a.initial_poses, b.initial_poses)
        assert not np.array_equal(a.initial_poses, c.initial_poses)
        if a.goals is not None:
            np.testing.assert_array_equal(a.goals, b.goals)
        assert a.moving == REGISTRY[policy].moves
    sgd = baseline_plan('sgd', 30, 7, BOUNDS, G0, goal=GOAL)
    hungarian = baseline_plan('assignment', 30, 7, BOUNDS, G0, goal=GOAL)
    # same goal samples, different assignment; Hungarian never costs more than greedy
    np.testing.assert_array_equal(np.sort(sgd.goals, axis=0), np.sort(hungarian.goals, axis=0))
    sq = lambda p: ((p.goals - p.initial_poses[:, :2]) ** 2).sum()  # noqa: E731
    assert sq(hungarian) <= sq(sgd)
    driven = baseline_plan('grid', 30, 7, BOUNDS, G0, static_mode='drive')
    placed = baseline_plan('grid', 30, 7, BOUNDS, G0)
    np.testing.assert_array_equal(np.sort(driven.goals, axis=0), np.sort(placed.initial_poses[:, :2], axis=0))
    with pytest.raises(ValueError):
        baseline_plan('sgd', 5, 1, BOUNDS, G0)


def test_initial_poses_and_rng_streams():
    poses = initial_poses(500, G0, 3, BOUNDS)
    assert poses.shape == (500, 3) and np.all((poses[:, 2] > -np.pi) & (poses[:, 2] <= np.pi))
    np.testing.assert_allclose(poses[:, :2].mean(axis=0), [3, 12], atol=0.2)
    assert seeded_rng(1, 'goals').random() != seeded_rng(1, 'initial').random()
    assert seeded_rng(1, 'goals').random() == seeded_rng(1, 'goals').random()


# ---------------------------------------------------------------- navfn: a wall with a gap at the top
WALL_BOUNDS = (0.0, 20.0, 0.0, 10.0)
WALL = SimpleNamespace(points=np.array([[9.0, 0.0], [11.0, 0.0], [11.0, 7.5], [9.0, 7.5]]))
LEFT = as_gmm([{'weight': 1.0, 'mean': [4, 3], 'cov': [[0.5, 0], [0, 0.5]]}])
RIGHT = as_gmm([{'weight': 1.0, 'mean': [16, 3], 'cov': [[0.5, 0], [0, 0.5]]}])


def _around_the_wall(s, g):
    """Length of the shortest path from s (left of the wall) to g (right) over its top corners."""
    a, b = np.array([9.0, 7.5]), np.array([11.0, 7.5])
    return np.linalg.norm(s - a) + 2.0 + np.linalg.norm(b - g)


def test_geodesic_costs_go_round_the_wall():
    nav = NavigationField(WALL_BOUNDS, (80, 40), (WALL,))
    rng = np.random.default_rng(5)
    starts = np.column_stack([rng.uniform(1, 7, 8), rng.uniform(0.5, 6.5, 8)])
    goals = np.column_stack([rng.uniform(13, 19, 5), rng.uniform(0.5, 6.5, 5)])
    cost = nav.cost_matrix(starts, goals)
    exact = np.array([[_around_the_wall(s, g) for g in goals] for s in starts])
    # 0.25 km cells: the mask is exact to half a cell diagonal at the corners, the graph errs ≤ 2.75 %
    assert np.all(np.abs(cost - exact) <= METRIC_ERROR * exact + 0.5)


def test_navfn_assignment_minimises_the_geodesic_cost_and_uses_every_goal_once():
    nav = NavigationField(WALL_BOUNDS, (80, 40), (WALL,))
    rng = np.random.default_rng(6)
    # starts on both sides of the wall, goals too: straight-line and geodesic costs disagree
    starts = np.column_stack([rng.uniform(1, 19, 7), rng.uniform(0.5, 6.5, 7)])
    starts = starts[obstacle_distance(starts, (WALL,))[0] > 0.3]
    goals = np.column_stack([rng.uniform(1, 19, starts.shape[0]), rng.uniform(0.5, 6.5, starts.shape[0])])
    goals = goals[obstacle_distance(goals, (WALL,))[0] > 0.3]
    n = min(len(starts), len(goals))
    starts, goals = starts[:n], goals[:n]
    cost = nav.cost_matrix(starts, goals)
    geo = geodesic_goal_assignment(starts, goals, nav)
    assert sorted(geo) == list(range(n))
    total = lambda a: cost[np.arange(n), a].sum()  # noqa: E731
    best = min(permutations(range(n)), key=lambda p: total(np.array(p)))
    assert total(geo) == pytest.approx(total(np.array(best)))
    assert total(geo) <= total(optimal_goal_assignment(starts, goals)) + 1e-9
    plan = baseline_plan('navfn', 12, 3, WALL_BOUNDS, LEFT, goal=RIGHT, obstacles=(WALL,), navigation_cells=(80, 40))
    sgd = baseline_plan('sgd', 12, 3, WALL_BOUNDS, LEFT, goal=RIGHT, obstacles=(WALL,))
    np.testing.assert_array_equal(np.sort(plan.goals, axis=0), np.sort(sgd.goals, axis=0))   # same samples
    assert len({tuple(g) for g in plan.goals}) == 12


def _wall_run(policy, model, n=6, steps=250, dt=0.1):
    plan = baseline_plan(policy, n, 3, WALL_BOUNDS, LEFT, goal=RIGHT, obstacles=(WALL,), navigation_cells=(80, 40))
    cfg = AgentConfig(model=model, policy=policy, speed=1.0, control_dt=0.02, bandwidth=0.5, bounds=WALL_BOUNDS)
    cores = [AgentCore(i, cfg, plan.initial_poses[i], obstacles=(WALL,), goal=plan.goals[i],
                       navigation=plan.navigation) for i in range(n)]
    sim = SwarmSim(cores, np.random.default_rng(0))
    inside = 0
    for k in range(steps):
        sim.step(k * dt, dt)
        inside += int((obstacle_distance(sim.positions, (WALL,))[0] <= 0).sum())
    return np.linalg.norm(sim.positions - plan.goals, axis=1), inside


@pytest.mark.parametrize('model', ['unicycle', 'single_integrator'])
def test_navfn_robots_reach_goals_behind_a_wall_where_sgd_is_trapped(model):
    """Goals 12 km east, behind a 7.5 km wall with a gap above it: the path over the top is ~16 km,
    25 time units at speed 1 are enough. sgd pulls straight into the wall and stalls there."""
    nav_dist, nav_inside = _wall_run('navfn', model)
    sgd_dist, _ = _wall_run('sgd', model)
    assert nav_dist.max() < 0.2 and nav_inside == 0
    assert sgd_dist.min() > 4.0                       # still west of the wall (it is 2 km thick)


def test_navfn_cores_stepped_together_move_as_each_alone():
    """A host steps its robots in one call: each must still descend its own goal's field."""
    plan = baseline_plan('navfn', 4, 3, WALL_BOUNDS, LEFT, goal=RIGHT, obstacles=(WALL,), navigation_cells=(80, 40))
    cfg = AgentConfig(model='unicycle', policy='navfn', speed=1.0, control_dt=0.02, bounds=WALL_BOUNDS)
    make = lambda i: AgentCore(i, cfg, plan.initial_poses[i], obstacles=(WALL,), goal=plan.goals[i],  # noqa: E731
                               navigation=plan.navigation)
    together = [make(i) for i in (3, 0, 2)]
    alone = [make(i) for i in (3, 0, 2)]
    for k in range(20):
        step_cores(together, k * 0.1, 0.1)
        for c in alone:
            step_cores([c], k * 0.1, 0.1)
    np.testing.assert_allclose([c.pose for c in together], [c.pose for c in alone], atol=1e-12)
    with pytest.raises(ValueError, match='navigation'):
        AgentCore(0, cfg, plan.initial_poses[0], goal=plan.goals[0])
