"""The monitor's scoring rules (pure, no ROS): when may tick t be scored, and which robots are lost?

The monitor observes; it does not gate the swarm (the sim_clock's :class:`doc_agents.lockstep.LockstepBarrier`
does). Its rules (README "Running a scenario"):

* **Roster.** Before the first score it waits until ``expected`` robots have been heard, at most
  ``roster_timeout`` wall seconds after the first /clock tick.
* **Ready.** Tick t is scored once every live robot has a state for t (or a newer one).
* **Lost by the clock.** A robot whose newest state is older than t while the clock has moved
  ``LOST_AFTER_TICKS`` ticks past t is lost: in lockstep the sim_clock only does that after giving up
  on it.
* **Lost by wall time.** A robot without a state for the tick being waited on for ``stale_timeout``
  wall seconds is lost (the sim_clock may itself be waiting for this monitor's score, and at the
  horizon no later tick comes).
* A lost robot that reports again is live again (as the barrier's stale agents).
"""
from __future__ import annotations

from dataclasses import dataclass, field

LOST_AFTER_TICKS = 2
_EPS = 1e-6         # s: stamps are tick multiples; this only absorbs float round-off


@dataclass
class ScoreGate:
    tick: float                     # sim s per tick
    expected: int                   # robots to wait for before the first score
    roster_timeout: float           # wall s after the first /clock
    stale_timeout: float            # wall s without a state for the tick waited on
    newest: dict = field(default_factory=dict)      # robot key → newest state stamp (s)
    lost: set = field(default_factory=set)
    first_clock_wall: float | None = None
    waiting_since: tuple | None = None              # (tick waited on, wall time it became so)

    def heard(self, key: str, stamp: float) -> None:
        self.newest[key] = max(stamp, self.newest.get(key, float('-inf')))
        self.lost.discard(key)

    def clock_seen(self, wall_now: float) -> None:
        if self.first_clock_wall is None:
            self.first_clock_wall = wall_now

    def waiting_for_roster(self, scored_any: bool, wall_now: float) -> bool:
        if scored_any or len(self.newest) >= self.expected:
            return False
        return self.first_clock_wall is None or wall_now - self.first_clock_wall < self.roster_timeout

    def live(self) -> list:
        return sorted(k for k in self.newest if k not in self.lost)

    def _behind(self, t: float, has_state_at) -> list:
        """Live robots with no state for t and nothing newer."""
        return [k for k in self.live() if not has_state_at(k, t) and self.newest[k] < t - _EPS]

    def lose_behind_clock(self, t: float, latest_clock: float) -> list:
        """Robots newly lost because the clock moved LOST_AFTER_TICKS ticks past t without them."""
        if latest_clock < t + LOST_AFTER_TICKS * self.tick - _EPS:
            return []
        gone = [k for k in self.live() if self.newest[k] < t - _EPS]
        self.lost.update(gone)
        return gone

    def ready(self, t: float, has_state_at) -> bool:
        """Every live robot has a state for t or a newer one (and there is a live robot)."""
        return bool(self.live()) and not self._behind(t, has_state_at)

    def lose_stale(self, t: float | None, has_state_at, wall_now: float) -> list:
        """Robots newly lost after ``stale_timeout`` wall s waiting on tick ``t`` (None: nothing waited on)."""
        if t is None:
            self.waiting_since = None
            return []
        if self.waiting_since is None or self.waiting_since[0] != t:
            self.waiting_since = (t, wall_now)
            return []
        if wall_now - self.waiting_since[1] <= self.stale_timeout:
            return []
        gone = self._behind(t, has_state_at)
        self.lost.update(gone)
        return gone
