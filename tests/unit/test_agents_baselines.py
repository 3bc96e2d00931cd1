"""Baselines (DESIGN §5, 8.3): seeded reproducibility, sampling statistics (Monte Carlo), obstacle
clearance, and assignments against brute force."""
from itertools import permutations
from types import SimpleNamespace

import numpy as np
import pytest

from doc_planner.gmm import as_gmm
from doc_agents.baselines import (baseline_plan, greedy_goal_assignment, grid_mixture, initial_poses,
                                  optimal_goal_assignment, random_mixture, sample_density_grid, sample_gmm_in,
                                  sample_uniform, seeded_rng)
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
    with_obstacles = grid_mixture(BOUNDS, 25, (BOX, DISC), 0.55)
    rho = obstacle_distance(with_obstacles.means, (BOX, DISC))[0]
    assert with_obstacles.weights.size < 25 and np.all(rho > 0.55 + 0.8)
    rnd = random_mixture(BOUNDS, 20, np.random.default_rng(3), (BOX, DISC), 0.55)
    assert rnd.means.shape == (20, 2) and obstacle_distance(rnd.means, (BOX, DISC))[0].min() > 0.55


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
    for policy in ('doc', 'sgd', 'assignment', 'uniform', 'grid', 'random'):
        a = baseline_plan(policy, 30, 7, BOUNDS, G0, goal=GOAL, obstacles=(BOX, DISC), clearance=0.55)
        b = baseline_plan(policy, 30, 7, BOUNDS, G0, goal=GOAL, obstacles=(BOX, DISC), clearance=0.55)
        c = baseline_plan(policy, 30, 8, BOUNDS, G0, goal=GOAL, obstacles=(BOX, DISC), clearance=0.55)
        np.testing.assert_array_equal(a.initial_poses, b.initial_poses)
        assert not np.array_equal(a.initial_poses, c.initial_poses)
        if a.goals is not None:
            np.testing.assert_array_equal(a.goals, b.goals)
        assert a.moving == (policy not in ('uniform', 'grid', 'random'))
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
