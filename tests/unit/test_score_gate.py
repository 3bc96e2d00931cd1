"""The monitor's scoring rules without ROS (doc_swarm.score_gate): roster wait, readiness, robots lost
by the clock and by wall time, and a lost robot coming back."""
from doc_swarm.score_gate import ScoreGate

TICK = 180.0


def gate(**kw):
    return ScoreGate(tick=TICK, expected=kw.pop('expected', 3), roster_timeout=kw.pop('roster_timeout', 10.0),
                     stale_timeout=kw.pop('stale_timeout', 5.0), **kw)


def states(*reports):
    """has_state_at for a fixed set of (robot, stamp) reports."""
    have = set(reports)
    return lambda key, t: (key, t) in have


def test_roster_wait_ends_with_every_robot_or_the_timeout():
    g = gate()
    assert g.waiting_for_roster(False, 0.0)            # no clock yet: wait
    g.clock_seen(100.0)
    g.heard('a', 0.0), g.heard('b', 0.0)
    assert g.waiting_for_roster(False, 105.0)          # 2 of 3, 5 s of 10
    assert not g.waiting_for_roster(False, 110.5)      # timed out
    g.heard('c', 0.0)
    assert not g.waiting_for_roster(False, 101.0)      # all three
    assert not gate().waiting_for_roster(True, 0.0)    # once scoring started, never again


def test_ready_needs_every_live_robot_at_t_or_later():
    g = gate()
    for k in 'abc':
        g.heard(k, 0.0)
    g.heard('a', TICK), g.heard('b', 2 * TICK)         # b is ahead (reported t and more)
    has = states(('a', TICK), ('b', TICK), ('b', 2 * TICK))
    assert not g.ready(TICK, has)                      # c has nothing for t
    g.heard('c', TICK)
    assert g.ready(TICK, states(('a', TICK), ('b', TICK), ('c', TICK)))
    assert not gate().ready(0.0, states())              # nobody heard: nothing to score


def test_lost_by_the_clock_two_ticks_past_t_only():
    g = gate()
    for k in 'ab':
        g.heard(k, 0.0)
    g.heard('a', TICK)
    assert g.lose_behind_clock(TICK, latest_clock=2 * TICK) == []        # one tick past: may still come
    assert g.lose_behind_clock(TICK, latest_clock=3 * TICK) == ['b']
    assert g.live() == ['a'] and g.ready(TICK, states(('a', TICK)))
    g.heard('b', 3 * TICK)                                                # it reports again: live
    assert g.live() == ['a', 'b'] and 'b' not in g.lost


def test_lost_by_wall_time_on_the_tick_waited_on():
    g = gate(stale_timeout=5.0)
    for k in 'ab':
        g.heard(k, 0.0)
    g.heard('a', TICK)
    has = states(('a', TICK))
    assert g.lose_stale(TICK, has, 100.0) == []        # starts the wait
    assert g.lose_stale(TICK, has, 104.0) == []
    assert g.lose_stale(TICK, has, 105.5) == ['b']
    assert g.lose_stale(2 * TICK, has, 106.0) == []    # a new tick waited on restarts the wait
    assert g.lose_stale(None, has, 200.0) == [] and g.waiting_since is None
