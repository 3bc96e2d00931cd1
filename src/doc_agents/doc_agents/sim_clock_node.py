"""sim_clock node: publishes /clock in ticks, lockstep (barrier on agent states) or free-run.

Parameters
----------
scenario : str          scenario file/name giving tick, horizon, sim mode and stale timeout
tick, horizon : float   sim seconds; override the scenario's when > 0
mode : str              'lockstep' | 'free' | '' (scenario's)
real_time_factor : float  free-run speed (sim s per wall s); 0 = scenario's
stale_timeout : float   wall s before a silent agent stops being waited for; 0 = scenario's
expected_agents : int   lockstep: wait until this many agents reported before the first tick
start_timeout : float   wall s to wait for them at most (the launcher passes its --start-timeout)
wait_for_monitor : bool lockstep: also wait for the monitor's /doc/score of each tick (no timeout),
                        so a slow scorer never misses a tick (the launcher sets it)
roster_size : int       robots 0..roster_size-1 may join (0: the scenario's agents.count; without a
                        scenario, anyone)
wait_for_plan : bool    hold the first tick until a valid /doc/plan is latched (the launch file starts
                        every node at once; `doc-swarm run` starts the clock only after the plan)

Agents are discovered from the graph (topics /robot_<i>/state of the closed roster,
:class:`doc_msgs_py.roster.Roster`); nothing assumes that every robot of the roster is alive. A
state topic outside the roster is ignored and counted (``foreign_state_topics``), with a warning.
A second publisher on /clock is warned about by node name: only this node may move the run's time.
Until the run starts, t = 0 is re-published so late agents learn the time and report (with
``wait_for_plan``, only once the plan is latched: agents waiting for it need not answer meanwhile).
"""
from __future__ import annotations

import time

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from doc_agents.lockstep import LockstepBarrier
from doc_msgs_py import topics
from doc_msgs_py.roster import Roster
from doc_msgs_py.timeouts import START_TIMEOUT_S
from doc_msgs_py.runtime import publisher_names, spin_nodes
from doc_msgs_py.codecs import DecodeError, decode_agent_state, decode_plan, decode_report, encode_clock

DISCOVERY_PERIOD_S = 0.5
STALE_CHECK_PERIOD_S = 0.1
MONITOR = '/doc/score'      # the monitor's key in the barrier


class SimClockNode(Node):
    def __init__(self):
        super().__init__('sim_clock')
        d = lambda text: ParameterDescriptor(description=text)  # noqa: E731
        self.declare_parameter('scenario', '', d('scenario file or shipped name for defaults'))
        self.declare_parameter('tick', 0.0, d('sim seconds per tick (0: scenario time.tick)'))
        self.declare_parameter('horizon', 0.0, d('last sim time, s (0: scenario time.horizon)'))
        self.declare_parameter('mode', '', d("'lockstep' or 'free' ('' : scenario sim.mode)"))
        self.declare_parameter('real_time_factor', 0.0, d('free-run sim s per wall s (0: scenario)'))
        self.declare_parameter('stale_timeout', 0.0, d('wall s before a silent agent is stale (0: scenario)'))
        self.declare_parameter('expected_agents', 0, d('agents to wait for before the first tick'))
        self.declare_parameter('start_timeout', START_TIMEOUT_S, d('wall s to wait for expected_agents at most'))
        self.declare_parameter('wait_for_monitor', False, d("lockstep: wait for the monitor's score of each tick"))
        self.declare_parameter('roster_size', 0, d("robots 0..roster_size-1 may join (0: scenario's agents.count)"))
        self.declare_parameter('wait_for_plan', False, d('hold the first tick until a valid /doc/plan is latched '
                                                         '(a launch file that starts every node at once)'))
        tick, horizon, mode, rtf, stale = self._settings()
        self._mode = mode
        monitor = self.get_parameter('wait_for_monitor').value and mode == 'lockstep'
        self._barrier = LockstepBarrier(tick=tick, horizon=horizon, stale_timeout=stale,
                                        expected_agents=self.get_parameter('expected_agents').value,
                                        start_timeout=self.get_parameter('start_timeout').value,
                                        required=frozenset({MONITOR}) if monitor else frozenset())
        if monitor:
            self.create_subscription(topics.SCORE.msg_type, topics.SCORE.name, self._on_score, topics.SCORE.qos)
        self._pub = self.create_publisher(topics.CLOCK.msg_type, topics.CLOCK.name, topics.CLOCK.qos)
        self._plan_latched = not self.get_parameter('wait_for_plan').value
        if not self._plan_latched:
            self.create_subscription(topics.PLAN.msg_type, topics.PLAN.name, self._on_plan, topics.PLAN.qos)
        self._subscribed = set()
        self.foreign_state_topics = 0
        self.future_reports = 0
        self._clock_rivals = set()
        self.malformed = 0
        self._started_wall = time.monotonic()
        self._running = False
        self._last_stale_report = set()
        self.create_timer(DISCOVERY_PERIOD_S, self._discover)
        if mode == 'free':
            self.create_timer(tick / rtf, self._free_tick)
        else:
            # Ticks advance from the state callback; the timer only catches stale timeouts.
            self.create_timer(STALE_CHECK_PERIOD_S, self._lockstep_poll)
        self.create_timer(0.2, self._announce_start)
        self.get_logger().info(f'{mode} clock: tick {tick:g} s, horizon {horizon:g} s')

    def _settings(self):
        p = lambda name: self.get_parameter(name).value  # noqa: E731
        scenario = None
        if p('scenario'):
            from doc_msgs_py.scenario_files import load_named_scenario
            scenario = load_named_scenario(p('scenario'))
        def pick(value, fallback):
            if value:
                return value
            if scenario is None:
                raise ValueError('sim_clock needs a scenario or explicit tick/horizon parameters')
            return fallback()
        tick = pick(p('tick'), lambda: scenario.time.tick)
        horizon = pick(p('horizon'), lambda: scenario.time.horizon)
        mode = pick(p('mode'), lambda: scenario.sim.mode)
        rtf = pick(p('real_time_factor'), lambda: scenario.sim.real_time_factor)
        stale = pick(p('stale_timeout'), lambda: scenario.sim.stale_timeout)
        size = p('roster_size') or (scenario.agents.count if scenario is not None else 0)
        self._roster = Roster(size) if size > 0 else None
        if mode not in ('lockstep', 'free'):
            raise ValueError(f"mode must be 'lockstep' or 'free', got {mode!r}")
        return float(tick), float(horizon), mode, float(rtf), float(stale)

    def _discover(self) -> None:
        for name in topics.AGENT_STATE.new_topics(self, self._subscribed):
            if self._roster is not None and not self._roster.admits(name):
                self.foreign_state_topics += 1
                self.get_logger().warn(f'{name}: not a robot of this run (roster 0..{self._roster.count - 1}); '
                                       f'ignored ({self.foreign_state_topics} foreign state topics so far)')
                continue
            self.create_subscription(topics.AGENT_STATE.msg_type, name,
                                     lambda msg, key=name: self._on_state(key, msg), topics.AGENT_STATE.qos)
        self._warn_clock_rivals()

    def _warn_clock_rivals(self) -> None:
        """Name every other node that publishes /clock (a stray bag play or simulator), once each."""
        rivals = set(publisher_names(self, topics.CLOCK.name, exclude=(self.get_fully_qualified_name(),)))
        for rival in sorted(rivals - self._clock_rivals):
            self.get_logger().warn(f'{topics.CLOCK.name} has another publisher, {rival}: only the sim_clock '
                                   'may move this run\'s time')
        self._clock_rivals |= rivals

    def _on_state(self, key: str, msg) -> None:
        try:
            state = decode_agent_state(msg)
        except DecodeError as exc:
            self.malformed += 1
            self.get_logger().warn(f'{key}: rejected state ({exc}); {self.malformed} so far')
            return
        if not self._plausible(key, state.stamp):
            return
        self._barrier.report(key, state.stamp)
        if self._mode == 'lockstep':
            self._lockstep_poll()

    def _on_score(self, msg) -> None:
        try:
            t = decode_report(msg).values['t']
        except (DecodeError, KeyError):
            self.malformed += 1
            return
        if not self._plausible(MONITOR, t):
            return
        self._barrier.report(MONITOR, t)
        self._lockstep_poll()

    def _plausible(self, key: str, stamp: float) -> bool:
        """A report for a time this clock has not yet published (beyond now + one tick, the latest a
        lockstep agent can have finished) is not one of this run's: counted, ignored."""
        if stamp <= self._barrier.now + self._barrier.tick * (1 + 1e-6):
            return True
        self.future_reports += 1
        self.get_logger().warn(f'{key}: ignored a report for t = {stamp:.9g} s, ahead of this clock '
                               f'(t = {self._barrier.now:g} s; {self.future_reports} so far)',
                               throttle_duration_sec=5.0)
        return False

    def _on_plan(self, msg) -> None:
        try:
            decode_plan(msg)
        except DecodeError:
            return          # a malformed plan does not start the run (agents count and drop it)
        self._plan_latched = True

    def _announce_start(self) -> None:
        """Before the first tick, repeat t = 0 so agents that start late still report."""
        if self._running or not self._plan_latched:
            return          # agents waiting for a plan need not answer t = 0 announcements meanwhile
        if self._barrier.ready_to_start(time.monotonic() - self._started_wall) and \
                not self._barrier.waiting_for():
            self._running = True
            self.get_logger().info(f'starting with {len(self._barrier.reported)} agents')
        self._pub.publish(encode_clock(0.0))

    def _lockstep_poll(self) -> None:
        if not self._running:
            return
        if self._barrier.try_advance(time.monotonic()):
            self._publish_now()
        stale = set(self._barrier.stale)
        if stale != self._last_stale_report:
            self.get_logger().warn(f'stale agents (not waited for): {sorted(stale)}')
            self._last_stale_report = stale

    def _free_tick(self) -> None:
        if self._running and not self._barrier.finished:
            self._barrier.advance(time.monotonic())
            self._publish_now()

    def _publish_now(self) -> None:
        self._pub.publish(encode_clock(self._barrier.now))
        if self._barrier.finished:
            self.get_logger().info(f'horizon reached at t = {self._barrier.now:g} s')


def main(args=None):
    spin_nodes(SimClockNode, args)


if __name__ == '__main__':
    main()
