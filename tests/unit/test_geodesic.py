"""Geodesic distance on the 16-neighbour grid graph, against Euclidean geometry."""
import numpy as np
import pytest

from doc_planner.geodesic import METRIC_ERROR, geodesic_distance, metric_error


def _centres(ny, nx, dx, dy):
    yy, xx = np.mgrid[0:ny, 0:nx]
    return xx * dx, yy * dy


@pytest.mark.parametrize('dx, dy', [(1.0, 1.0), (0.5, 0.8)])
def test_open_space_is_euclidean_within_the_stated_error(dx, dy):
    ny, nx = 61, 71
    free = np.ones((ny, nx), bool)
    src = np.zeros_like(free)
    src[30, 20] = True
    d = geodesic_distance(free, dx, dy, src)
    x, y = _centres(ny, nx, dx, dy)
    e = np.hypot(x - 20 * dx, y - 30 * dy)
    ratio = d[e > 0] / e[e > 0]
    assert d[30, 20] == 0.0
    assert ratio.min() >= 1.0 - 1e-12                 # never shorter than the straight line
    assert ratio.max() <= 1.0 + metric_error(dx, dy) + 1e-12  # and at most that much longer
    if dx == dy:
        assert metric_error(dx, dy) == pytest.approx(1 / np.cos(np.arctan(0.5) / 2) - 1)
        assert ratio.max() > 1.0 + 0.9 * METRIC_ERROR  # the bound is tight, not loose
        assert abs(ratio.mean() - 1.0) < 0.02


def test_several_sources_take_the_nearest():
    free = np.ones((20, 40), bool)
    src = np.zeros_like(free)
    src[10, 5] = src[10, 35] = True
    d = geodesic_distance(free, 1.0, 1.0, src)
    assert d[10, 10] == pytest.approx(5.0)
    assert d[10, 30] == pytest.approx(5.0)
    assert d[10, 20] == pytest.approx(15.0)


def test_wall_with_a_gap_goes_round_the_gap_corner():
    # Wall in column x = 20 for rows y = 0..29; the gap is y >= 30. Source (10, 8), target (31, 5).
    ny, nx = 45, 41
    free = np.ones((ny, nx), bool)
    free[:30, 20] = False
    src = np.zeros_like(free)
    src[8, 10] = True
    d = geodesic_distance(free, 1.0, 1.0, src)
    # Every free path crosses x = 20 at y >= 30 (edges may not clip a blocked cell), so the shortest
    # continuous path bends at (20, 30); the grid path is at most METRIC_ERROR longer per leg.
    via_corner = np.hypot(20 - 10, 30 - 8) + np.hypot(31 - 20, 30 - 5)
    assert via_corner <= d[5, 31] <= via_corner * (1 + METRIC_ERROR) + 1.0
    assert d[5, 31] > 1.5 * np.hypot(31 - 10, 5 - 8)  # far longer than straight through the wall


def test_diagonal_gaps_between_blocked_cells_are_closed():
    free = np.ones((10, 10), bool)
    free[4, 4] = free[5, 5] = False                   # touching at a corner
    src = np.zeros_like(free)
    src[5, 4] = True
    d = geodesic_distance(free, 1.0, 1.0, src)
    assert d[4, 5] > np.sqrt(2) + 1e-9                # the diagonal between the two is not an edge
    # nor any step touching a blocked cell: round (5, 5) by 4 unit steps via (6, 4), (6, 6), (4, 6)
    assert d[4, 5] == pytest.approx(6.0)


def test_enclosed_cells_and_blocked_cells_are_unreachable():
    free = np.ones((20, 20), bool)
    free[5:15, 5] = free[5:15, 14] = free[5, 5:15] = free[14, 5:15] = False   # a closed box
    src = np.zeros_like(free)
    src[1, 1] = True
    d = geodesic_distance(free, 1.0, 1.0, src)
    assert np.isinf(d[6:14, 6:14]).all()
    assert np.isinf(d[~free]).all()
    assert np.isfinite(d[0, :]).all() and np.isfinite(d[19, :]).all()
    assert np.isinf(geodesic_distance(free, 1.0, 1.0, np.zeros_like(free))).all()


def test_source_offset_gives_sub_cell_accuracy_near_a_point():
    free = np.ones((30, 30), bool)
    goal = np.array([12.3, 17.8])                     # (x, y), between centres
    x, y = _centres(30, 30, 1.0, 1.0)
    e = np.hypot(x - goal[0], y - goal[1])
    near = e < 2.0
    d = geodesic_distance(free, 1.0, 1.0, near, source_offset=e)
    np.testing.assert_allclose(d[near], e[near])
    assert (d >= e - 1e-12).all()
    assert (d - e <= METRIC_ERROR * e + 0.05).all()   # a 2-leg path: goal → source centre → cell


def test_point_fields_batch_equals_one_point_at_a_time():
    from doc_planner.geodesic import point_distance_fields
    free = np.ones((25, 30), bool)
    free[:18, 14] = False                             # a wall with a gap above it
    x, y = np.arange(30) + 0.5, np.arange(25) + 0.5
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(0, 13, 5), rng.uniform(0, 25, 5)])
    batch = point_distance_fields(free, x, y, points, chunk=2)   # chunks of 2, 2, 1: super-sources do not mix
    xx, yy = np.meshgrid(x, y)
    for k, (px, py) in enumerate(points):
        e = np.hypot(xx - px, yy - py)
        one = geodesic_distance(free, 1.0, 1.0, e <= 1.5, source_offset=e)
        np.testing.assert_allclose(batch[k], one)
        assert (batch[k][free & (xx < 14)] >= e[free & (xx < 14)] - 1e-12).all()   # same side: ≥ straight
