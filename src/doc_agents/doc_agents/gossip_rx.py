"""Gossip transport accounting and injected faults, on the receive path (pure, no ROS).

* **Lost messages.** The gossip topics keep the last 100 messages per reader (QoS depth 100,
  :mod:`doc_msgs_py.topics`); a reader that falls behind loses the oldest without any event (Fast DDS
  reports no sample-lost status for a keep-last history that overwrites unread samples). Every
  sender numbers its messages per cell topic (:class:`SendSequence`, the ``seq`` header field of
  :mod:`doc_msgs_py.codecs`); a receiver counts the gaps (:class:`LossCounter`): messages the sender
  published on a topic the receiver was listening to that never reached it — queue overflow, or
  published before DDS had matched a new publisher. Counted as ``lost`` in /doc/agent_stats
  (report.json ``messages.gossip_lost``).
* **Faults** (node parameters ``fault_gossip_drop``, ``fault_gossip_delay``; :class:`GossipFaults`):
  a seeded fraction of the received messages is dropped, the rest is held for a wall delay before
  delivery — counted as ``fault_dropped`` / ``fault_delayed``.
"""
from __future__ import annotations

import heapq
import itertools
from collections import Counter

import numpy as np



class SendSequence:
    """The next ``seq`` per cell topic of one sender (0, 1, 2, … on each topic it publishes on)."""

    def __init__(self):
        self._next: dict = {}

    def take(self, cell) -> int:
        seq = self._next.get(cell, 0)
        self._next[cell] = seq + 1
        return seq


class LossCounter:
    """Per (cell, sender), the highest ``seq`` received; a jump of k > 1 counts k − 1 lost messages.

    A receiver only knows about messages on topics it listened to: :meth:`forget_cell` when it stops
    listening to a cell (what the sender published there meanwhile was never meant to reach it).
    An older or repeated ``seq`` (reordering) counts nothing and lowers nothing.
    """

    def __init__(self):
        self._last: dict = {}
        self.lost = 0

    def observe(self, cell, sender: int, seq: int) -> int:
        """Record one received message; returns how many of this sender's messages it shows were lost."""
        key = (cell, int(sender))
        last = self._last.get(key)
        gap = 0 if last is None else max(int(seq) - last - 1, 0)
        if last is None or seq > last:
            self._last[key] = int(seq)
        self.lost += gap
        return gap

    def forget_cell(self, cell) -> None:
        for key in [k for k in self._last if k[0] == cell]:
            del self._last[key]

    def cells(self) -> set:
        return {k[0] for k in self._last}


class GossipFaults:
    """Drop a fraction ``drop`` of received messages (seeded ``rng``), hold the rest ``delay`` wall s.

    :meth:`admit` takes a batch received at wall time ``now`` and returns what is due now (with no
    delay: the kept part of the batch); :meth:`due` releases held messages whose time has come.
    Counters: ``fault_dropped``, ``fault_delayed``.
    """

    def __init__(self, drop: float = 0.0, delay: float = 0.0, rng: np.random.Generator | None = None):
        if not 0.0 <= drop <= 1.0:
            raise ValueError(f'fault_gossip_drop must be in [0, 1], got {drop}')
        if not delay >= 0.0:
            raise ValueError(f'fault_gossip_delay must be >= 0 wall s, got {delay}')
        self.drop, self.delay = float(drop), float(delay)
        self.rng = np.random.default_rng() if rng is None else rng
        self.counters: Counter = Counter()
        self._held: list = []                 # heap of (release time, arrival number, message)
        self._arrival = itertools.count()

    @property
    def active(self) -> bool:
        return self.drop > 0.0 or self.delay > 0.0

    @property
    def holding(self) -> int:
        return len(self._held)

    def admit(self, messages: list, now: float) -> list:
        if not self.active:
            return list(messages)
        if self.drop > 0.0 and messages:
            keep = self.rng.random(len(messages)) >= self.drop
            self.counters['fault_dropped'] += int((~keep).sum())
            messages = [m for m, k in zip(messages, keep) if k]
        if self.delay <= 0.0:
            return list(messages)
        self.counters['fault_delayed'] += len(messages)
        for m in messages:
            heapq.heappush(self._held, (now + self.delay, next(self._arrival), m))
        return self.due(now)

    def due(self, now: float) -> list:
        out = []
        while self._held and self._held[0][0] <= now:
            out.append(heapq.heappop(self._held)[2])
        return out

