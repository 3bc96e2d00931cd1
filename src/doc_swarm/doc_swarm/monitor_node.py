"""Monitor node: scores what the swarm actually does and writes the run's report.

Parameters
----------
scenario : str         scenario file or shipped name
method : str           planner method, recorded in the report ('none' for baselines)
out_dir : str          where report.json and trajectory.npz go ('' : don't write)
expected_agents : int  robots to wait for before the first score; robots are discovered, not listed
roster_timeout : float wall s after the first /clock to wait for them (default 120, the sim_clock's)
seed : int             Monte Carlo seed for the track detections (default: the scenario's)
publish_estimate : bool  publish ℘̂ of each scored tick on /doc/estimate (for the planner's ``replan``)
planner_id : int       the run's planner id: plans with another planner_id in their header are rejected
                       (``plan.foreign_planner``); 0 takes any (README "Faults")

Robots are discovered from the graph: the state topics of the closed roster 0..agents.count−1
(:class:`doc_msgs_py.roster.Roster`); any other state topic is ignored and counted. /clock passes the
clock authority (:class:`doc_msgs_py.runtime.GuardedClock`): only the sim_clock's next tick moves
the monitor's time; a state stamped beyond it (more than ``ClockGuard.max_step_ticks`` ticks, or
past the horizon) is rejected. Every rejection — the monitor's and, from /doc/agent_stats, the
agents' — is in report.json under ``messages.rejected.<topic>.<reason>``. A second /doc/plan
publisher is warned about by name; with ``planner_id`` set, only plans stamped with it are scored.

Tick t is scored once every live robot reported it; a robot is lost when its newest state lags
the clock by two ticks (the sim_clock could only have advanced without it) or when it has not
reported the tick being scored within sim.stale_timeout wall seconds (the sim_clock may be waiting
for this monitor's score) — the rules are :class:`doc_swarm.score_gate.ScoreGate`, unit-tested. Publishes /doc/score every tick; at the horizon writes the report and
publishes a last score whose message is 'final'.
"""
from __future__ import annotations

import json
import time
from collections import deque
from pathlib import Path

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from doc_msgs_py import topics
from doc_msgs_py.roster import Roster
from doc_msgs_py.runtime import GuardedClock, publisher_names, spin_nodes
from doc_msgs_py.timeouts import START_TIMEOUT_S
from doc_msgs_py.codecs import (DecodeError, DensityEstimate, KeyValueReport, decode_agent_state, decode_plan,
                                decode_report, encode_density_estimate, encode_report, from_other_planner)

from doc_swarm.score_gate import ScoreGate

STATES_KEPT = 16


class MonitorNode(Node):
    def __init__(self):
        super().__init__('monitor')
        d = lambda text: ParameterDescriptor(description=text)  # noqa: E731
        self.declare_parameter('scenario', '', d('scenario file or shipped name'))
        self.declare_parameter('method', '', d("planner method for the report ('none' for baselines)"))
        self.declare_parameter('out_dir', '', d('directory for report.json and trajectory.npz'))
        self.declare_parameter('expected_agents', 0, d('agents the launcher started (report only)'))
        self.declare_parameter('seed', -1, d('track Monte Carlo seed (-1: scenario seed)'))
        self.declare_parameter('publish_estimate', False, d('publish p_hat of every scored tick on /doc/estimate'))
        self.declare_parameter('planner_id', 0, d("the run's planner id (0: any plan)"))
        self.declare_parameter('roster_timeout', START_TIMEOUT_S,
                               d('wall s after the first /clock to wait for expected_agents before scoring'))
        from doc_msgs_py.scenario_files import load_named_scenario
        self.scenario = load_named_scenario(self.get_parameter('scenario').value)
        self.tick_s = self.scenario.time.tick
        self.horizon = self.scenario.time.horizon
        self.states: dict = {}            # topic → deque of AgentState
        self.gate = ScoreGate(self.tick_s, self.get_parameter('expected_agents').value,
                              self.get_parameter('roster_timeout').value, self.scenario.sim.stale_timeout)
        self.roster: list = []            # robots in order of first appearance (columns of the history)
        self.pending: list = []           # clock times not yet scored
        self.scored_until = -np.inf
        self.latest_clock = 0.0
        self.scorer = None
        self.plan = None
        self.counts = {'states': 0, 'states_malformed': 0, 'plans': 0, 'plans_malformed': 0,
                       'agent_stats_malformed': 0}
        self.rejected: dict = {}          # (topic, reason) → messages this monitor rejected
        self.closed_roster = Roster(self.scenario.agents.count)
        # the agents' stats names (AgentNode.publish_stats), built from the roster, never parsed
        self._stats_names = {f'robot_{i}' for i in range(self.closed_roster.count)}
        self.clock = GuardedClock.for_scenario(self, self.scenario)
        self.agent_stats: dict = {}
        self.started_wall = None
        self.done = False
        self._score_pub = self.create_publisher(topics.SCORE.msg_type, topics.SCORE.name, topics.SCORE.qos)
        self._estimate_pub = self.create_publisher(topics.ESTIMATE.msg_type, topics.ESTIMATE.name,
                                                   topics.ESTIMATE.qos) \
            if self.get_parameter('publish_estimate').value else None
        self.create_subscription(topics.CLOCK.msg_type, topics.CLOCK.name, self._on_clock, topics.CLOCK.qos)
        self.create_subscription(topics.PLAN.msg_type, topics.PLAN.name, self._on_plan, topics.PLAN.qos)
        self.create_subscription(topics.AGENT_STATS.msg_type, topics.AGENT_STATS.name, self._on_stats,
                                 topics.AGENT_STATS.qos)
        self._subscribed = set()
        self._plan_publishers = set()
        self.create_timer(0.5, self._discover)
        self.create_timer(0.2, self._stale_check)

    # ---------------------------------------------------------------- inputs
    def _reject(self, topic: str, reason: str) -> int:
        key = (topic, reason)
        self.rejected[key] = self.rejected.get(key, 0) + 1
        return self.rejected[key]

    def _decoded(self, decode, msg, topic: str, counter: str, what: str):
        """``decode(msg)``, or None after counting (``counts[counter]``, rejected ``topic``.malformed)
        and logging a malformed message."""
        try:
            return decode(msg)
        except DecodeError as exc:
            self.counts[counter] += 1
            self._reject(topic, 'malformed')
            self.get_logger().warn(f'rejected {what}: {exc}', throttle_duration_sec=2.0)
            return None

    def _discover(self) -> None:
        self._warn_plan_publishers()
        for name in topics.AGENT_STATE.new_topics(self, self._subscribed):
            if not self.closed_roster.admits(name):
                n = self._reject('state', 'foreign_topic')
                self.get_logger().warn(f'{name}: not a robot of this run (roster 0..{self.closed_roster.count - 1}); '
                                       f'ignored ({n} foreign state topics so far)')
                continue
            self.create_subscription(topics.AGENT_STATE.msg_type, name,
                                     lambda m, key=name: self._on_state(key, m), topics.AGENT_STATE.qos)

    def _warn_plan_publishers(self) -> None:
        """A second /doc/plan publisher could replace the run's plan with a higher version: name it, once."""
        names = publisher_names(self, topics.PLAN.name)
        if len(names) > 1 and set(names) - self._plan_publishers:
            self.get_logger().warn(f'{topics.PLAN.name} has {len(names)} publishers ({", ".join(names)}): '
                                   'the newest plan version from any of them is scored')
        self._plan_publishers |= set(names)

    def _on_state(self, key, msg) -> None:
        state = self._decoded(decode_agent_state, msg, 'state', 'states_malformed', f'{key}: state')
        if state is None:
            return
        guard = self.clock.guard
        if state.stamp < 0 or state.stamp > min(guard.now + guard.max_step_ticks * self.tick_s,
                                                self.horizon + self.tick_s):
            n = self._reject('state', 'stamp_out_of_range')
            self.get_logger().warn(f'{key}: rejected state stamped {state.stamp:.9g} s (clock at {guard.now:g} s; '
                                   f'{n} so far)', throttle_duration_sec=2.0)
            return
        self.counts['states'] += 1
        self.states.setdefault(key, deque(maxlen=STATES_KEPT)).append(state)
        self.gate.heard(key, state.stamp)
        self._score_ready()

    def _on_plan(self, msg) -> None:
        plan = self._decoded(decode_plan, msg, 'plan', 'plans_malformed', 'plan')
        if plan is None:
            return
        expected = self.get_parameter('planner_id').value
        if from_other_planner(plan, expected):
            n = self._reject('plan', 'foreign_planner')
            self.get_logger().warn(f'rejected plan v{plan.version} of planner_id {plan.planner_id} (this run\'s is '
                                   f'{expected}; {n} so far)', throttle_duration_sec=2.0)
            return
        self.counts['plans'] += 1
        if self.plan is None or plan.version > self.plan.version:
            self.plan = plan
            if self.scorer is not None:     # a replan: same history, KL(℘̂‖℘*) against the new plan
                from doc_planner.plan_field import PlanField
                sc = self.scorer
                sc.plan, sc.plan_field = plan, PlanField(plan.times / sc.T, plan.x / sc.L, plan.y / sc.L,
                                                         plan.density * sc.L ** 2, version=plan.version)

    def _on_stats(self, msg) -> None:
        report = self._decoded(decode_report, msg, 'agent_stats', 'agent_stats_malformed', 'agent stats')
        if report is None:
            return
        if report.name not in self._stats_names:
            self._reject('agent_stats', 'foreign_robot')
            return
        if not all(np.isfinite(v) and v >= 0 for v in report.values.values()):
            self._reject('agent_stats', 'bad_values')        # counters are finite and >= 0
            return
        self.agent_stats[report.name] = report.values

    def _on_clock(self, msg) -> None:
        t = self.clock.accept(msg)        # None: not the run's next tick (counted, warned)
        if t is None:
            return
        self.gate.clock_seen(time.monotonic())
        if t > self.latest_clock or (t == 0.0 and not self.pending and self.scored_until < 0):
            self.latest_clock = max(t, self.latest_clock)
            if t > self.scored_until and t not in self.pending:
                self.pending.append(t)
        self._score_ready()

    # ---------------------------------------------------------------- scoring
    def _state_at(self, key, t):
        for state in reversed(self.states[key]):
            if abs(state.stamp - t) < 1e-6:
                return state
        return None

    def _has_state_at(self, key, t) -> bool:
        return self._state_at(key, t) is not None

    def _score_ready(self) -> None:
        """Score every pending tick the rules allow (:class:`doc_swarm.score_gate.ScoreGate`)."""
        gate = self.gate
        while self.pending and not self.done:
            if gate.waiting_for_roster(self.scored_until >= 0, time.monotonic()):
                return
            t = self.pending[0]
            for key in gate.lose_behind_clock(t, self.latest_clock):
                self.get_logger().warn(f'{key} lost (last state at t = {gate.newest[key]:g} s)')
            if not gate.ready(t, self._has_state_at):
                return
            live = gate.live()
            self.roster.extend(k for k in live if k not in self.roster)
            self._score(t, [None if k in gate.lost else (self._state_at(k, t) or self.states[k][-1])
                            for k in self.roster])
            self.pending.pop(0)
            self.scored_until = t

    def _score(self, t, states) -> None:
        from doc_swarm.scoring import SwarmScorer
        if self.scorer is None:
            self.scorer = SwarmScorer(self.scenario, self.plan)
            self.started_wall = time.monotonic()
        nan = float('nan')
        xy = np.array([[nan, nan] if s is None else [s.x, s.y] for s in states])
        velocity = np.array([[nan, nan] if s is None else s.map_velocity() for s in states])
        out = self.scorer.tick(t, xy, velocity)
        if self._estimate_pub is not None:
            self._publish_estimate(t, xy)
        out.update(agents_lost=float(len(self.gate.lost)), states_malformed=float(self.counts['states_malformed']))
        final = t >= self.horizon - 1e-6
        if final:
            self._finish(out)
        self._score_pub.publish(encode_report(KeyValueReport('score', out, 'ok', 'final' if final else 'tick'),
                                              stamp=t))

    def _publish_estimate(self, t: float, xy: np.ndarray) -> None:
        """℘̂ of the robots heard at t (the scorer's, on the plan grid; SI) and the robot counts."""
        sc, s = self.scorer, self.scenario
        heard = np.isfinite(xy).all(axis=1)
        if not heard.any():
            return
        p, _ = sc.density(xy[heard] / sc.L)
        x_min, x_max, y_min, y_max = s.workspace
        self._estimate_pub.publish(encode_density_estimate(DensityEstimate(
            t, x_min, x_max, y_min, y_max, p / sc.L ** 2, int(heard.sum()), len(self.gate.lost))))

    def _stale_check(self) -> None:
        """Robots silent for sim.stale_timeout wall s on the tick being scored are lost (ScoreGate)."""
        self._score_ready()           # also ends the wait for the roster once it times out
        waited_on = self.pending[0] if self.pending and not self.done else None
        gone = self.gate.lose_stale(waited_on, self._has_state_at, time.monotonic())
        for key in gone:
            self.get_logger().warn(f'{key} lost (no state for t = {waited_on:g} s within the stale timeout)')
        if gone:
            self._score_ready()

    def rejections(self) -> tuple:
        """(every receiver's rejections, the monitor's own) as ``{topic: {reason: n, 'total': n}}``.
        The agents' come from their last /doc/agent_stats (``rejected.<topic>.<reason>`` keys); one
        hostile message heard by k nodes counts k times — each node rejected it."""
        own = dict(self.rejected)
        own.update({('clock', reason): n for reason, n in self.clock.counts().items()})
        every = dict(own)
        for values in self.agent_stats.values():
            for key, value in values.items():
                if key.startswith('rejected.'):
                    topic, reason = key[len('rejected.'):].rsplit('.', 1)
                    every[(topic, reason)] = every.get((topic, reason), 0) + int(value)
        return nest_counts(every), nest_counts(own)

    def _finish(self, last: dict) -> None:
        self.done = True
        sc, s = self.scorer, self.scenario
        seed = self.get_parameter('seed').value
        rng = np.random.default_rng(s.seed if seed < 0 else seed)
        scores = sc.final_scores(rng)
        J, detected, total = scores['cost_J'], scores['track_detections'], scores['track_targets']
        messages = dict(self.counts)
        for values in self.agent_stats.values():
            for key, value in values.items():
                if key not in ('kernels_known', 'ticks') and not key.startswith('rejected.'):
                    messages[f'gossip_{key}'] = messages.get(f'gossip_{key}', 0) + int(value)
        messages['rejected'], messages['rejected_by_monitor'] = self.rejections()
        known = [v['kernels_known'] for v in self.agent_stats.values() if 'kernels_known' in v]
        never_heard = max(0, self.get_parameter('expected_agents').value - len(self.states))
        report = {
            'scenario': s.name, 'policy': s.policy, 'method': self.get_parameter('method').value,
            'agents': s.agents.count, 'agents_started': self.get_parameter('expected_agents').value,
            'seed': s.seed, 'sim_time_s': last['t'],
            'wall_time_s': time.monotonic() - (self.started_wall or time.monotonic()),
            'units': {'length': s.units.length_name, 'time': s.units.time_name},
            **scores,
            # lost: stopped reporting; never heard: started by the launcher but no state ever arrived
            'agents_lost': len(self.gate.lost) + never_heard, 'agents_never_heard': never_heard,
            'agents_lost_names': sorted(self.gate.lost), 'messages': messages,
            'kernels_known_min': min(known) if known else None,
        }
        out_dir = self.get_parameter('out_dir').value
        if out_dir:
            out = Path(out_dir)
            out.mkdir(parents=True, exist_ok=True)
            np.savez_compressed(out / 'trajectory.npz', t=np.array(sc.history_t),
                                positions=_stack_ragged(sc.history_xy))
            (out / 'report.json').write_text(json.dumps(report, indent=2, sort_keys=True, default=float) + '\n')
        self.get_logger().info(f'final: J = {J:.6g}, detections {detected}/{total}, lost {len(self.gate.lost)}')
        last.update(cost_J=J, track_detections=float(detected), track_targets=float(total))


def nest_counts(flat: dict) -> dict:
    """{(topic, reason): n} → {topic: {reason: n, ..., 'total': Σ}}."""
    out: dict = {}
    for (topic, reason), n in sorted(flat.items()):
        out.setdefault(topic, {})[reason] = int(n)
    for reasons in out.values():
        reasons['total'] = sum(reasons.values())
    return out


def _stack_ragged(rows) -> np.ndarray:
    """(T, N_max, 2) with NaN where a tick had fewer agents (lost robots)."""
    n = max(r.shape[0] for r in rows)
    out = np.full((len(rows), n, 2), np.nan)
    for i, r in enumerate(rows):
        out[i, :r.shape[0]] = r
    return out


def main(args=None):
    spin_nodes(MonitorNode, args)


if __name__ == '__main__':
    main()
