"""An agent process is light: importing the agent nodes pulls in no plotting library and no optimiser;
the polygon inside test that replaced matplotlib's agrees with it."""
import json
import subprocess
import sys

import numpy as np

from doc_planner.obstacles import inside_obstacles
from doc_msgs_py.scenario import PolygonObstacle


def test_agent_node_modules_import_no_matplotlib_or_optimiser():
    code = ('import sys, json, doc_agents.agent_node, doc_agents.host_node, doc_agents.sim_clock_node; '
            'print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] == "matplotlib" '
            'or m.startswith("scipy.optimize"))))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120, check=True)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == []


def test_polygon_inside_agrees_with_matplotlib():
    from matplotlib.path import Path                    # the reference, in the test only
    rng = np.random.default_rng(3)
    for _ in range(20):                                  # random star-shaped (often non-convex) polygons
        angles = np.sort(rng.uniform(0, 2 * np.pi, rng.integers(3, 12)))
        radii = rng.uniform(0.3, 1.0, angles.size)
        vertices = np.c_[radii * np.cos(angles), radii * np.sin(angles)] + rng.normal(0, 0.1, 2)
        points = rng.uniform(-1.2, 1.2, (2000, 2))
        expected = Path(vertices).contains_points(points)
        got = inside_obstacles(points, [PolygonObstacle(vertices)])
        assert (got == expected).mean() > 0.999           # only points within round-off of an edge may differ
