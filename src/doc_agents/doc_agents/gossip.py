"""Range-limited push-pull gossip of kernel sets (dissertation 5.1.1), one agent's side.

Protocol, per round, for agent i (:meth:`GossipAgent.outgoing`):

* **beacon** — broadcast (``dest_id = -1``) of i's own row and digest, so agents in range discover i
  and learn what it knows. The node carries broadcasts on neighbourhood topics (see
  :func:`neighbourhood_cell`), so a round costs O(N·d) deliveries, d = agents within earshot.
* **push** — i picks, uniformly at random, one neighbour (an agent whose newest known position is
  within ``comm_radius``) that may hold newer or unknown kernels: its last digest (from the last
  message received from it) differs from i's current digest, or no digest was ever received from it
  ("maybe"). i sends it all its rows. Equal digests mean both sets are identical, so an exchange
  could teach neither side anything and is skipped.
* **reply** — the partner merges the pushed rows and replies with its rows newer than, or unknown
  to, the pushed ones (:func:`~doc_agents.kernel_set.rows_newer_than`); empty replies are not sent.

Receiving (:meth:`GossipAgent.receive`) models the radio: a message whose sender position at send
time (``sender_xy``) is farther than ``comm_radius`` from the receiver is dropped and counted, as are
malformed messages and, unless ``overhear`` is on, messages addressed to another agent.

Variants (:class:`GossipConfig`):

* ``beacon_rows=True`` (default): the kernel row in a beacon is merged. ``False`` reduces beacons to
  neighbour discovery, so kernels travel only through push-pull exchanges — the paper's protocol in
  isolation (used to check its rumour-spreading rate).
* ``overhear=True``: additionally merge every in-range push and reply, not only those addressed to
  you (a radio hears them anyway); the node then carries directed messages on the neighbourhood
  topics too. Faster in rounds, more deliveries — see ``bench/bench_gossip.py``.
"""
from __future__ import annotations

import itertools
import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

# The gossip record (message, kinds, row layout) is the contracts' (README "Layout"); BEACON, PUSH, REPLY and
# BROADCAST are the protocol's names for its kinds and addresses.
from doc_msgs_py.kernels import BEACON, BROADCAST, ID, KINDS, PUSH, REPLY, STAMP, X, Y, KernelMessage

from .kernel_set import KernelSet, newest_per_id, rows_newer_than

_STATUS = ('ok', 'malformed', 'self', 'out_of_range', 'not_addressed')
_COUNTER = ('accepted',) + tuple('dropped_' + s for s in _STATUS[1:])


def neighbourhood_cell(xy, cell_size: float) -> tuple:
    """Integer cell (cx, cy) of a point on a square lattice of side ``cell_size``.

    With ``cell_size >= comm_radius``, every agent within range of a sender lies in the 3 × 3 block
    of cells around the sender's cell: publish broadcasts on your own cell's topic and subscribe to
    the 9 cells around you.
    """
    return (int(math.floor(xy[0] / cell_size)), int(math.floor(xy[1] / cell_size)))


@dataclass
class GossipConfig:
    """Protocol parameters. Distances and times in the caller's units.

    ``max_age``: kernels and peers not heard of for longer are dropped (must exceed the multi-hop
    latency, ≈ rounds to full knowledge × round period). ``max_future``: rows stamped further ahead of
    the receiver's clock are rejected.
    """
    comm_radius: float
    max_age: float = np.inf
    max_future: float = np.inf
    beacon_rows: bool = True
    overhear: bool = False


@dataclass
class _PeerTable:
    """Agents heard directly (accepted in-range messages): id, last stamp, position, digest."""
    ids: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    stamp: np.ndarray = field(default_factory=lambda: np.empty(0))
    xy: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))
    digest: np.ndarray = field(default_factory=lambda: np.empty((0, 2), dtype=np.int64))

    def update(self, ids, stamp, xy, digest) -> None:
        all_ids = np.concatenate([self.ids, ids])
        all_stamp = np.concatenate([self.stamp, stamp])
        # Newest message per sender wins; among equal stamps the later (just received) one.
        arrival = np.arange(all_ids.size)
        order = np.lexsort((arrival, all_stamp, all_ids))
        keep = order[np.r_[all_ids[order][1:] != all_ids[order][:-1], True]]
        self.ids, self.stamp = all_ids[keep], all_stamp[keep]
        self.xy = np.concatenate([self.xy, xy])[keep]
        self.digest = np.concatenate([self.digest, digest])[keep]

    def drop_older_than(self, cutoff: float) -> None:
        keep = self.stamp >= cutoff
        self.ids, self.stamp, self.xy, self.digest = (self.ids[keep], self.stamp[keep], self.xy[keep],
                                                       self.digest[keep])


class GossipAgent:
    """One agent's gossip state and protocol: its :class:`KernelSet`, peer table and counters.

    The ROS node and the in-process simulators call exactly these methods.
    """

    def __init__(self, agent_id: int, config: GossipConfig, rng: np.random.Generator):
        self.agent_id = int(agent_id)
        self.config = config
        self.rng = rng
        self.kernels = KernelSet(agent_id, max_age=config.max_age, max_future=config.max_future)
        self.peers = _PeerTable()
        self.counters: Counter = Counter()
        self.last_status: list = []     # (sender_id, kind, status) for each message of the last receive

    # -- own state -----------------------------------------------------------------------------
    def set_own(self, stamp: float, x: float, y: float, theta: float, speed: float) -> None:
        self.kernels.set_own(stamp, x, y, theta, speed)

    @property
    def position(self) -> np.ndarray:
        row = self.kernels.own_row()
        if row is None:
            raise RuntimeError('set_own() must be called before gossiping')
        return row[[X, Y]]

    # -- choosing a partner ---------------------------------------------------------------------
    def neighbours(self) -> np.ndarray:
        """Ids (int64) of other agents whose newest known position — from the kernel set or, for agents
        only heard directly (``beacon_rows=False``), the peer table — is within ``comm_radius``."""
        rows = self.kernels.view()
        peer_rows = np.zeros((self.peers.ids.size, rows.shape[1]))
        peer_rows[:, ID], peer_rows[:, STAMP] = self.peers.ids, self.peers.stamp
        peer_rows[:, X], peer_rows[:, Y] = self.peers.xy[:, 0], self.peers.xy[:, 1]
        known = newest_per_id(np.concatenate([rows, peer_rows]))
        d2 = ((known[:, [X, Y]] - self.position) ** 2).sum(axis=1)
        near = (d2 <= self.config.comm_radius ** 2) & (known[:, ID] != self.agent_id)
        return known[near, ID].astype(np.int64)

    def eligible_partners(self) -> np.ndarray:
        """Neighbours that may hold kernels we lack (or lack ours): digest differs or is unknown."""
        nbrs = self.neighbours()
        if nbrs.size == 0 or self.peers.ids.size == 0:
            return nbrs
        pos = np.clip(np.searchsorted(self.peers.ids, nbrs), 0, self.peers.ids.size - 1)
        heard = self.peers.ids[pos] == nbrs
        same = heard & (self.peers.digest[pos] == np.array(self.kernels.digest())).all(axis=1)
        return nbrs[~same]

    # -- sending -------------------------------------------------------------------------------
    def outgoing(self, now: float) -> list:
        """This round's messages: a beacon, plus a push to one random eligible neighbour if any."""
        if self.config.max_age < np.inf:
            self.kernels.age_out(now)
            self.peers.drop_older_than(now - self.config.max_age)
        own = self.kernels.own_row()
        xy, digest = (float(own[X]), float(own[Y])), self.kernels.digest()
        out = [KernelMessage(BEACON, self.agent_id, BROADCAST, xy, now, own[None, :], digest)]
        partners = self.eligible_partners()
        if partners.size:
            dest = int(self.rng.choice(partners))
            out.append(KernelMessage(PUSH, self.agent_id, dest, xy, now, self.kernels.rows, digest))
        self.counters['sent'] += len(out)
        return out

    # -- receiving -----------------------------------------------------------------------------
    _NO_HEAD = (-1.0, -1.0, 0.0, np.nan, np.nan, np.nan)      # what a non-message reads as (malformed)

    def receive(self, messages, now: float) -> list:
        """Process one message or a batch; returns the replies to send (possibly empty).

        Drop reasons: ``malformed``, ``self`` (own echo), ``out_of_range`` (sender position at send
        time farther than ``comm_radius`` from us now), ``not_addressed`` (directed to another agent,
        unless ``overhear``). Every message is counted in ``counters`` under ``received`` and
        ``accepted`` or ``dropped_<reason>``; ``last_status`` lists (sender_id, kind, status) for this
        call. Rows are merged in one batch; replies are computed after the merge, so they also
        carry what the other messages of the batch brought.
        """
        if isinstance(messages, KernelMessage):
            messages = [messages]
        heads = [m.head if isinstance(m, KernelMessage) else None for m in messages]
        table = np.fromiter(itertools.chain.from_iterable(h or self._NO_HEAD for h in heads), float,
                            count=6 * len(heads)).reshape(-1, 6)
        ok = (np.isin(table[:, 0], KINDS) & (table[:, 1] >= 0) & np.isfinite(table[:, 3:]).all(axis=1))
        # First failing check decides the status code (index into _STATUS).
        code = np.where(ok, 0, 1)
        code[(code == 0) & (table[:, 1] == self.agent_id)] = 2
        own = self.position
        in_range = ((table[:, 3:5] - own) ** 2).sum(axis=1) <= self.config.comm_radius ** 2
        code[(code == 0) & ~in_range] = 3
        if not self.config.overhear:
            foreign = (table[:, 2] != BROADCAST) & (table[:, 2] != self.agent_id)
            code[(code == 0) & foreign] = 4
        self.counters['received'] += len(messages)
        for c, count in enumerate(np.bincount(code, minlength=len(_STATUS))):
            if count:
                self.counters[_COUNTER[c]] += int(count)
        self.last_status = [(None, None, _STATUS[c]) if h is None else (m.sender_id, m.kind, _STATUS[c])
                            for m, h, c in zip(messages, heads, code.tolist())]
        good = code == 0
        accepted = [m for m, g in zip(messages, good) if g]
        if not accepted:
            return []
        mergeable = [m.rows for m in accepted if m.kind != BEACON or self.config.beacon_rows]
        if mergeable:
            stats = self.kernels.merge(np.concatenate(mergeable), now=now)
            self.counters['rows_merged'] += stats.updated
            self.counters['rows_rejected'] += stats.invalid + stats.too_old + stats.from_future
        acc = table[good]
        self.peers.update(acc[:, 1].astype(np.int64), acc[:, 5], acc[:, 3:5],
                          np.array([m.digest for m in accepted], dtype=np.int64).reshape(-1, 2))
        return self._replies([m for m in accepted if m.kind == PUSH and m.dest_id == self.agent_id], now)

    def _replies(self, pushes, now: float) -> list:
        if not pushes:
            return []
        mine, digest = self.kernels.view(), self.kernels.digest()
        xy = tuple(float(v) for v in self.position)
        replies = []
        for push in pushes:
            missing = rows_newer_than(mine, push.rows)
            if missing.shape[0]:
                replies.append(KernelMessage(REPLY, self.agent_id, int(push.sender_id), xy, now,
                                             missing.copy(), digest))
        self.counters['sent'] += len(replies)
        return replies


# -- in-process radio and round simulator (tests, bench, SwarmSim) --------------------------------
class InProcessRadio:
    """Delivers messages among in-process agents the way the node's topics do.

    Broadcasts (and, with ``overhear``, directed messages too) reach every agent in the 3 × 3
    neighbourhood cells (side ``comm_radius``) around the sender's cell; directed messages otherwise
    reach their destination only. Each delivery is lost independently with ``loss_prob``; each
    inbox is shuffled (reordering). Range is *not* enforced here: receivers drop out-of-range
    messages themselves (:meth:`GossipAgent.receive`), exactly as in the node.
    """

    def __init__(self, comm_radius: float, rng: np.random.Generator, loss_prob: float = 0.0,
                 overhear: bool = False):
        self.cell = float(comm_radius)
        self.rng = rng
        self.loss_prob = float(loss_prob)
        self.overhear = overhear

    def deliver(self, messages, ids, positions):
        """Route ``messages`` to agents ``ids`` (n,) at ``positions`` (n, 2).

        Returns ``(inboxes, deliveries, bytes)``: one list of messages per agent (index order of
        ``ids``), and the delivered counts.
        """
        ids = np.asarray(ids, dtype=np.int64)
        index_of = {int(a): k for k, a in enumerate(ids)}
        cells = np.floor(np.asarray(positions, dtype=float) / self.cell).astype(np.int64)
        keys, inverse = np.unique(cells, axis=0, return_inverse=True)
        members = {tuple(k): np.flatnonzero(inverse.ravel() == j) for j, k in enumerate(keys)}
        inboxes = [[] for _ in range(ids.size)]
        deliveries = nbytes = 0
        for msg in messages:
            if msg.dest_id == BROADCAST or self.overhear:
                cx, cy = neighbourhood_cell(msg.sender_xy, self.cell)
                blocks = [members.get((cx + a, cy + b)) for a in (-1, 0, 1) for b in (-1, 0, 1)]
                targets = np.concatenate([blk for blk in blocks if blk is not None] or [np.empty(0, int)])
                targets = targets[ids[targets] != msg.sender_id]
                if msg.dest_id != BROADCAST and msg.dest_id in index_of:
                    targets = np.union1d(targets, [index_of[msg.dest_id]])
            else:
                targets = np.array([index_of[msg.dest_id]] if msg.dest_id in index_of else [], dtype=int)
            if self.loss_prob > 0.0 and targets.size:
                targets = targets[self.rng.random(targets.size) >= self.loss_prob]
            for k in targets:
                inboxes[k].append(msg)
            deliveries += int(targets.size)
            nbytes += int(targets.size) * msg.nbytes
        for box in inboxes:
            if len(box) > 1:
                order = self.rng.permutation(len(box))
                box[:] = [box[k] for k in order]
        return inboxes, deliveries, nbytes


VARIANTS = {
    'push_pull': dict(beacon_rows=True, overhear=False),
    'overhear': dict(beacon_rows=True, overhear=True),
    'exchange_only': dict(beacon_rows=False, overhear=False),
}


@dataclass
class GossipSimResult:
    """Outcome of :func:`simulate_gossip`; per-round arrays have one entry per simulated round."""
    rounds_to_full_knowledge: int | None
    rounds: int
    deliveries_per_round: np.ndarray
    bytes_per_round: np.ndarray
    messages_per_round: np.ndarray
    knowledge_per_round: np.ndarray          # mean fraction of the N kernels each agent knows
    counters: Counter
    agents: list


def gossip_round(agents, radio: InProcessRadio, now: float) -> tuple:
    """One synchronous round: everyone sends, receivers reply, replies are delivered.

    Returns (messages sent, deliveries, bytes delivered).
    """
    ids = [a.agent_id for a in agents]
    positions = np.array([a.position for a in agents])
    sent = [m for a in agents for m in a.outgoing(now)]
    inboxes, deliveries, nbytes = radio.deliver(sent, ids, positions)
    replies = [m for a, box in zip(agents, inboxes) for m in a.receive(box, now)]
    inboxes, d2, b2 = radio.deliver(replies, ids, positions)
    for a, box in zip(agents, inboxes):
        a.receive(box, now)
    return len(sent) + len(replies), deliveries + d2, nbytes + b2


def simulate_gossip(positions, comm_radius: float, rng: np.random.Generator, rounds: int | None = None,
                    until_converged: bool = True, variant: str = 'push_pull', loss_prob: float = 0.0,
                    max_rounds: int = 1000) -> GossipSimResult:
    """Gossip among static agents at ``positions`` (N, 2), all stamped at t = 0.

    Runs ``rounds`` rounds (or up to ``max_rounds``), stopping at full knowledge — every agent holds
    every agent's kernel — when ``until_converged``. Uses the same :class:`GossipAgent` methods as
    the node. ``variant``: one of :data:`VARIANTS`.
    """
    pts = np.asarray(positions, dtype=float)
    n = pts.shape[0]
    config = GossipConfig(comm_radius=comm_radius, **VARIANTS[variant])
    agents = [GossipAgent(i, config, r) for i, r in enumerate(rng.spawn(n))]
    for a, (x, y) in zip(agents, pts):
        a.set_own(0.0, x, y, 0.0, 0.0)
    radio = InProcessRadio(comm_radius, rng, loss_prob, overhear=config.overhear)
    limit = rounds if rounds is not None else max_rounds
    full_at, log = None, []
    for r in range(1, limit + 1):
        log.append(gossip_round(agents, radio, float(r)))
        known = np.array([len(a.kernels) for a in agents])
        log[-1] += (known.mean() / n,)
        if full_at is None and (known == n).all():
            full_at = r
            if until_converged:
                break
    counters = Counter()
    for a in agents:
        counters.update(a.counters)
    cols = np.array(log, dtype=float).reshape(-1, 4)
    return GossipSimResult(full_at, len(log), cols[:, 1], cols[:, 2], cols[:, 0], cols[:, 3], counters, agents)
