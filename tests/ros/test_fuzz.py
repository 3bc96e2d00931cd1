"""Fuzz: ≥ 1000 malformed or hostile messages of every subscribed type to a running agent_host (2
robots), planner and monitor (issue 14). Afterwards every process is alive, still steps when the
clock moves, and every message is counted by the nodes that subscribe to its topic.

This test is the run's clock (the sim_clock's role: ticks once both robots and the monitor answered),
so the hostile /clock messages come from the same participant as the real ones — what counts is
that only the next tick moves time. A message dropped by QoS before any callback saw it cannot be
counted, so no queue may be overrun:

* /clock and /robot_0/state (depth 10) go in acknowledged rounds: a burst of ACKED_BURST hostile
  messages, then the next real tick, answered by both robots' states and the monitor's score. Each
  queue is FIFO and holds at most the burst and the tick's own message, so the answer means every
  hostile one before it was taken by its callback, however slowly the nodes run on a loaded
  machine (an open-loop pace lost half of the /clock burst at load 6: 486 of 1000 counted);
* the latched plan topics (depth 1: a sample replaced before its callback took it is gone) one
  message per pause, in batches of PLAN_BATCH, each followed by a tick whose /doc/agent_stats tell
  how many the robots counted: a batch that lost more than 2 doubles the pause, so the pace follows
  the receivers (≥ MIN_FRACTION_LATCHED over all; a fixed 6-ms pace counted 66-85 % at load 6);
* gossip and agent stats (depth 100) are paced open loop at a quarter of the depth per pause.
"""
import json
import time

import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from doc_msgs_py import codecs, topics
from doc_msgs_py.kernels import KernelMessage
from doc_swarm import graph
from tests.conftest import spin_until
from tests.ros.test_agents_lockstep import SCENARIO, _plan

pytestmark = pytest.mark.ros

N_EACH = 1000
ROBOTS = 2
MIN_FRACTION = 0.98          # open-loop queues of depth 100 (measured: 1000 of 1000 on every one)
ACKED_BURST = 8              # hostile messages per acknowledged round: + the tick's own < depth 10
PLAN_BATCH = 50              # plan messages between the ticks that measure what was counted
MIN_FRACTION_LATCHED = 0.9   # /doc/plan, /doc/plan/velocity: a latched reader keeps one sample, so
                             # one published while the node is still decoding the last is replaced
                             # unseen (measured 94.4-99.9 % over three runs)
TICK_H = 0.005                         # 18 s: the acknowledged rounds take 125 ticks within the 1-h plan
TICK = TICK_H * 3600.0                 # s
ROUNDS = -(-N_EACH // ACKED_BURST)
PLAN_TICKS = 2 * -(-N_EACH // PLAN_BATCH)
HORIZON_TICKS = 200                    # 1 h, the plan's: after the rounds and plan batches (tick 168)
                                       # time still crosses a frame


def _pace(node, messages, publisher, burst, pause):
    """Publish ``burst`` messages (at most half the receivers' queue depth), then wait ``pause`` s."""
    for i, msg in enumerate(messages):
        publisher.publish(msg)
        if i % burst == burst - 1:
            end = time.monotonic() + pause
            while time.monotonic() < end:
                node.executor_for_test.spin_once(timeout_sec=max(0.0, end - time.monotonic()))
    return len(messages)


def _pace_on_counts(node, messages, publisher, counted, next_tick, pause=0.006):
    """Publish ``messages`` one per ``pause`` s in batches of PLAN_BATCH; after each batch
    ``next_tick()`` and ``counted()`` (the slowest receiver's count): a batch of which more than 2
    were not counted doubles the pause. Returns how many were sent."""
    for start in range(0, len(messages), PLAN_BATCH):
        before = counted()
        batch = messages[start:start + PLAN_BATCH]
        _pace(node, batch, publisher, 1, pause)
        next_tick()
        if len(batch) - (counted() - before) > 2:
            pause *= 2
    return len(messages)


def _hostile_clocks(now, count, start=0):
    """Beyond the horizon, backwards, off the grid, too far ahead (never one tick apart), malformed;
    ``count`` of them around the current time ``now``, cycling the kinds from message ``start``.
    Not a negative time: it kills the planner (see test_planner_survives_a_negative_clock)."""
    kinds = [Time(sec=2 ** 31 - 1), Time(sec=0), codecs.seconds_to_time(now + 0.5 * TICK),
             codecs.seconds_to_time(now + 5 * TICK), Time(sec=3, nanosec=2_000_000_000)]
    return [Clock(clock=kinds[(start + i) % len(kinds)]) for i in range(count)]


def _bad_arrays(rng, valid):
    """Float64MultiArrays: random data without a layout, a valid message with a wrong label, NaN, cut short."""
    out = []
    for i in range(N_EACH):
        kind = i % 4
        if kind == 0:
            out.append(Float64MultiArray(data=rng.normal(size=rng.integers(0, 40)).tolist()))
            continue
        msg = Float64MultiArray()
        msg.layout.dim = [type(d)(label=d.label, size=d.size, stride=d.stride) for d in valid.layout.dim]
        msg.layout.data_offset = valid.layout.data_offset
        data = list(valid.data)
        if kind == 1:
            msg.layout.dim[0].label = 'evil'
        elif kind == 2:
            data[len(data) // 2] = float('nan')
        else:
            data = data[:-3]
        msg.data = data
        out.append(msg)
    return out


def _hostile_gossip(rng, xy):
    """Each message fails one screen: undecodable, foreign sender, from the future, sent from outside
    W; plus ``rows`` messages from robot 2's id whose single row is hostile (counted per row)."""
    bad_rows = [[7, 90.0, *xy, 0.0, 0.1], [0, 1e9, *xy, 0.0, 0.1], [0, 90.0, -9e4, 0.0, 0.0, 0.1][:6]]
    msgs, expect_rows = [], 0
    for i in range(N_EACH):
        kind = i % 5
        if kind == 0:
            msgs.append(Float64MultiArray(data=rng.normal(size=9).tolist()))
            continue
        header = dict(kind=0, sender_id=2, dest_id=-1, sender_xy=tuple(xy), stamp=0.0)
        rows = np.array([[2, 0.0, *xy, 0.0, 0.1]])
        if kind == 1:
            header['sender_id'] = 99
        elif kind == 2:
            header['stamp'] = 1e9
        elif kind == 3:
            header['sender_xy'] = (-9e4, 5e5)
        else:
            rows = np.array([bad_rows[i % 3]])
            expect_rows += 1
        msgs.append(codecs.encode_kernel_message(KernelMessage(rows=rows, **header)))
    return msgs, expect_rows


def _hostile_states(t, count=N_EACH):
    out = []
    for i in range(count):
        kind = i % 4
        msg = codecs.encode_agent_state(codecs.AgentState(t, 1000.0, 1000.0, 0.0, 0.0, 0.0))
        if kind == 0:
            msg.pose.pose.position.x = float('nan')
        elif kind == 1:
            msg.header.frame_id = 'odom'
        elif kind == 2:
            msg.header.stamp = Time(sec=2 ** 31 - 1)
        else:
            msg.pose.pose.orientation.w = 3.0
        out.append(msg)
    return out


def _hostile_reports(name_ok):
    out = []
    for i in range(N_EACH):
        kind = i % 3
        if kind == 0:
            msg = codecs.encode_report(codecs.KeyValueReport(name_ok, {'sent': 1.0}))
            msg.status[0].values[0].value = 'lots'
        elif kind == 1:
            msg = codecs.encode_report(codecs.KeyValueReport('robot_99', {'sent': 1.0}))
        else:
            msg = codecs.encode_report(codecs.KeyValueReport(name_ok, {'sent': -5.0}))
        out.append(msg)
    return out


def _total(values, prefix):
    return sum(v for k, v in values.items() if k.startswith(prefix))


def test_fuzz_every_subscribed_type(tmp_path, processes, ros_node):
    # Roster 0..2, robots 0 and 1 run: hostile gossip from robot 2's id reaches both (a host hands
    # a robot nothing it sent itself), so each robot must count every hostile gossip message.
    scenario = dict(SCENARIO, agents=dict(SCENARIO['agents'], count=ROBOTS + 1),
                    time=dict(SCENARIO['time'], tick=TICK_H, horizon=HORIZON_TICKS * TICK_H))
    path = tmp_path / 'fuzz.yaml'
    path.write_text(yaml.safe_dump(scenario))
    states, stats, scores, frames = {}, {}, [], []
    for i in range(ROBOTS):
        ros_node.create_subscription(topics.AGENT_STATE.msg_type, topics.AGENT_STATE.resolve(robot_id=i),
                                     lambda m, i=i: _keep_state(states.setdefault(i, []), m),
                                     topics.AGENT_STATE.qos)
    ros_node.create_subscription(topics.AGENT_STATS.msg_type, topics.AGENT_STATS.name,
                                 lambda m: _keep_stats(stats, m), topics.AGENT_STATS.qos)
    ros_node.create_subscription(topics.SCORE.msg_type, topics.SCORE.name,
                                 lambda m: _keep_score(scores, m), topics.SCORE.qos)
    ros_node.create_subscription(topics.PLAN_CURRENT.msg_type, topics.PLAN_CURRENT.name,
                                 lambda m: frames.append(m.header.stamp.sec), topics.PLAN_CURRENT.qos)
    pubs = {spec.name: ros_node.create_publisher(spec.msg_type, spec.name, spec.qos)
            for spec in (topics.CLOCK, topics.PLAN, topics.PLAN_VELOCITY, topics.AGENT_STATS, topics.SCORE)}
    state_pub = ros_node.create_publisher(topics.AGENT_STATE.msg_type, topics.AGENT_STATE.resolve(robot_id=0),
                                          topics.AGENT_STATE.qos)
    foreign_pub = ros_node.create_publisher(topics.AGENT_STATE.msg_type, '/robot_7/state', topics.AGENT_STATE.qos)
    out = tmp_path / 'monitor'
    nodes = {
        'planner': processes('planner', graph.planner(None, plan_file=_plan(tmp_path)).command()),
        'monitor': processes('monitor', graph.monitor(path, '', out, ROBOTS).command()),
        'host': processes('host', graph.agents(path, range(ROBOTS), ROBOTS, stats_period=1)[0].command()),
    }
    clock = pubs[topics.CLOCK.name]
    # host, monitor and planner hear /clock; the monitor and this test hear /robot_0/state
    assert spin_until(ros_node, lambda: clock.get_subscription_count() >= 3 and state_pub.get_subscription_count() >= 2
                      and ros_node.count_publishers(topics.AGENT_STATE.resolve(robot_id=ROBOTS - 1)) == 1,
                      timeout=60), ''.join(p.log_tail() for p in nodes.values())

    def tick(k):
        """Publish t = k·tick until both robots answered it and the monitor scored it."""
        t = k * TICK
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            clock.publish(codecs.encode_clock(t))
            if spin_until(ros_node, lambda: all(states.get(i) and states[i][-1].stamp >= t for i in range(ROBOTS))
                          and scores and scores[-1].values['t'] >= t, timeout=1.0):
                return
        raise AssertionError(f'no answer to t = {t}: ' + ''.join(p.log_tail() for p in nodes.values()))

    for k in range(3):
        tick(k)
    started = time.monotonic()
    sent = {'clock': 0, 'state': 0}
    for k in range(3, 3 + ROUNDS):        # acknowledged rounds (module docstring)
        now, burst = (k - 1) * TICK, min(ACKED_BURST, N_EACH - sent['clock'])
        for msg in _hostile_clocks(now, burst, start=sent['clock']):
            clock.publish(msg)
        for msg in _hostile_states(now, burst):
            state_pub.publish(msg)
        sent['clock'] += burst
        sent['state'] += burst
        tick(k)
    clock.publish(Clock(clock=Time(sec=2 ** 31 - 1)))    # the monitor's log names this one (below)
    sent['clock'] += 1
    tick(3 + ROUNDS)
    now = (2 + ROUNDS) * TICK
    xy = np.mean([[states[i][-1].x, states[i][-1].y] for i in range(ROBOTS)], axis=0)
    cell = topics.gossip_cell_topic(*(int(v) for v in np.floor(xy / (SCENARIO['agents']['comm_radius'] * 1e3))))
    gossip_pub = ros_node.create_publisher(topics.GOSSIP_CELL.msg_type, cell, topics.GOSSIP_CELL.qos)
    assert spin_until(ros_node, lambda: gossip_pub.get_subscription_count() >= 1)
    rng = np.random.default_rng(0)
    valid_plan = codecs.encode_plan(codecs.decode_plan(_latest(ros_node, topics.PLAN)))
    valid_velocity = codecs.encode_plan_velocity(codecs.decode_plan_velocity(_latest(ros_node, topics.PLAN_VELOCITY)))
    gossip, hostile_rows = _hostile_gossip(rng, xy)
    next_k = [4 + ROUNDS]

    def next_tick():
        tick(next_k[0])
        spin_until(ros_node, lambda: all(stats.get(f'robot_{i}', {}).get('ticks') == next_k[0] for i in range(ROBOTS)),
                   timeout=10)
        next_k[0] += 1

    def robots_counted(key):
        return lambda: min(stats.get(f'robot_{i}', {}).get(key, 0) for i in range(ROBOTS))

    sent |= {
        'plan': _pace_on_counts(ros_node, _bad_arrays(rng, valid_plan), pubs[topics.PLAN.name],
                                robots_counted('malformed_plan'), next_tick),
        'plan_velocity': _pace_on_counts(ros_node, _bad_arrays(rng, valid_velocity), pubs[topics.PLAN_VELOCITY.name],
                                         robots_counted('malformed_plan_velocity'), next_tick),
        'gossip': _pace(ros_node, gossip, gossip_pub, 25, 0.1),
        'agent_stats': _pace(ros_node, _hostile_reports('robot_0'), pubs[topics.AGENT_STATS.name], 25, 0.05),
        'score': _pace(ros_node, [codecs.encode_report(codecs.KeyValueReport('score', {'t': 1e12}))] * N_EACH,
                       pubs[topics.SCORE.name], 50, 0.01),
    }
    foreign_pub.publish(codecs.encode_agent_state(codecs.AgentState(now, 1000.0, 1000.0, 0.0, 0.0, 0.0)))
    fuzz_s = time.monotonic() - started
    dead = [name for name, p in nodes.items() if p.poll() is not None]
    assert not dead, f'crashed: {dead}'
    # Still stepping when the clock moves: every tick to the horizon answered by both robots and scored.
    frames_before = len(frames)
    for k in range(next_k[0], HORIZON_TICKS + 1):
        tick(k)
    assert spin_until(ros_node, lambda: (out / 'report.json').exists(), timeout=30)
    assert spin_until(ros_node, lambda: all(stats.get(f'robot_{i}', {}).get('ticks') == HORIZON_TICKS
                                            for i in range(ROBOTS)), timeout=10)
    assert all(len({s.stamp for s in states[i]}) == HORIZON_TICKS + 1 for i in range(ROBOTS))
    assert len(frames) > frames_before, 'the planner still publishes its frame when the time moves'
    assert not [name for name, p in nodes.items() if p.poll() is not None]
    report = json.loads((out / 'report.json').read_text())
    mon = report['messages']['rejected_by_monitor']
    r0, r1 = stats['robot_0'], stats['robot_1']
    counted = {
        # the host's one clock authority reports through its first robot; the monitor has its own
        'clock (host)': _total(r0, 'rejected.clock.'), 'clock (monitor)': mon['clock']['total'],
        'plan (robot_0)': r0['malformed_plan'], 'plan (robot_1)': r1['malformed_plan'],
        'plan (monitor)': mon['plan']['total'],
        'plan_velocity (robot_0)': r0['malformed_plan_velocity'],
        'plan_velocity (robot_1)': r1['malformed_plan_velocity'],
        'state (monitor)': mon['state']['total'] - mon['state'].get('foreign_topic', 0),
        # a message with a plausible header and one hostile row counts as a rejected row
        'gossip (robot_0)': _total(r0, 'rejected.gossip.') + _total(r0, 'rejected.gossip_rows.'),
        'gossip (robot_1)': _total(r1, 'rejected.gossip.') + _total(r1, 'rejected.gossip_rows.'),
        'agent_stats (monitor)': mon['agent_stats']['total'],
    }
    print(f'\nfuzz: {sum(sent.values())} messages in {fuzz_s:.1f} s; sent {sent}\ncounted {counted}\n'
          f'monitor {mon}\nrobot_0 {({k: v for k, v in r0.items() if "rejected" in k or "malformed" in k})}')
    for what, n in counted.items():
        topic = what.split(' ')[0]
        if topic in ('clock', 'state'):      # acknowledged: every message reached its callback
            assert n == sent[topic], (what, n, sent[topic])
            continue
        fraction = MIN_FRACTION_LATCHED if topic.startswith('plan') else MIN_FRACTION
        assert fraction * sent[topic] <= n <= sent[topic], (what, n)
    for r in (r0, r1):            # the hostile rows rode in messages from robot 2's id: counted per row
        assert MIN_FRACTION * hostile_rows <= _total(r, 'rejected.gossip_rows.') <= hostile_rows
        assert r['rows_merged'] <= 2 * HORIZON_TICKS, 'nothing hostile was merged'
    assert mon['state'].get('foreign_topic') == 1
    monitor_log = (tmp_path / 'logs' / 'monitor.log').read_text()
    assert '/doc/plan has 2 publishers' in monitor_log and ros_node.get_name() in monitor_log
    assert "rejected /clock t = 2.14748365e+09" in monitor_log
    assert report['agents_lost'] == 0 and report['sim_time_s'] == pytest.approx(HORIZON_TICKS * TICK)


def _keep_stats(stats, msg):
    """The newest stats of each robot (this test's own hostile reports are on the same topic)."""
    try:
        report = codecs.decode_report(msg)
    except codecs.DecodeError:
        return
    if report.name.startswith('robot_') and all(v >= 0 for v in report.values.values()) and \
            report.values.get('ticks', 0) >= stats.get(report.name, {}).get('ticks', -1):
        stats[report.name] = report.values


def _keep_state(states, msg):
    """The robot's states (not this test's own hostile ones on /robot_0/state)."""
    try:
        state = codecs.decode_agent_state(msg)
    except codecs.DecodeError:
        return
    if state.stamp <= HORIZON_TICKS * TICK:
        states.append(state)


def _keep_score(scores, msg):
    report = codecs.decode_report(msg)
    if report.values['t'] <= HORIZON_TICKS * TICK:      # not this test's own hostile scores
        scores.append(report)


def _latest(node, spec):
    got = []
    sub = node.create_subscription(spec.msg_type, spec.name, got.append, spec.qos)
    assert spin_until(node, lambda: got, timeout=30)
    node.destroy_subscription(sub)
    return got[-1]


def test_planner_survives_a_negative_clock(tmp_path, processes, ros_node):
    planner = processes('planner', graph.planner(None, plan_file=_plan(tmp_path)).command())
    _latest(ros_node, topics.PLAN)
    clock = ros_node.create_publisher(topics.CLOCK.msg_type, topics.CLOCK.name, topics.CLOCK.qos)
    assert spin_until(ros_node, lambda: clock.get_subscription_count() >= 1, timeout=30)
    for sec in (-5, 2 ** 31 - 1):
        clock.publish(Clock(clock=Time(sec=sec)))
    spin_until(ros_node, lambda: planner.poll() is not None or 'outside the plan (2 so far)' in planner.log_tail(),
               timeout=20)
    assert planner.poll() is None, planner.log_tail()
    assert 'ignored a /clock message outside the plan' in planner.log_tail()
