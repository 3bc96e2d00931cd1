"""SwarmScorer (the monitor's pure core): ℘̂ lives on the free cells, like the planner's ℘."""
import numpy as np
import pytest

from doc_planner.obstacles import obstacle_distance
from doc_planner.scenario_files import load_named_scenario
from doc_planner.scoring import SwarmScorer


def test_kde_mass_leaking_into_obstacles_is_not_scored():
    scenario = load_named_scenario('ch8_coverage_obstacles')
    scorer = SwarmScorer(scenario)
    grid = scorer.grid
    # Sensors 0.3 km outside the first obstacle: their kernels (h = bandwidth) overlap it.
    obstacle = scorer.obstacles[0]
    free = grid.centres()[~grid.obstacle_mask().ravel()]
    rho, _ = obstacle_distance(free, (obstacle,))
    near = free[np.argsort(np.abs(rho - 0.3))[:20]]
    p, raw = scorer.density(near)
    mask = grid.obstacle_mask()
    assert raw[mask].sum() > 0.05 * raw.sum()                      # the raw KDE does leak in
    assert np.all(p[mask] == 0.0)
    assert grid.integrate(p) == pytest.approx(1.0, abs=1e-12)
    n = near.shape[0]
    out = scorer.tick(0.0, near * 1000.0, np.zeros(n), np.zeros(n))
    assert out['obstacle_violations'] == 0.0
    assert np.isfinite(out['lagrangian'])
