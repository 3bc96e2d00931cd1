"""The obstacle cell mask: a cell centre on an obstacle's edge is an obstacle cell, also after round-off."""
import numpy as np

from doc_msgs_py.scenario import CircleObstacle, PolygonObstacle
from doc_planner.grid import Grid


def test_cell_centres_on_an_edge_are_masked_as_obstacle():
    # 10 × 10 cells of 1: centres at 0.5, 1.5, ... The square's east edge lies one ulp west of the centres
    # x = 5.5, as round-off put ch7_currents' obstacle edge 1.8e-15 km off a cell centre.
    east = np.nextafter(5.5, 0.0)
    on_edge = Grid(0, 10, 0, 10, 10, 10, obstacles=(PolygonObstacle(np.array([[3.0, 3.0], [east, 3.0],
                                                                                [east, 6.0], [3.0, 6.0]])),))
    mask = on_edge.obstacle_mask()
    assert mask[3:6, 5].all() and not mask[3:6, 6].any()        # the column x = 5.5 lies on the edge
    assert mask[3:6, 3:6].all() and mask.sum() == 9
    inside_only = Grid(0, 10, 0, 10, 10, 10, obstacles=(CircleObstacle(np.array([5.0, 5.0]), 1.2),))
    expected = np.hypot(*np.meshgrid(np.arange(10) + 0.5 - 5.0, np.arange(10) + 0.5 - 5.0)) <= 1.2
    assert (inside_only.obstacle_mask() == expected).all()
