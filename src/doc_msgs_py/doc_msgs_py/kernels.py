"""The gossip record, defined once (README "Topics", /doc/gossip/cell_<cx>_<cy>): a kernel row, the
kinds of message, and :class:`KernelMessage` — what an agent's gossip protocol produces and consumes
and what doc_msgs_py.codecs puts on the wire. Adding a field is a change here (and its header slot in
the codec): the protocol, the radio and the nodes all use this one class.

A row is ``⟨id, stamp, x, y, θ, v⟩`` (float64): the agent, the time its position was measured, the
position, and the direction and magnitude of its inertial velocity (dissertation 5.1.1; the kernel is
predicted forward with it, (5.1)). The same record is used in SI on the wire and in the scenario's own
units inside an agent's core: :meth:`KernelMessage.scaled` converts between them.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

KERNEL_FIELDS = ('id', 'stamp', 'x', 'y', 'theta', 'v')
ROW_WIDTH = len(KERNEL_FIELDS)
ID, STAMP, X, Y, THETA, SPEED = range(ROW_WIDTH)
ROW_BYTES = 8 * ROW_WIDTH
BEACON, PUSH, REPLY = 0, 1, 2          # the paper's push-pull gossip plus position beacons
KINDS = (BEACON, PUSH, REPLY)
BROADCAST = -1                          # dest_id of a message for every robot in range
KERNEL_HEADER = ('format', 'kind', 'sender_id', 'dest_id', 'sender_x', 'sender_y', 'stamp', 'digest_count',
                 'digest_hash', 'seq')


def empty_rows() -> np.ndarray:
    """A (0, 6) float64 array."""
    return np.empty((0, ROW_WIDTH), dtype=float)


def as_rows(rows) -> np.ndarray:
    """``rows`` as a 2-D float64 (n, 6) array; raises ValueError on any other shape."""
    arr = np.asarray(rows, dtype=float)
    if arr.ndim == 1 and arr.size == ROW_WIDTH:
        arr = arr[None, :]
    if arr.size == 0:
        return empty_rows()
    if arr.ndim != 2 or arr.shape[1] != ROW_WIDTH:
        raise ValueError(f'kernel rows must have shape (n, {ROW_WIDTH}), got {arr.shape}')
    return arr


def scale_rows(rows, length: float, time: float) -> np.ndarray:
    """Rows with positions × ``length``, stamps × ``time`` and speeds × length/time (a copy)."""
    out = np.array(as_rows(rows), dtype=float)
    out[:, STAMP] *= time
    out[:, [X, Y]] *= length
    out[:, SPEED] *= length / time
    return out


def wire_bytes(n_rows: int) -> int:
    """Payload bytes of a kernel message of ``n_rows`` rows: the header + 6 float64 values per row."""
    return 8 * (len(KERNEL_HEADER) + ROW_WIDTH * int(n_rows))


@dataclass(frozen=True)
class KernelMessage:
    """One gossip transmission: who sent it (``sender_id`` at ``sender_xy`` at time ``stamp``), to whom
    (``dest_id``, or :data:`BROADCAST`), the kernel ``rows``, the sender's kernel-set ``digest``
    (count, hash) when it sent it, and ``seq``, its message number on that topic (gaps: messages lost)."""

    kind: int
    sender_id: int
    dest_id: int
    sender_xy: tuple
    stamp: float
    rows: np.ndarray
    digest: tuple = (0, 0)
    seq: int = 0
    head: tuple = field(init=False, repr=False, compare=False)   # (kind, sender, dest, x, y, stamp)

    def __post_init__(self):
        # Normalise types once, at construction (a broadcast is delivered d times): receivers then
        # only check values. Raises ValueError/TypeError for a message that cannot be represented.
        set_ = object.__setattr__
        set_(self, 'kind', int(self.kind))
        set_(self, 'sender_id', int(self.sender_id))
        set_(self, 'dest_id', int(self.dest_id))
        set_(self, 'sender_xy', (float(self.sender_xy[0]), float(self.sender_xy[1])))
        set_(self, 'stamp', float(self.stamp))
        set_(self, 'rows', as_rows(self.rows))
        set_(self, 'digest', (int(self.digest[0]), int(self.digest[1])))
        set_(self, 'seq', int(self.seq))
        set_(self, 'head', (float(self.kind), float(self.sender_id), float(self.dest_id), *self.sender_xy,
                            self.stamp))

    @property
    def nbytes(self) -> int:
        """Wire size (:func:`wire_bytes`)."""
        return wire_bytes(self.rows.shape[0])

    def scaled(self, length: float, time: float) -> 'KernelMessage':
        """The same message with lengths × ``length`` and times × ``time`` (SI ↔ scenario units)."""
        return replace(self, sender_xy=(self.sender_xy[0] * length, self.sender_xy[1] * length),
                       stamp=self.stamp * time, rows=scale_rows(self.rows, length, time))
