"""ClockGuard: only the next expected tick (or a repetition) moves a node's time."""
import math

import pytest

from doc_msgs_py.clock_guard import ClockGuard

TICK, HORIZON = 30.0, 3600.0


def feed(guard, times):
    return [guard.check(t) for t in times]


def test_lockstep_accepts_the_tick_sequence_with_repetitions_of_zero():
    g = ClockGuard(TICK, HORIZON)
    got = feed(g, [0.0, 0.0, 0.0, 30.0, 30.0, 60.0, 90.0])
    assert got == ['repeat'] * 3 + ['advance', 'repeat', 'advance', 'advance']
    assert g.now == 90.0 and g.rejected_total == 0


def test_far_future_backwards_and_off_grid_are_rejected_and_do_not_move_time():
    g = ClockGuard(TICK, HORIZON)
    feed(g, [0.0, 30.0, 60.0])
    assert g.check(2.0 ** 31 - 1) == 'rejected:beyond_horizon'
    assert g.check(30.0) == 'rejected:backwards'
    assert g.check(75.0) == 'rejected:off_grid'
    assert g.check(120.0) == 'rejected:too_far_ahead'       # skips 90
    assert g.check(math.nan) == 'rejected:invalid'
    assert g.check(-30.0) == 'rejected:invalid'
    assert g.now == 60.0
    assert g.check(90.0) == 'advance'                         # the real clock goes on
    assert dict(g.rejected) == {'beyond_horizon': 1, 'backwards': 1, 'off_grid': 1, 'too_far_ahead': 1,
                                'invalid': 2}


def test_beyond_horizon_is_rejected_even_for_a_node_that_heard_nothing_yet():
    g = ClockGuard(TICK, HORIZON)
    assert g.check(HORIZON + 2 * TICK) == 'rejected:beyond_horizon'
    assert g.check(HORIZON) == 'advance'                      # late joiner: first valid time
    assert g.check(HORIZON + TICK) == 'advance'                # one tick of slack at the end


def test_a_late_joiner_takes_the_first_time_but_only_before_it_heard_anything():
    g = ClockGuard(TICK, HORIZON)
    assert g.check(600.0) == 'advance' and g.now == 600.0
    h = ClockGuard(TICK, HORIZON)
    assert h.check(0.0) == 'repeat'
    assert h.check(600.0) == 'rejected:too_far_ahead' and h.now == 0.0


def test_free_mode_accepts_forward_steps_up_to_the_bound():
    g = ClockGuard(TICK, HORIZON, mode='free', max_step_ticks=10)
    feed(g, [0.0])
    assert g.check(45.0) == 'advance'                         # off the grid is fine in free mode
    assert g.check(45.0 + 10 * TICK) == 'advance'
    assert g.check(g.now + 10 * TICK + 1.0) == 'rejected:too_far_ahead'
    assert g.check(100.0) == 'rejected:backwards'


def test_resync_after_a_run_of_consecutive_ticks_but_never_after_one_rogue_message():
    g = ClockGuard(TICK, HORIZON, resync_after=3)
    feed(g, [0.0, 30.0])
    # lost 60..180 (queue overflow): the real clock's stream 210, 240, 270 re-syncs at 270
    assert feed(g, [210.0, 240.0, 270.0]) == ['rejected:too_far_ahead'] * 2 + ['advance']
    assert g.now == 270.0 and g.check(300.0) == 'advance'
    # isolated rogue messages, however many, never form a one-tick-apart run
    for t in (900.0, 1500.0, 960.0, 2400.0, 930.0):
        assert g.check(t) == 'rejected:too_far_ahead'
    assert g.now == 300.0
    # and time never re-syncs backwards
    assert feed(g, [0.0, 30.0, 60.0, 90.0]) == ['rejected:backwards'] * 4


def test_bad_settings_are_refused():
    with pytest.raises(ValueError):
        ClockGuard(TICK, HORIZON, mode='wall')
    with pytest.raises(ValueError):
        ClockGuard(0.0, HORIZON)
