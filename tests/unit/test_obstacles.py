"""ρ(x) (5.4) of a mixed obstacle set against an independent computation: the distance to densely
sampled boundary points, the sign from matplotlib's point-in-path test, ∇ρ by finite differences."""
import numpy as np
import pytest

from doc_planner.obstacles import ObstacleSet, obstacle_distance
from doc_msgs_py.scenario import CircleObstacle, PolygonObstacle


def _random_set(rng):
    """Star-shaped (often non-convex) polygons and circles, in a random order, some overlapping."""
    obstacles = []
    for _ in range(rng.integers(2, 6)):
        centre = rng.uniform(-3, 3, 2)
        if rng.random() < 0.35:
            obstacles.append(CircleObstacle(centre, float(rng.uniform(0.2, 1.0))))
            continue
        angles = np.sort(rng.uniform(0, 2 * np.pi, rng.integers(3, 10)))
        radii = rng.uniform(0.3, 1.2, angles.size)
        obstacles.append(PolygonObstacle(np.c_[radii * np.cos(angles), radii * np.sin(angles)] + centre))
    return obstacles


def _reference(points, obstacles, samples=4000):
    from matplotlib.path import Path                    # the reference, in the test only
    best = np.full(len(points), np.inf)
    for o in obstacles:
        if hasattr(o, 'radius'):
            d = np.linalg.norm(points - o.center, axis=1) - o.radius
        else:
            v = np.asarray(o.points, float)
            w = np.roll(v, -1, axis=0)
            s = np.linspace(0, 1, samples // len(v), endpoint=False)[:, None, None]
            boundary = (v + s * (w - v)).reshape(-1, 2)
            d = np.min(np.linalg.norm(points[:, None] - boundary[None], axis=2), axis=1)
            d = np.where(Path(v).contains_points(points), -d, d)
        best = np.minimum(best, d)
    return best


@pytest.mark.parametrize('seed', range(6))
def test_signed_distance_and_gradient_of_a_mixed_set(seed):
    rng = np.random.default_rng(seed)
    obstacles = _random_set(rng)
    points = rng.uniform(-5, 5, (400, 2))
    rho, grad = obstacle_distance(points, obstacles)
    perimeter = 2 * np.pi * 1.2
    assert np.allclose(rho, _reference(points, obstacles), atol=perimeter / 4000 * 2)  # sampling resolution
    assert np.allclose(np.linalg.norm(grad, axis=1), 1.0)
    h = 1e-6
    fd = np.column_stack([(obstacle_distance(points + [h, 0], obstacles)[0] - obstacle_distance(points - [h, 0], obstacles)[0]),
                          (obstacle_distance(points + [0, h], obstacles)[0] - obstacle_distance(points - [0, h], obstacles)[0])]) / (2 * h)
    smooth = np.linalg.norm(fd, axis=1) > 0.999          # away from ridges where the nearest feature switches
    assert smooth.mean() > 0.9
    assert np.allclose(fd[smooth], grad[smooth], atol=1e-4)
    packed = ObstacleSet(obstacles)                      # packed once, as the agents hold it
    assert packed == tuple(obstacles) and ObstacleSet(packed) is packed
    assert all(np.array_equal(a, b) for a, b in zip(obstacle_distance(points, packed), (rho, grad)))


def test_no_obstacles_is_infinitely_far():
    rho, grad = obstacle_distance(np.zeros((3, 2)), ())
    assert np.all(rho == np.inf) and np.all(grad == 0.0)


def test_circles_only_and_polygons_only():
    points = np.array([[0.0, 0.0], [3.0, 0.0], [0.5, 0.5]])
    rho, grad = obstacle_distance(points, [CircleObstacle(np.array([0.0, 0.0]), 1.0)])
    assert np.allclose(rho, [-1.0, 2.0, np.sqrt(0.5) - 1.0]) and np.allclose(grad[1], [1.0, 0.0])
    square = PolygonObstacle(np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]]))
    rho, grad = obstacle_distance(points, [square])
    assert np.allclose(rho, [-1.0, 2.0, -0.5]) and np.allclose(grad[1], [1.0, 0.0])


@pytest.mark.parametrize('seed', range(4))
def test_within_is_exact_where_rho_is_within_and_infinite_beyond(seed):
    rng = np.random.default_rng(10 + seed)
    obstacles = _random_set(rng)
    points = rng.uniform(-6, 6, (2000, 2))
    rho, grad = obstacle_distance(points, obstacles)
    near_rho, near_grad = obstacle_distance(points, obstacles, within=0.8)
    needed = rho <= 0.8
    assert needed.any() and (~needed).any()
    assert np.array_equal(near_rho[needed], rho[needed]) and np.array_equal(near_grad[needed], grad[needed])
    skipped = np.isinf(near_rho)
    assert np.all(rho[skipped] > 0.8) and np.all(near_grad[skipped] == 0.0)
    assert np.array_equal(near_rho[~skipped], rho[~skipped])     # computed exactly wherever not skipped
