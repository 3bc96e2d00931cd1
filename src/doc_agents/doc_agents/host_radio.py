"""Shared gossip reception for the robots of one agent_host (transport only: the radio model stays).

A process hosting k robots would otherwise hold k subscriptions to each neighbourhood topic, and
Fast DDS would deliver — and rclpy deserialise — every message k times, though a push carries the
sender's whole kernel set and only its addressee keeps it. The host subscribes once per cell any of
its robots listens on, decodes each message once and hands it to the robots it concerns
(:func:`recipients`): a broadcast (or, with ``overhear``, any message) to every other robot listening
on that cell, a directed message only to its addressee — as
:class:`~doc_agents.gossip.InProcessRadio` delivers them. Range, staleness and merging remain each
robot's own (:meth:`~doc_agents.gossip.GossipAgent.receive`). Deliveries are queued per robot and
handed over in one batch — by a short timer, and before every tick is stepped, after taking every
message already delivered (:meth:`HostRadio.take_pending`). Messages missed by the host's readers
(gaps in the senders' ``seq``, :class:`~doc_agents.gossip_rx.LossCounter`) and the readers' wire
traffic are counted once per host, in the stats of its first listening robot (``lost``,
``wire_received``, ``wire_bytes_received``); injected faults are each robot's own
(:meth:`AgentNode.deliver`), and robots holding delayed messages get them at each hand-over.
"""
from __future__ import annotations

from doc_msgs_py import topics
from doc_msgs_py.codecs import DecodeError, decode_kernel_message
from doc_msgs_py.kernels import BROADCAST
from doc_msgs_py.runtime import take_pending

from .gossip import neighbourhood_cell
from .gossip_rx import LossCounter

FLUSH_PERIOD_S = 0.01      # wall seconds between hand-overs of queued deliveries


def recipients(sender_id: int, dest_id: int, listeners, overhear: bool) -> list:
    """Ids among ``listeners`` (robots listening on the message's cell) that a message is handed to."""
    if dest_id == BROADCAST or overhear:
        return [i for i in listeners if i != sender_id]
    return [dest_id] if dest_id in listeners else []


class HostRadio:
    """The cell subscriptions of one host node, shared by its agent nodes (see module docstring).

    Agents call :meth:`listen` with the cells they want; queued messages reach them through
    ``agent.deliver(batch)``; a malformed message counts once for every robot listening on its cell.
    """

    def __init__(self, node, overhear: bool):
        self.node = node
        self.overhear = overhear
        self._subscriptions: dict = {}      # cell → subscription
        self._listeners: dict = {}          # cell → {robot_id: agent}
        self._queued: dict = {}             # robot_id → (agent, [KernelMessage])
        self._loss = LossCounter()
        self._agents: dict = {}             # robot_id → agent, every robot that ever listened
        self.reporter = None                # the agent whose stats carry the host's reader counts
        self._delaying = False              # some robot holds received messages (fault_gossip_delay)
        node.create_timer(FLUSH_PERIOD_S, self.flush)

    def listen(self, agent, cells) -> None:
        """Make ``agent`` listen on exactly ``cells`` (subscribing or unsubscribing the host as needed)."""
        cells = set(cells)
        self._agents[agent.robot_id] = agent
        self._delaying |= agent.gossip_faults.delay > 0
        if self.reporter is None:
            self.reporter = agent
        for cell in [c for c, who in self._listeners.items() if agent.robot_id in who and c not in cells]:
            del self._listeners[cell][agent.robot_id]
            if not self._listeners[cell]:
                del self._listeners[cell]
                self.node.destroy_subscription(self._subscriptions.pop(cell))
                self._loss.forget_cell(cell)
        for cell in cells:
            self._listeners.setdefault(cell, {})[agent.robot_id] = agent
            if cell not in self._subscriptions:
                self._subscriptions[cell] = self.node.create_subscription(
                    topics.GOSSIP_CELL.msg_type, topics.gossip_cell_topic(*cell),
                    lambda msg, cell=cell: self._on_message(cell, msg), topics.GOSSIP_CELL.qos)

    def take_pending(self) -> None:
        """Queue every message already delivered on the host's cells, which the executor would
        otherwise hand over one per cell per wait (see :func:`doc_msgs_py.runtime.take_pending`)."""
        for cell, subscription in self._subscriptions.items():
            take_pending(subscription, lambda msg, cell=cell: self._on_message(cell, msg, late=True))

    def _on_message(self, cell, msg, late: bool = False) -> None:
        listeners = self._listeners.get(cell)
        if not listeners:
            return
        try:
            wire = decode_kernel_message(msg)
        except DecodeError as exc:
            for agent in listeners.values():
                agent.malformed['gossip'] += 1
            self.node.get_logger().warn(f'rejected gossip message: {exc}', throttle_duration_sec=5.0)
            return
        counts = self.reporter.gossip_rx
        counts['lost'] += self._loss.observe(neighbourhood_cell(wire.sender_xy, self.reporter._cell_size),
                                             wire.sender_id, wire.seq)
        counts['wire_received'] += 1
        counts['wire_bytes_received'] += wire.nbytes
        message = None
        for robot_id in recipients(wire.sender_id, wire.dest_id, listeners, self.overhear):
            agent = listeners[robot_id]
            agent.gossip_taken_before_step += late
            if message is None:                 # the host's robots share one SwarmSetup (units)
                message = agent.gossip_from_wire(wire)
            self._queued.setdefault(robot_id, (agent, []))[1].append(message)

    def flush(self) -> None:
        """Hand every robot its queued messages in one batch (and held delayed ones now due)."""
        queued, self._queued = self._queued, {}
        for agent, batch in queued.values():
            agent.deliver(batch)
        for robot_id, agent in self._agents.items() if self._delaying else ():
            if robot_id not in queued and agent.gossip_faults.holding:
                agent.deliver([])
