"""Closed-loop replanning (doc_planner.replan): the trigger rule, the remaining-horizon problem (the
scenario's own problem cut at t: its cost of the old plan's tail equals the old plan's tail cost),
the splice, and a replan from a displaced density that ends nearer the goal than the old control."""
import numpy as np
import pytest

from doc_msgs_py.scenario import parse_scenario
from doc_planner import replan as rp
from doc_planner.costs import KLTerm, kl_divergence
from doc_planner.planning import build_problem, scale_scenario, solve_scenario
from doc_planner.problem import total_cost

TIMES = np.linspace(0.0, 8.0, 17)       # 16 intervals of 0.5


def small(kind='navigation', max_iter=25):
    base = {
        'name': 'small_' + kind, 'units': {'length': 'km', 'time': 'h'},
        'workspace': {'x': [0, 8], 'y': [0, 8]}, 'grid': {'nx': 12, 'ny': 12},
        'time': {'horizon': 8.0, 'plan_dt': 0.5, 'control_dt': 0.001, 'tick': 0.05},
        'agents': {'count': 10, 'model': 'unicycle', 'speed': 1.0, 'max_turn_rate': 0.52, 'noise_sigma': 0.0,
                   'comm_radius': 3.0, 'kde_bandwidth': 0.6, 'lookahead': 0.05},
        'initial': {'gmm': [{'weight': 1.0, 'mean': [2.0, 2.0], 'cov': [[0.4, 0], [0, 0.4]]}]},
        'planner': {'method': 'indirect', 'basis': 4, 'max_iter': max_iter}, 'seed': 1}
    if kind == 'navigation':
        base['goal'] = {'gmm': [{'weight': 1.0, 'mean': [6.0, 6.0], 'cov': [[0.4, 0], [0, 0.4]]}]}
        base['objective'] = {'type': 'navigation', 'weights': {'kl': 20.0, 'obstacle': 0.1, 'energy': 1.0}}
        base['obstacles'] = [{'type': 'circle', 'center': [4.0, 4.0], 'radius': 0.8}]
    else:
        base['objective'] = {'type': 'coverage', 'weights': {'coverage': 1.0, 'energy': 0.1},
                             'coverage': {'k': 2, 'sensor_range': 0.5,
                                          'target': {'gmm': [{'weight': 1.0, 'mean': [3.0, 3.0],
                                                              'cov': [[0.3, 0], [0, 0.3]]}]},
                                          'heading': {'intervals': [[0.0, 0.52]]}, 'target_speed': 0.3}}
    return parse_scenario(base)


def test_trigger_rule():
    rule = rp.ReplanRule(kl_threshold=2.0)
    assert rp.replan_reason(3.0, 1.0, 10, 10, TIMES, None, rule) is None
    assert rp.replan_reason(3.0, 2.5, 10, 10, TIMES, None, rule) == 'kl'
    assert rp.replan_reason(3.0, 0.1, 8, 10, TIMES, None, rule) == 'robots_lost'
    # not within one plan interval (the default gap) of the last replan; then again
    assert rp.replan_reason(3.0, 9.0, 8, 10, TIMES, 2.6, rule) is None
    assert rp.replan_reason(3.1, 9.0, 8, 10, TIMES, 2.6, rule) == 'robots_lost'
    assert rp.replan_reason(3.0, 9.0, 10, 10, TIMES, 2.9, rp.ReplanRule(2.0, min_gap=0.05)) == 'kl'
    # nothing left to plan in the last interval
    assert rp.replan_reason(7.6, 9.0, 8, 10, TIMES, None, rule) is None


def test_remaining_times():
    np.testing.assert_allclose(rp.remaining_times(TIMES, 4.0), TIMES[8:])
    np.testing.assert_allclose(rp.remaining_times(TIMES, 4.1), np.r_[4.1, TIMES[9:]])
    # 4.3 is 0.2 (< half an interval) before 4.5: that frame is merged into the first interval
    np.testing.assert_allclose(rp.remaining_times(TIMES, 4.3), np.r_[4.3, TIMES[10:]])
    with pytest.raises(ValueError):
        rp.remaining_times(TIMES, 7.9)


@pytest.mark.parametrize('kind', ['navigation', 'coverage'])
def test_remaining_problem_is_the_scenarios_problem_cut_at_t(kind):
    """The remaining problem from the plan's own frame k, charged with the plan's own frames and
    controls from k on, costs exactly the plan's J over frames k+1..K (right-end rule), and counts
    the survivors where N enters (coverage's binomial sensors)."""
    s = small(kind)
    scaled = scale_scenario(s)
    full = build_problem(s, scaled)
    rng = np.random.default_rng(0)
    K = full.n_intervals
    density = np.stack([scaled.initial_density] * (K + 1))
    # an arbitrary feasible-looking sequence: frames of the FV under a random smooth control
    velocity = 0.5 * np.tanh(rng.normal(size=(K, 2) + scaled.grid.shape))
    sub = full.fv_substeps()
    for j in range(K):
        density[j + 1] = full.fv_interval(j, density[j], velocity[j], sub)
    _, _, lag = total_cost(full, density, velocity)
    k = 3
    survivors, rest = rp.remaining_problem(s, scaled, float(full.times[k]), density[k], s.agents.count)
    np.testing.assert_allclose(rest.times, full.times[k:])
    np.testing.assert_allclose(rest.initial_density, density[k] / scaled.grid.integrate(density[k]))
    J_rest, _, _ = total_cost(rest, density[k:], velocity[k:])
    tail = float(np.dot(np.diff(full.times)[k:], lag[k + 1:]))
    assert J_rest == pytest.approx(tail, rel=1e-9, abs=1e-12)
    fewer, _ = rp.remaining_problem(s, scaled, float(full.times[k]), density[k], 7)
    assert fewer.agents.count == 7
    if kind == 'coverage':
        term = next(t for t in build_problem(fewer, scaled).terms if t.name == 'coverage')
        assert term.coverage.n_sensors == 7


def test_estimate_is_cleaned():
    s = small()
    scaled = scale_scenario(s)
    p = np.ones(scaled.grid.shape) * 5.0          # mass everywhere, obstacle cells included
    _, rest = rp.remaining_problem(s, scaled, 1.0, p, 10)
    assert rest.initial_density[scaled.grid.obstacle_mask()].max() == 0.0
    assert scaled.grid.integrate(rest.initial_density) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        rp.remaining_problem(s, scaled, 1.0, p, 0)


def test_plan_kl_matches_the_definition():
    s = small()
    grid = scale_scenario(s).grid
    a = np.random.default_rng(1).random(grid.shape)
    b = np.random.default_rng(2).random(grid.shape) * 3
    a /= a.sum() * grid.cell_area
    pb = b / (b.sum() * grid.cell_area)
    eps = 1e-20 * pb.max()
    expected = float((a * np.log2((a + eps) / (pb + eps))).sum() * grid.cell_area)
    assert rp.plan_kl(a, b, grid.cell_area) == pytest.approx(expected, rel=1e-12)
    assert rp.plan_kl(a, a, grid.cell_area) == pytest.approx(0.0, abs=1e-12)


def test_replan_from_a_displaced_swarm_beats_the_old_control():
    """Half-way, the swarm is 2 km off its plan. Following the old control from there ends farther
    from g than the replanned plan; the splice keeps the old frames before t and is SI."""
    s = small()
    arrays, _ = solve_scenario(s)
    scaled = scale_scenario(s)
    L, T = scaled.L, scaled.T
    k = 4
    t_si = float(arrays['t'][k])
    # the plan's frame k shifted 2 km to the left (cells with the obstacle stay empty)
    shifted = np.roll(arrays['density'][k], -3, axis=1)
    shifted[:, -3:] = 0.0
    shifted[scaled.grid.obstacle_mask()] = 0.0
    shifted /= shifted.sum() * scaled.grid.cell_area * L ** 2
    new, summary = rp.replan(s, arrays, t_si, shifted, s.agents.count, 'indirect')
    assert new['density'].shape == arrays['density'].shape and new['velocity'].shape == arrays['velocity'].shape
    np.testing.assert_array_equal(new['density'][:k], arrays['density'][:k])
    assert np.allclose(new['density'][k] * scaled.grid.cell_area * L ** 2, shifted * scaled.grid.cell_area * L ** 2)
    assert summary['planned_agents'] == s.agents.count and summary['replanned_at_s'] == t_si
    # the old control from the displaced density, by the scheme (6.4), costed on the remaining problem
    _, rest = rp.remaining_problem(s, scaled, t_si / T, shifted * L ** 2, s.agents.count)
    sub = rest.fv_substeps()
    frames = [rest.initial_density]
    for j in range(rest.n_intervals):
        frames.append(rest.fv_interval(j, frames[-1], arrays['velocity'][k + j] * T / L, sub))
    J_old, _, _ = total_cost(rest, np.stack(frames), arrays['velocity'][k:] * T / L)
    assert summary['J_remaining'] < J_old, (summary['J_remaining'], J_old)
    goal = KLTerm(scaled.goal_density, scaled.grid.cell_area)
    kl = lambda q: float(kl_divergence(q, goal.g, scaled.grid.cell_area, goal.floor))  # noqa: E731
    assert kl(new['density'][-1] * L ** 2) < kl(frames[-1]), (kl(new['density'][-1] * L ** 2), kl(frames[-1]))
