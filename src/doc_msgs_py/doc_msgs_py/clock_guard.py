"""Clock authority (pure, no ROS): which /clock messages may move a node's time?

Only the run's sim_clock moves time. It publishes t_k = k·tick, one tick after the other (lockstep:
once the barrier releases; free: on a wall timer), and repeats t = 0 until the run starts. Any
other participant on the domain — a stray ``ros2 bag play --clock``, a simulator, a hostile node —
can publish on /clock too, and one far-future stamp would make every node jump to it (the monitor
then marks every robot lost and the run never reaches its horizon). :class:`ClockGuard` is the rule
every node applies before acting on a /clock message:

* ``repeat``   t equals the current time (the start announcement, a re-publication): accepted,
  time does not move;
* ``advance``  lockstep: t = t_prev + tick (± 1e-6 tick); free: 0 < t − t_prev ≤ max_step_ticks·tick
  (a free-running clock may be heard with gaps when a node is busy);
* rejected otherwise, with a reason: ``invalid`` (not finite or negative), ``beyond_horizon``
  (t > horizon + tick), ``backwards``, ``off_grid`` (lockstep: not a multiple of tick),
  ``too_far_ahead``.

Two ways of joining a running clock: a node that has accepted no /clock message at all (it
started after the run did) takes the first valid time within the horizon; and a node that lost
ticks (its subscription queue overflowed while it was stale) re-syncs forward after
``resync_after`` consecutive rejected messages each one tick after the previous one — a single
rogue message never forms such a run, the sim_clock's stream does. Time never re-syncs backwards.

The nodes do not use rclpy's TimeSource (``use_sim_time`` is not set): rclpy would move the node's
ROS clock on every /clock message with no check. Their time is the guard's ``now``.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

MODES = ('lockstep', 'free')
REJECT_REASONS = ('invalid', 'beyond_horizon', 'backwards', 'off_grid', 'too_far_ahead')
GRID_TOLERANCE = 1e-6          # in ticks
FREE_MAX_STEP_TICKS = 10       # free mode: a busy node may hear the clock with gaps this long


def ticks_ahead_allowed(mode: str) -> int:
    """How many ticks past a node's own time another node's stamp may plausibly be: lockstep, one
    tick (the neighbour already stepped the tick this node is about to) plus one of slack; free, the
    largest step the guard accepts."""
    return 2 if mode == 'lockstep' else FREE_MAX_STEP_TICKS


@dataclass
class ClockGuard:
    tick: float                          # sim seconds per tick
    horizon: float                       # last sim time of the run (s)
    mode: str = 'lockstep'
    max_step_ticks: int = FREE_MAX_STEP_TICKS   # free mode: largest forward step accepted
    resync_after: int = 3                # consecutive one-tick-apart rejections that re-sync
    now: float = 0.0                     # the node's current sim time (s)
    heard: bool = False                  # has any /clock message been accepted?
    rejected: Counter = field(default_factory=Counter)
    _run: list = field(default_factory=list)   # consecutive rejected times, one tick apart

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f'clock mode must be one of {MODES}, got {self.mode!r}')
        if not (self.tick > 0 and math.isfinite(self.tick)):
            raise ValueError(f'tick must be a positive number, got {self.tick}')

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def _reason(self, t: float) -> str | None:
        """None if ``t`` is the next expected time (or a repetition), else why not."""
        tol = GRID_TOLERANCE * self.tick
        if not math.isfinite(t) or t < 0:
            return 'invalid'
        if t > self.horizon + self.tick + tol:
            return 'beyond_horizon'
        if abs(t - self.now) <= tol:
            return None
        if t < self.now:
            return 'backwards'
        if self.mode == 'lockstep' and abs(t / self.tick - round(t / self.tick)) > GRID_TOLERANCE:
            return 'off_grid'
        if not self.heard:
            return None                  # joining a running clock (see module docstring)
        limit = 1 if self.mode == 'lockstep' else self.max_step_ticks
        return None if t - self.now <= limit * self.tick + tol else 'too_far_ahead'

    def check(self, t: float) -> str:
        """'advance', 'repeat' or 'rejected:<reason>'; on 'advance' ``now`` becomes ``t``."""
        t = float(t)
        reason = self._reason(t)
        if reason == 'too_far_ahead' and self._resyncs(t):
            reason = None
        if reason is not None:
            self.rejected[reason] += 1
            return f'rejected:{reason}'
        self._run.clear()
        self.heard = True
        if abs(t - self.now) <= GRID_TOLERANCE * self.tick:
            return 'repeat'
        self.now = t
        return 'advance'

    def _resyncs(self, t: float) -> bool:
        """Extend the run of one-tick-apart rejections by ``t``; True once it is long enough."""
        tol = GRID_TOLERANCE * self.tick
        if not self._run or abs(t - self._run[-1] - self.tick) > tol:
            self._run = [t]
        else:
            self._run.append(t)
        return len(self._run) >= self.resync_after
