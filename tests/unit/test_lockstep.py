"""The sim_clock's lockstep barrier: waits for live agents, marks silent ones stale, revives them."""
from doc_agents.lockstep import LockstepBarrier


def test_waits_for_every_live_agent_then_advances():
    b = LockstepBarrier(tick=10.0, horizon=30.0, stale_timeout=5.0)
    b.report('a', 0.0), b.report('b', 0.0)
    assert b.try_advance(wall_now=0.0) and b.now == 10.0
    b.report('a', 10.0)
    assert b.waiting_for() == ['b'] and not b.try_advance(wall_now=1.0)
    b.report('b', 10.0)
    assert b.try_advance(wall_now=1.5) and b.now == 20.0


def test_silent_agent_goes_stale_and_comes_back():
    b = LockstepBarrier(tick=1.0, horizon=10.0, stale_timeout=2.0)
    b.report('a', 0.0), b.report('b', 0.0)
    b.try_advance(0.0)
    b.report('a', 1.0)
    assert not b.try_advance(1.9)                 # b still within its timeout
    assert b.try_advance(2.0) and b.stale == {'b'}
    b.report('a', 2.0)
    assert b.try_advance(2.1)                     # b is not waited for any more
    b.report('b', 3.0)                            # b reports the current tick: live again
    assert b.stale == set()
    assert b.waiting_for() == ['a']


def test_stops_at_horizon_and_start_condition():
    b = LockstepBarrier(tick=5.0, horizon=10.0, stale_timeout=1.0, expected_agents=2, start_timeout=30.0)
    b.report('a', 0.0)
    assert not b.ready_to_start(wall_elapsed=1.0)
    assert b.ready_to_start(wall_elapsed=30.0)
    b.report('b', 0.0)
    assert b.ready_to_start(wall_elapsed=1.0)
    for t in (0.0, 5.0):
        b.report('a', t), b.report('b', t)
        assert b.try_advance(t)
    b.report('a', 10.0), b.report('b', 10.0)
    assert b.finished and not b.try_advance(100.0) and b.complete(100.0)


def test_required_monitor_is_waited_for_without_timeout_and_not_counted_as_an_agent():
    b = LockstepBarrier(tick=1.0, horizon=10.0, stale_timeout=2.0, expected_agents=1, required=frozenset({'m'}))
    b.report('m', 0.0)
    assert not b.ready_to_start(wall_elapsed=0.0)          # the monitor is not an agent
    b.report('a', 0.0)
    assert b.ready_to_start(wall_elapsed=0.0) and b.try_advance(0.0)
    b.report('a', 1.0)
    assert b.waiting_for() == ['m']                         # agents done, score of t = 1 missing
    assert not b.try_advance(100.0) and b.stale == set()    # no timeout for a required participant
    b.report('m', 1.0)
    assert b.try_advance(100.5)
    assert not b.try_advance(103.0) and b.stale == {'a'}    # the silent agent times out, the monitor not
    b.report('m', 2.0)
    assert b.try_advance(103.1) and b.now == 3.0


def test_required_participant_is_waited_for_before_it_was_ever_heard():
    b = LockstepBarrier(tick=1.0, horizon=5.0, stale_timeout=1.0, required=frozenset({'m'}))
    b.report('a', 0.0)
    assert b.waiting_for() == ['m'] and not b.try_advance(50.0)
