"""Lockstep barrier of the sim_clock (pure, no ROS): when may the next tick be published?

Tick k is released once every *live* agent has reported a state stamped ≥ t_k. An agent that has
not reported within ``stale_timeout`` wall seconds of the tick's release is marked stale and no
longer waited for; it becomes live again as soon as it reports. Agents are whoever has reported
at least once: nothing assumes a fixed or complete set of robots.

``required`` participants (the monitor, when the run is scored) are waited for from the first
tick, whether heard yet or not, and never time out: a score must not miss a tick because the
scorer was slower than the swarm. They do not count toward ``expected_agents``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from doc_msgs_py.timeouts import START_TIMEOUT_S


@dataclass
class LockstepBarrier:
    tick: float                     # sim seconds per tick
    horizon: float                  # last sim time to publish
    stale_timeout: float            # wall seconds
    expected_agents: int = 0        # wait for this many agents before the first tick (0: don't)
    start_timeout: float = START_TIMEOUT_S   # wall seconds to wait for expected_agents
    index: int = 0                  # current tick index; sim time = index * tick
    reported: dict = field(default_factory=dict)   # agent key → newest stamp
    stale: set = field(default_factory=set)
    released_at: float | None = None
    required: frozenset = frozenset()

    @property
    def now(self) -> float:
        return self.index * self.tick

    @property
    def finished(self) -> bool:
        return self.now >= self.horizon - 1e-9 * max(self.tick, 1.0)

    def report(self, agent: str, stamp: float) -> None:
        self.reported[agent] = max(stamp, self.reported.get(agent, float('-inf')))
        if stamp >= self.now - 1e-9:
            self.stale.discard(agent)

    def waiting_for(self) -> list:
        """Live agents and required participants that have not yet reported the current tick."""
        behind = {a for a, s in self.reported.items() if a not in self.stale and s < self.now - 1e-9}
        behind.update(r for r in self.required if self.reported.get(r, float('-inf')) < self.now - 1e-9)
        return sorted(behind)

    def ready_to_start(self, wall_elapsed: float) -> bool:
        agents = len(set(self.reported) - self.required)
        return agents >= self.expected_agents or wall_elapsed >= self.start_timeout

    def complete(self, wall_now: float) -> bool:
        """Has everyone live reported the current tick? Marks late agents (never a required
        participant) stale after the timeout."""
        pending = self.waiting_for()
        if pending and self.released_at is not None and wall_now - self.released_at >= self.stale_timeout:
            self.stale.update(a for a in pending if a not in self.required)
            pending = [a for a in pending if a in self.required]
        return not pending

    def advance(self, wall_now: float) -> None:
        self.index += 1
        self.released_at = wall_now

    def try_advance(self, wall_now: float) -> bool:
        """Advance one tick if everyone live has reported (or timed out); returns True if advanced."""
        if self.finished or not self.complete(wall_now):
            return False
        self.advance(wall_now)
        return True
