"""Agent node: one robot — its simulated dynamics, gossip KDE and controller (namespace /robot_<i>).

Parameters
----------
robot_id : int         this robot's id (row of the seeded initial poses; the id in its kernels)
scenario : str         scenario file or shipped name (dynamics, radio, control, seed)
policy : str           one of doc_msgs_py.policies.POLICIES (doc, sgd, assignment, navfn, uniform, grid,
                       random) | '' (scenario's)
gossip_variant : str   'push_pull' (the paper's protocol) | 'overhear' | 'exchange_only'
goal_density : str     sgd/assignment/navfn on a coverage scenario: goal_density.npz (`doc-swarm plan --static-goal`)
stats_period : int     ticks between /doc/agent_stats reports
planner_id : int       the run's planner id: a plan or plan velocity stamped with another is rejected
                       (``rejected.plan.foreign_planner``), whatever its version; 0 takes any plan

Per /clock tick t: merge the gossip already delivered (rclpy would hand it over one message per wait,
after the step), integrate from the previous tick to t in control_dt steps (steering down the
potential of the policy), gossip (beacon + push on the neighbourhood topic of its cell; doc only, the
baselines never use ℘̂), publish its
state stamped t. With ``control.feedforward`` a doc robot adopts a plan once it also holds that
plan's /doc/plan/velocity (same plan_version). Gossip arrives on the 3×3 cell topics around it; the simulated radio drops what
was sent out of range. Malformed messages are counted and dropped; the node keeps running.
Only the sim_clock's next tick moves the robot's time (:class:`~doc_msgs_py.runtime.GuardedClock`);
gossip from robots outside the roster, stamped in the future or sent from outside W, and such
kernel rows, are screened out before the merge (:meth:`AgentNode.screen`). Every rejection is in
/doc/agent_stats as ``rejected.<topic>.<reason>``.
"""
from __future__ import annotations

import dataclasses
import time
from collections import Counter

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from doc_msgs_py import topics
from doc_msgs_py.clock_guard import ticks_ahead_allowed
from doc_msgs_py.policies import policy_info
from doc_msgs_py.runtime import GuardedClock, spin_nodes, take_pending
from doc_msgs_py.codecs import (AgentState, DecodeError, KeyValueReport,
                                decode_kernel_message, decode_plan, decode_plan_velocity, encode_agent_state,
                                encode_kernel_message, encode_report, from_other_planner)

from .dynamics import wrap_angle
from .external_agent import ExternalRunner, make_drive
from .baselines import seeded_rng
from .gossip import neighbourhood_cell
from .gossip_rx import GossipFaults, LossCounter, SendSequence
from doc_msgs_py.kernels import ROW_WIDTH, KernelMessage

from .kernel_set import IMPLAUSIBLE, implausible_row_codes
from .swarm_setup import SwarmSetup, swarm_setup

_SETUPS: dict = {}


def shared_setup(scenario_name: str, policy: str, variant: str, goal_density: str = '') -> SwarmSetup:
    """One SwarmSetup per process and parameter set: a host's agents share it."""
    key = (scenario_name, policy, variant, goal_density)
    if key not in _SETUPS:
        from doc_msgs_py.scenario_files import load_named_scenario
        from doc_planner.static_goal import load_goal_density
        goal = load_goal_density(goal_density) if goal_density else None
        _SETUPS[key] = swarm_setup(load_named_scenario(scenario_name), policy or None, variant, goal)
    return _SETUPS[key]


class AgentNode(Node):
    """``own_clock=False``: the node does not subscribe to /clock; its host steps it
    (:func:`doc_agents.host_node.step_together`), batching the control of all hosted robots.
    ``radio``: its host's :class:`~doc_agents.host_radio.HostRadio`, which then receives the
    neighbourhood topics for it (one subscription per host, not per robot); it still publishes its own.
    ``clock``: the host's :class:`~doc_msgs_py.runtime.GuardedClock` whose rejections this agent
    reports in its stats (one hosted agent per host, so none is counted twice); an agent with its
    own clock makes its own."""

    def __init__(self, robot_id: int | None = None, own_clock: bool = True, radio=None, clock=None,
                 **node_kwargs):
        name_space = {} if robot_id is None else {'namespace': f'/robot_{robot_id}'}
        super().__init__('agent', **name_space, **node_kwargs)
        d = lambda text: ParameterDescriptor(description=text)  # noqa: E731
        self.declare_parameter('robot_id', -1 if robot_id is None else robot_id, d('this robot id (>= 0)'))
        self.declare_parameter('scenario', '', d('scenario file or shipped name'))
        self.declare_parameter('policy', '', d("policy ('' : the scenario's)"))
        self.declare_parameter('gossip_variant', 'push_pull', d('push_pull | overhear | exchange_only'))
        self.declare_parameter('stats_period', 10, d('ticks between /doc/agent_stats reports'))
        self.declare_parameter('goal_density', '', d('sgd/assignment/navfn goal density file (coverage scenarios)'))
        self.declare_parameter('planner_id', 0, d("the run's planner id (0: any plan)"))
        self.robot_id = self.get_parameter('robot_id').value if robot_id is None else robot_id
        if self.robot_id < 0:
            raise ValueError("parameter 'robot_id' (>= 0) is required")
        self.setup = shared_setup(*(self.get_parameter(name).value for name in
                                    ('scenario', 'policy', 'gossip_variant', 'goal_density')))
        self.core = self.setup.make_core(self.robot_id)
        self.t = 0.0
        self._turn_rate = 0.0      # rad/s, mean over the last tick
        self.ticks = 0
        self.gossip_taken_before_step = 0       # gossip taken just before a step that the executor had not yet handed over
        self.malformed = {'gossip': 0, 'plan': 0, 'plan_velocity': 0}
        self.rejected: Counter = Counter()      # (topic, reason) → gossip messages / rows screened out
        self.gossip_rx: Counter = Counter()     # lost (seq gaps at its readers), wire bytes (doc_agents.gossip_rx)
        self._seq, self._loss = SendSequence(), LossCounter()
        drop = self.declare_parameter('fault_gossip_drop', 0.0, d('fraction of received gossip messages dropped'))
        delay = self.declare_parameter('fault_gossip_delay', 0.0, d('wall s a received gossip message is held'))
        self.gossip_faults = GossipFaults(drop.value, delay.value,
                                          seeded_rng(self.setup.scenario.seed, f'gossip_faults/{self.robot_id}'))
        s = self.setup.scenario
        self._workspace = tuple(v / self.setup.L for v in s.workspace)     # core units, as the rows
        self._ticks_ahead = ticks_ahead_allowed(s.sim.mode)
        self.clock = GuardedClock.for_scenario(self, self.setup.scenario) if own_clock else clock
        self._received_plan = self._received_velocity = None
        cell = self.setup.scenario.agents.comm_radius
        self._cell_size = cell
        self._cell = None
        self._gossip_pub = None
        self._gossip_subs: dict = {}
        self._radio = radio
        self._state_pub = self.create_publisher(topics.AGENT_STATE.msg_type,
                                                topics.AGENT_STATE.resolve(robot_id=self.robot_id),
                                                topics.AGENT_STATE.qos)
        self._stats_pub = self.create_publisher(topics.AGENT_STATS.msg_type, topics.AGENT_STATS.name,
                                                topics.AGENT_STATS.qos)
        self.create_subscription(topics.PLAN.msg_type, topics.PLAN.name, self._on_plan, topics.PLAN.qos)
        if self.feeds_forward:
            self.create_subscription(topics.PLAN_VELOCITY.msg_type, topics.PLAN_VELOCITY.name,
                                     self._on_plan_velocity, topics.PLAN_VELOCITY.qos)
        if own_clock:
            self.create_subscription(topics.CLOCK.msg_type, topics.CLOCK.name, self._on_clock, topics.CLOCK.qos)
        # agents.dynamics external: odometry in, cmd_vel out, no own integration (doc_agents.external_agent)
        self.drive = make_drive(self)
        self._external = ExternalRunner(self, [self], lambda: self.clock.now) if self.drive and own_clock else None
        self._update_cells()
        self.publish_state()

    # ---------------------------------------------------------------- topics of the neighbourhood
    def _position_si(self) -> np.ndarray:
        return self.core.pose[:2] * self.setup.L

    def _update_cells(self) -> None:
        if not policy_info(self.core.config.policy).planned:
            return            # only DOC uses the density estimate: baselines (sgd, navfn, statics) do not gossip
        cell = neighbourhood_cell(self._position_si(), self._cell_size)
        if cell == self._cell:
            return
        self._cell = cell
        if self._gossip_pub is not None:
            self.destroy_publisher(self._gossip_pub)
        self._gossip_pub = self.create_publisher(topics.GOSSIP_CELL.msg_type,
                                                 topics.gossip_cell_topic(*cell),
                                                 topics.GOSSIP_CELL.qos)
        wanted = {(cell[0] + a, cell[1] + b) for a in (-1, 0, 1) for b in (-1, 0, 1)}
        if self._radio is not None:
            self._radio.listen(self, wanted)
            return
        for old in set(self._gossip_subs) - wanted:
            self.destroy_subscription(self._gossip_subs.pop(old))
        for new in wanted - set(self._gossip_subs):
            self._gossip_subs[new] = self.create_subscription(
                topics.GOSSIP_CELL.msg_type, topics.gossip_cell_topic(*new),
                self._on_gossip, topics.GOSSIP_CELL.qos)

    def _send(self, messages) -> None:
        if self._gossip_pub is None:
            return
        for m in messages:
            wire = dataclasses.replace(m.scaled(self.setup.L, self.setup.T), seq=self._seq.take(self._cell))
            self._gossip_pub.publish(encode_kernel_message(wire))
            self.gossip_rx['bytes_sent'] += wire.nbytes

    # ---------------------------------------------------------------- callbacks
    def _on_gossip(self, msg) -> None:
        try:
            wire = decode_kernel_message(msg)
        except DecodeError as exc:
            self.malformed['gossip'] += 1
            self.get_logger().warn(f'rejected gossip message: {exc}', throttle_duration_sec=5.0)
            return
        for cell in self._loss.cells() - set(self._gossip_subs):      # no longer listened to
            self._loss.forget_cell(cell)
        self.gossip_rx['lost'] += self._loss.observe(neighbourhood_cell(wire.sender_xy, self._cell_size),
                                                     wire.sender_id, wire.seq)
        self.gossip_rx['wire_received'] += 1
        self.gossip_rx['wire_bytes_received'] += wire.nbytes
        self.deliver([self.gossip_from_wire(wire)])

    def gossip_from_wire(self, wire: KernelMessage) -> KernelMessage:
        """A decoded kernel message (SI) in the core's units (the scenario's)."""
        return wire.scaled(1.0 / self.setup.L, 1.0 / self.setup.T)

    def deliver(self, messages: list) -> None:
        """Received gossip (core units) → injected faults (drop, delay; :class:`GossipFaults`, also
        releasing held messages now due) → screened (:meth:`screen`) → the kernel set; replies go out at once."""
        messages = self.screen(self.gossip_faults.admit(messages, time.monotonic()))
        if messages:
            self._send(self.core.receive(messages, self.t / self.setup.T))

    def screen(self, messages: list) -> list:
        """Drop messages from a sender outside the roster, stamped in the future or sent from outside
        W, and rows failing the same checks (:func:`~doc_agents.kernel_set.implausible_row_codes`;
        margin: one radio range), counting each under ``rejected[('gossip' | 'gossip_rows', reason)]``.
        One vectorised check over every header and row of the batch."""
        if not messages:
            return []
        s, T = self.setup.scenario, self.setup.T
        check = lambda rows: implausible_row_codes(  # noqa: E731
            rows, s.agents.count, (self.t + self._ticks_ahead * s.time.tick) / T, self._workspace,
            s.agents.comm_radius / self.setup.L)
        heads = np.zeros((len(messages), ROW_WIDTH))     # the header as a row: id, stamp, x, y
        heads[:, :4] = [(m.sender_id, m.stamp, *m.sender_xy) for m in messages]
        head_code = check(heads)
        sizes = [m.rows.shape[0] for m in messages]
        row_code = check(np.concatenate([m.rows for m in messages]))
        for topic, codes in (('gossip', head_code), ('gossip_rows', row_code[np.repeat(head_code == 0, sizes)])):
            for c, n in enumerate(np.bincount(codes, minlength=len(IMPLAUSIBLE))[1:], start=1):
                if n:
                    self.rejected[(topic, IMPLAUSIBLE[c])] += int(n)
        kept = []
        for m, hc, rc in zip(messages, head_code, np.split(row_code, np.cumsum(sizes)[:-1])):
            if hc == 0:
                kept.append(m if not rc.any() else dataclasses.replace(m, rows=m.rows[rc == 0]))
        return kept

    @property
    def feeds_forward(self) -> bool:
        return policy_info(self.setup.config.policy).planned and self.setup.config.feedforward

    def _decoded(self, decode, msg, kind: str):
        """``decode(msg)``, or None after counting and logging a malformed ``kind`` message."""
        try:
            return decode(msg)
        except DecodeError as exc:
            self.malformed[kind] += 1
            self.get_logger().error(f"rejected {kind.replace('_', ' ')}: {exc}")
            return None

    def _foreign(self, message, kind: str) -> bool:
        """A plan (or its velocity) from another planner than the run's (README "Whose plan")."""
        expected = self.get_parameter('planner_id').value
        if not from_other_planner(message, expected):
            return False
        self.rejected[(kind, 'foreign_planner')] += 1
        self.get_logger().warn(f"rejected {kind.replace('_', ' ')} v{message.version} of planner_id "
                               f"{message.planner_id} (this run's is {expected})", throttle_duration_sec=2.0)
        return True

    def _on_plan(self, msg) -> None:
        plan = self._decoded(decode_plan, msg, 'plan')
        if plan is not None and not self._foreign(plan, 'plan'):
            self._received_plan = plan
            self._adopt_plan()

    def _on_plan_velocity(self, msg) -> None:
        velocity = self._decoded(decode_plan_velocity, msg, 'plan_velocity')
        if velocity is not None and not self._foreign(velocity, 'plan_velocity'):
            self._received_velocity = velocity
            self._adopt_plan()

    def _adopt_plan(self) -> None:
        """Follow the received plan — with its velocity when feeding forward (else wait for it)."""
        plan, velocity = self._received_plan, self._received_velocity
        if plan is None:
            return
        if self.feeds_forward:
            if velocity is None or velocity.version != plan.version:
                return                      # the other half of this plan version is on its way
            if not velocity.belongs_to(plan):
                self.malformed['plan_velocity'] += 1
                self.get_logger().error(f'rejected plan velocity v{velocity.version}: grid or times differ '
                                        f'from plan v{plan.version}')
                return
        else:
            velocity = None
        if self.core.set_plan(self.setup.plan_field(plan, velocity)):
            self.get_logger().info(f'following plan v{plan.version}' + (' with its velocity' if velocity else ''))

    def take_pending_gossip(self) -> None:
        """Merge every gossip message already delivered (see :func:`take_pending`) before a step."""
        for subscription in self._gossip_subs.values():
            self.gossip_taken_before_step += take_pending(subscription, self._on_gossip)
        if self.gossip_faults.holding:
            self.deliver([])            # held (delayed) messages now due

    def _on_clock(self, msg) -> None:
        t = self.clock.accept(msg)      # None: not the run's next tick (counted, warned)
        if t is None:
            return
        if self._external is not None:
            self._external.on_tick(t)
            return
        if t > self.t:
            self.take_pending_gossip()
            heading = self.core.pose[2]
            self.core.step(self.t / self.setup.T, (t - self.t) / self.setup.T)
            self.finish_tick(t, heading)
        self.publish_state()     # a repeated time (the start announcement) is answered too

    def finish_tick(self, t: float, heading_before: float) -> None:
        """After the core was stepped to ``t`` (s): turn rate, neighbourhood topics, gossip, stats."""
        self._turn_rate = float(wrap_angle(self.core.pose[2] - heading_before)) / (t - self.t)
        self.t = t
        self.ticks += 1
        self._update_cells()
        self._send(self.core.outgoing(t / self.setup.T))
        if self.ticks % self.get_parameter('stats_period').value == 0:
            self.publish_stats()

    def publish_state(self) -> None:
        x, y, theta = self.core.pose
        state = AgentState.with_map_velocity(self.t, float(x) * self.setup.L, float(y) * self.setup.L, float(theta),
                                             self.core.velocity * self.setup.L / self.setup.T, self._turn_rate)
        self._state_pub.publish(encode_agent_state(state, child_frame=f'robot_{self.robot_id}/base_link'))

    def rejections(self) -> dict:
        """(topic, reason) → messages (or kernel rows) this robot rejected: report.json's
        ``messages.rejected`` (the monitor sums them over robots)."""
        out = {(topic, 'malformed'): n for topic, n in self.malformed.items() if n}
        out.update(self.rejected)
        if self.clock is not None:
            out.update({('clock', reason): n for reason, n in self.clock.counts().items()})
        return out

    def publish_stats(self) -> None:
        values = {k: float(v) for k, v in self.core.counters.items()}
        values.update({f'malformed_{k}': float(v) for k, v in self.malformed.items()})
        values['taken_before_step'] = float(self.gossip_taken_before_step)
        values.update({k: float(v) for k, v in (self.gossip_rx + self.gossip_faults.counters).items()})
        values['kernels_known'] = float(self.core.kernel_rows().shape[0])
        values['ticks'] = float(self.ticks)
        values.update({f'rejected.{topic}.{reason}': float(n) for (topic, reason), n in self.rejections().items()})
        self._stats_pub.publish(encode_report(KeyValueReport(f'robot_{self.robot_id}', values), stamp=self.t))


def main(args=None):
    spin_nodes(AgentNode, args, before_destroy=lambda node: node.publish_stats())


if __name__ == '__main__':
    main()
