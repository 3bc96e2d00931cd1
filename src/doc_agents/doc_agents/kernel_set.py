"""Kernel set S_i of one agent (dissertation 5.1.1), stored as a numpy array of rows.

A row is ``⟨id, stamp, x, y, θ, v⟩`` (float64, shape (6,); the layout is doc_msgs_py.kernels'); ``id`` is an integer agent id stored as
float64 (exact up to 2**53), ``stamp`` the time the position was measured, ``θ``/``v`` the direction
and magnitude of the agent's inertial velocity at that time (heading and speed for a unicycle without
currents), used to predict the kernel forward (5.1). With H = c·I and w = 1/N_i for every kernel
(5.1.1), the bandwidth and weight need not travel: a row is all an agent needs to rebuild a kernel.

Merge rule: per id the newest stamp wins. Equal stamps with different contents (only possible from a
faulty or hostile sender) are resolved by the lexicographic maximum of (x, y, θ, v), so the result
never depends on the order rows arrive in: merging is idempotent, commutative and associative, hence
tolerant of duplicates, reordering and loss (a lost message only delays knowledge; a later message
carrying a newer row supersedes it).

Ageing: entries whose stamp is older than ``max_age`` are **dropped**, not down-weighted. The paper's
estimator (5.10) has equal weights 1/N_i; a down-weighted stale kernel would break that and still put
mass where the agent no longer is, and a dead agent must disappear from N_i so the estimate stays a
density of the live swarm. The own entry is never aged out and never overwritten by foreign rows.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from doc_msgs_py.kernels import ID, SPEED, STAMP, THETA, X, Y, as_rows, empty_rows

MAX_ID = 2 ** 31 - 1
_HASH_MASK = np.uint64(2 ** 53 - 1)     # digest hash fits a float64 exactly (it travels in a header)


def valid_row_mask(rows: np.ndarray) -> np.ndarray:
    """(n,) True for rows that are finite, have an integer id in [0, MAX_ID] and a speed ≥ 0."""
    ids = rows[:, ID]
    return (np.isfinite(rows).all(axis=1) & (ids >= 0) & (ids <= MAX_ID)
            & (ids == np.floor(ids)) & (rows[:, SPEED] >= 0))


IMPLAUSIBLE = ('ok', 'malformed', 'foreign_id', 'future_stamp', 'outside_workspace')


def implausible_row_codes(rows: np.ndarray, roster_size: int, latest_stamp: float, bounds,
                          margin: float) -> np.ndarray:
    """(n,) index into :data:`IMPLAUSIBLE` per row (0: plausible; the first failing check decides).

    After the form (:func:`valid_row_mask`, code 1): a row is about a robot of the run's
    closed roster (id in [0, ``roster_size``)), stamped no later than ``latest_stamp`` (the
    receiver's time plus the clock's tolerance: nobody can have measured a position in the future),
    and inside the workspace ``bounds`` (x_min, x_max, y_min, y_max) widened by ``margin``. A hostile
    row failing any of these would otherwise win every merge of its id (newest stamp wins) or put
    mass of ℘̂ (5.10) where no robot can be.
    """
    code = np.where(valid_row_mask(rows), 0, 1)
    ids = rows[:, ID]
    code[(code == 0) & ~((ids >= 0) & (ids < roster_size))] = 2
    code[(code == 0) & ~(rows[:, STAMP] <= latest_stamp)] = 3
    x_min, x_max, y_min, y_max = bounds
    inside = ((rows[:, X] >= x_min - margin) & (rows[:, X] <= x_max + margin)
              & (rows[:, Y] >= y_min - margin) & (rows[:, Y] <= y_max + margin))
    code[(code == 0) & ~inside] = 4
    return code


def _sorted_unique(rows: np.ndarray) -> bool:
    """True if the ids strictly increase (a kernel set's own order: nothing to deduplicate)."""
    return rows.shape[0] <= 1 or bool((rows[1:, ID] > rows[:-1, ID]).all())


def newest_per_id(rows: np.ndarray) -> np.ndarray:
    """One row per id, the newest stamp (ties: lexicographic max of x, y, θ, v); sorted by id."""
    if _sorted_unique(rows):
        return rows.copy()
    # Sorting by (id, stamp) decides unless one id has two different rows with its newest stamp
    # (only a faulty or hostile sender): then sort by the full key.
    ordered = rows[np.lexsort((rows[:, STAMP], rows[:, ID]))]
    last_of_id = np.r_[ordered[1:, ID] != ordered[:-1, ID], True]
    clash = (~last_of_id[:-1] & (ordered[1:, STAMP] == ordered[:-1, STAMP])
             & (ordered[1:] != ordered[:-1]).any(axis=1))
    if clash.any():
        key = (rows[:, SPEED], rows[:, THETA], rows[:, Y], rows[:, X], rows[:, STAMP], rows[:, ID])
        ordered = rows[np.lexsort(key)]
    return ordered[last_of_id]


def _wins(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) True where row a replaces row b of the same id: newer stamp, or equal stamp and
    lexicographically larger (x, y, θ, v) — the order :func:`newest_per_id` keeps."""
    wins = np.zeros(a.shape[0], bool)
    undecided = np.ones(a.shape[0], bool)
    for col in (STAMP, X, Y, THETA, SPEED):
        wins |= undecided & (a[:, col] > b[:, col])
        undecided &= a[:, col] == b[:, col]
    return wins


def merge_into(mine: np.ndarray, incoming: np.ndarray) -> tuple:
    """(merged, changed): ``mine`` (sorted, unique ids) merged with ``incoming`` (any rows), and how
    many ids were added or replaced. Equal to :func:`merge_rows` (a test checks), in
    O(n + m log n) with a sort of the m incoming rows only, not of all n + m."""
    inc = newest_per_id(incoming)
    if mine.shape[0] == 0 or inc.shape[0] == 0:
        return (inc if mine.shape[0] == 0 else mine), int(inc.shape[0] if mine.shape[0] == 0 else 0)
    pos = np.searchsorted(mine[:, ID], inc[:, ID])
    known = pos < mine.shape[0]
    known[known] = mine[pos[known], ID] == inc[known, ID]
    replace = np.zeros_like(known)
    replace[known] = _wins(inc[known], mine[pos[known]])
    changed = int(replace.sum() + (~known).sum())
    if not changed:
        return mine, 0
    out = mine.copy()
    out[pos[replace]] = inc[replace]
    if (~known).any():
        out = np.insert(out, pos[~known], inc[~known], axis=0)
    return out, changed


def merge_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The merge of two row sets: newest per id over their union, sorted by id."""
    return newest_per_id(np.concatenate([as_rows(a), as_rows(b)]))


def rows_newer_than(mine: np.ndarray, theirs: np.ndarray) -> np.ndarray:
    """Rows of ``mine`` (sorted, unique ids) whose id is absent from ``theirs`` or whose stamp is newer.

    This is what a push-pull partner replies with: exactly what the sender lacks.
    """
    theirs = as_rows(theirs)
    theirs = theirs if _sorted_unique(theirs) else newest_per_id(theirs)
    if theirs.shape[0] == 0 or mine.shape[0] == 0:
        return mine.copy()
    pos = np.clip(np.searchsorted(theirs[:, ID], mine[:, ID]), 0, theirs.shape[0] - 1)
    known = theirs[pos, ID] == mine[:, ID]
    newer = ~known | (mine[:, STAMP] > theirs[pos, STAMP])
    return mine[newer]


def _mix64(z: np.ndarray) -> np.ndarray:
    """splitmix64 finaliser (vectorised; uint64 arithmetic wraps modulo 2**64 by design)."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


def rows_digest(rows: np.ndarray) -> tuple:
    """Digest ``(count, hash)`` of the (id, stamp) pairs of a deduplicated row set.

    The hash is an order-independent sum of mixed (id, stamp bits) modulo 2**64, truncated to 53 bits
    so that both numbers are exact in a float64 message header. Equal digests mean, up to a 2**-53
    collision chance, that two agents hold the same kernels with the same stamps.
    """
    if rows.shape[0] == 0:
        return (0, 0)
    ids = rows[:, ID].astype(np.uint64)
    stamps = np.ascontiguousarray(rows[:, STAMP]).view(np.uint64)
    with np.errstate(over='ignore'):
        mixed = _mix64(_mix64(ids + np.uint64(0x9E3779B97F4A7C15)) ^ stamps)
        total = np.bitwise_and(mixed.sum(dtype=np.uint64), _HASH_MASK)
    return (int(rows.shape[0]), int(total))


@dataclass
class MergeStats:
    """What one :meth:`KernelSet.merge` did with the rows it was given."""
    offered: int = 0          # rows handed in
    invalid: int = 0          # malformed rows (non-finite, bad id, negative speed)
    about_self: int = 0       # rows about this agent (own entry is authoritative)
    too_old: int = 0          # older than max_age
    from_future: int = 0      # stamped more than max_future ahead of now
    updated: int = 0          # ids that were unknown or got a newer stamp


class KernelSet:
    """S_i: the rows one agent knows, sorted by id, own row always present once set.

    ``max_age``: entries with ``now − stamp > max_age`` are dropped (see module docstring).
    ``max_future``: rows stamped more than this ahead of ``now`` are rejected (a clock-skewed or
    hostile row would otherwise win every merge forever). Both in the caller's time unit.
    """

    def __init__(self, own_id: int, max_age: float = np.inf, max_future: float = np.inf):
        if not 0 <= int(own_id) <= MAX_ID:
            raise ValueError(f'own_id must be in [0, {MAX_ID}], got {own_id}')
        self.own_id = int(own_id)
        self.max_age = float(max_age)
        self.max_future = float(max_future)
        self._rows = empty_rows()
        self._version = 0
        self._digest_cache = (-1, (0, 0))

    # -- reading -------------------------------------------------------------------------------
    @property
    def rows(self) -> np.ndarray:
        """A copy of the rows (n, 6), sorted by id."""
        return self._rows.copy()

    def view(self) -> np.ndarray:
        """The internal rows array, read-only (no copy; do not keep it across merges)."""
        out = self._rows.view()
        out.flags.writeable = False
        return out

    def __len__(self) -> int:
        return self._rows.shape[0]

    @property
    def version(self) -> int:
        """Incremented on every change of the stored rows."""
        return self._version

    def own_row(self) -> np.ndarray | None:
        idx = self._index_of(self.own_id)
        return None if idx is None else self._rows[idx].copy()

    def digest(self) -> tuple:
        """:func:`rows_digest` of the current rows (cached per version)."""
        if self._digest_cache[0] != self._version:
            self._digest_cache = (self._version, rows_digest(self._rows))
        return self._digest_cache[1]

    def _index_of(self, agent_id: int):
        ids = self._rows[:, ID]
        i = int(np.searchsorted(ids, agent_id))
        return i if i < ids.size and ids[i] == agent_id else None

    # -- writing -------------------------------------------------------------------------------
    def set_own(self, stamp: float, x: float, y: float, theta: float, speed: float) -> None:
        """Write this agent's own row (always authoritative, whatever its stamp)."""
        row = np.array([self.own_id, stamp, x, y, theta, speed], dtype=float)
        idx = self._index_of(self.own_id)
        if idx is None:
            self._rows = newest_per_id(np.concatenate([self._rows, row[None]]))
        else:
            self._rows[idx] = row
        self._version += 1

    def merge(self, rows, now: float | None = None) -> MergeStats:
        """Merge foreign rows (newest stamp wins); returns what was accepted and rejected.

        ``now`` enables the age and future checks on incoming rows and ages out stored entries.
        """
        incoming = as_rows(rows)
        stats = MergeStats(offered=incoming.shape[0])
        valid = valid_row_mask(incoming)
        stats.invalid = int((~valid).sum())
        incoming = incoming[valid]
        self_rows = incoming[:, ID] == self.own_id
        stats.about_self = int(self_rows.sum())
        incoming = incoming[~self_rows]
        if now is not None:
            old = now - incoming[:, STAMP] > self.max_age
            future = incoming[:, STAMP] - now > self.max_future
            stats.too_old, stats.from_future = int(old.sum()), int(future.sum())
            incoming = incoming[~old & ~future]
        if incoming.shape[0]:
            merged, stats.updated = merge_into(self._rows, incoming)
            if stats.updated:
                self._rows = merged
                self._version += 1
        if now is not None:
            self.age_out(now)
        return stats

    def age_out(self, now: float) -> int:
        """Drop foreign entries older than ``max_age`` at time ``now``; returns how many."""
        stale = (now - self._rows[:, STAMP] > self.max_age) & (self._rows[:, ID] != self.own_id)
        n = int(stale.sum())
        if n:
            self._rows = self._rows[~stale]
            self._version += 1
        return n
