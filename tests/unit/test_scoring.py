"""SwarmScorer (the monitor's pure core): ℘̂ lives on the free cells, like the planner's ℘."""
import numpy as np
import pytest

from doc_planner.currents import current_velocity
from doc_planner.obstacles import obstacle_distance
from doc_msgs_py.scenario_files import load_named_scenario
from doc_swarm.scoring import SwarmScorer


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
    out = scorer.tick(0.0, near * 1000.0, np.zeros((n, 2)))
    assert out['obstacle_violations'] == 0.0
    assert np.isfinite(out['lagrangian'])


def test_robots_absent_at_a_tick_detect_nothing_they_did_not_pass():
    """Targets start near (2, 2)-(3, 4) km and head north-east: sensors parked south-west of W at
    (-3, -3) km detect nothing. Two of them are not heard at t = 0; a stand-in position for them
    (the old 1e9 km) was interpolated across W on the way to (-3, -3) and "detected" tracks."""
    scenario = load_named_scenario('ch8_coverage')
    scorer = SwarmScorer(scenario)
    parked = np.array([[-3000.0, -3000.0], [-3010.0, -3000.0]])
    first = np.full_like(parked, np.nan)
    for t, xy in ((0.0, first), (180.0, parked), (54_000.0, parked)):
        scorer.history_t.append(t)
        scorer.history_xy.append(xy)
    assert scorer.track_detections(np.random.default_rng(0)) == (0, 1000)


def _energy_at_start(scorer, positions_m, velocity_ms):
    scorer.tick(0.0, positions_m, velocity_ms)
    return scorer.frame_lagrangian[0][1]['energy']


def _robots_north_of_the_eddy():
    scenario = load_named_scenario('ch7_currents')
    rng = np.random.default_rng(3)
    positions = np.column_stack([rng.uniform(15e3, 18e3, 30), rng.uniform(10e3, 12e3, 30)])
    flow = current_velocity(positions, scenario.currents)
    assert np.linalg.norm(flow, axis=1).min() > 0.02                      # the current is felt there
    return scenario, positions, flow


def test_robots_drifting_with_the_current_use_no_energy():
    """ch7_currents: the planner's u is the velocity relative to the flow (7.8), so robots carried
    by the current use no control (scoring the velocity over ground would charge them)."""
    scenario, positions, flow = _robots_north_of_the_eddy()
    assert _energy_at_start(SwarmScorer(scenario), positions, flow) == pytest.approx(0.0, abs=1e-12)


def test_robots_holding_station_against_the_current_use_energy():
    """Holding station is u = −ν(x) (scoring the velocity over ground would charge nothing). The
    term ∫℘̂ ûᵀRû dx is quadratic in û: moving over ground at 3ν (u = +2ν) costs four times as much."""
    scenario, positions, flow = _robots_north_of_the_eddy()
    holding = _energy_at_start(SwarmScorer(scenario), positions, np.zeros_like(flow))
    assert holding > 0.0
    assert _energy_at_start(SwarmScorer(scenario), positions, 3.0 * flow) == pytest.approx(4.0 * holding, rel=1e-9)


def test_robots_trapped_far_from_the_goal_mass():
    """ch7_currents: g = N((16.5, 7) km, I km²) exceeds 1 % of its peak within √(2 ln 100) = 3.03 km
    of its mean; a robot is trapped beyond 2 kernel widths (2 × 0.6 km) of those cells. Cell centres
    (0.571 km apart) lie at most 0.41 km inside that disc's edge, so 0.5 km beyond the edge is
    within reach and 2 km beyond is not."""
    scenario = load_named_scenario('ch7_currents')
    scorer = SwarmScorer(scenario)
    edge = np.sqrt(2.0 * np.log(100.0))
    km = np.array([[16.5, 7.0],                       # at the mean
                   [16.5, 7.0 + edge + 0.5],          # just outside the 1 % disc: not trapped
                   [16.5, 7.0 + edge + 2.0],          # 2 km beyond it: trapped
                   [10.9, 7.0],                       # 0.6 km west of the right obstacle (issue 12): trapped
                   [3.5, 9.0],                        # still at the start: trapped
                   [np.nan, np.nan]])                 # not heard: not counted
    out = scorer.tick(0.0, km * 1000.0, np.zeros((6, 2)))
    assert out['robots_trapped'] == 3.0
    assert scorer.trapped_summary() == {'robots_trapped': 3, 'robots_trapped_fraction': pytest.approx(3 / 5)}
    assert scorer.trapped_radius == pytest.approx(1.2)


def test_trapped_is_distance_to_the_nearest_goal_cell():
    from doc_swarm.scoring import goal_mass_cells, trapped_robots
    centres = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]])
    mass = goal_mass_cells(centres, np.array([[1.0, 0.005, 0.5]]))    # 0.005 < 1 % of the peak
    np.testing.assert_array_equal(mass, [[0.0, 0.0], [5.0, 0.0]])
    pts = np.array([[1.9, 0.0], [2.1, 0.0], [3.5, 0.0], [5.0, 2.5], [np.nan, 0.0]])
    np.testing.assert_array_equal(trapped_robots(pts, mass, 2.0), [False, True, False, True, False])


def test_no_trapped_metric_without_a_goal_density():
    scorer = SwarmScorer(load_named_scenario('ch8_coverage'))
    scorer.history_xy.append(np.array([[1000.0, 1000.0]]))
    assert scorer.trapped_summary() == {'robots_trapped': None, 'robots_trapped_fraction': None}


def test_coverage_is_reported_when_its_cost_weight_is_zero():
    """P_s (8.14) is what the sensors achieve, whatever the planner weighed it with: the same sensors
    score the same coverage with weights.coverage 1 and 0 (it was recovered as cost / weight: 0 / 0)."""
    import dataclasses
    base = load_named_scenario('ch8_coverage')
    unweighted = dataclasses.replace(base, objective=dataclasses.replace(
        base.objective, weights=dict(base.objective.weights, coverage=0.0)))
    rng = np.random.default_rng(0)
    near_targets = rng.normal([2500.0, 3000.0], 800.0, (100, 2))     # where the targets start (km 2-3, 2-4)
    far = rng.normal([14000.0, 14000.0], 300.0, (100, 2))
    values = {}
    for name, scenario in (('weighted', base), ('unweighted', unweighted)):
        for where, xy in (('near', near_targets), ('far', far)):
            scorer = SwarmScorer(scenario)
            values[name, where] = scorer.tick(0.0, xy, np.zeros_like(xy))['coverage']
            assert scorer.coverage_mean() == values[name, where]
    assert values['weighted', 'near'] == pytest.approx(values['unweighted', 'near'], rel=1e-12)
    assert values['weighted', 'near'] > 0.3 and values['weighted', 'far'] < 0.05
