"""Codecs between DOC swarm domain objects and standard ROS 2 messages, both directions.

Decoding is strict: anything malformed raises a :class:`DecodeError` subclass whose message names
the problem; no decoder ever returns a silently wrong value. All quantities are SI (REP-103).

Wire formats (std_msgs/Float64MultiArray keeps ``data[:layout.data_offset]`` as a header):

* density plan — dims ``t, y, x`` (sizes K+1, ny, nx; row-major strides); header
  ``[format=1, plan_version, planner_id, x_min, x_max, y_min, y_max, t_0 … t_K]`` (m, s; planner_id:
  the run's planner, 0 = unnamed, see README "Faults"); data after the header is
  ℘*(x, t_k) in 1/m² at cell centres (cell i, j centred at x_min + (j + ½)dx, y_min + (i + ½)dy).
* plan velocity — dims ``interval, component, y, x`` (sizes K, 2, ny, nx); the plan's header
  (same grid, times and plan_version as the density plan it belongs to); data the planner's control
  u*(x, t) in m/s (components x, y; currents excluded) on interval [t_k, t_{k+1}) at the cell centres.
* kernel message (gossip; the record is :class:`doc_msgs_py.kernels.KernelMessage`) — dims ``kernel,
  field`` (sizes n, 6); header
  ``[format=1, kind, sender_id, dest_id, sender_x, sender_y, stamp, digest_count, digest_hash, seq]``;
  rows ⟨id, stamp, x, y, θ, v⟩ (–, s, m, m, rad, m/s). kind 0 beacon, 1 push, 2 reply; dest_id −1 =
  broadcast; the digest (number of kernels the sender holds, 53-bit hash of their ids and stamps)
  lets receivers tell whether the sender may know something they don't; seq counts the sender's
  messages on that topic (0, 1, 2, …), so a receiver counts the messages it missed (queue overflow).
* agent state — nav_msgs/Odometry in frame ``map``: pose (m, yaw quaternion), twist in the body frame
  (linear.x = speed m/s, angular.z = turn rate rad/s), header.stamp = the sim tick it completes.
* key/value reports (scores, planner status) — diagnostic_msgs/DiagnosticArray with one status whose
  values are ``repr`` floats, so they round-trip exactly and stay readable in ``ros2 topic echo``.
"""
from __future__ import annotations

import array
import math
from dataclasses import dataclass

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import OccupancyGrid, Odometry
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from doc_msgs_py.kernels import KERNEL_FIELDS, KERNEL_HEADER, KINDS, KernelMessage

FORMAT_VERSION = 1.0
PLAN_HEADER = ('format', 'plan_version', 'planner_id', 'x_min', 'x_max', 'y_min', 'y_max')
MAX_PLANNER_ID = 2 ** 53
MAX_DIGEST_HASH = 2 ** 53
MAX_GRID_CELLS_PER_AXIS = 4096
MAX_PLAN_FRAMES = 100_000
MAX_PLAN_VALUES = 50_000_000
MAX_KERNEL_ROWS = 100_000
DENSITY_TOLERANCE = 1e-6       # allowed |∫℘ − 1| per frame and most negative ℘·cell area
MAP_FRAME = 'map'


class DecodeError(ValueError):
    """A message that cannot be turned into a valid domain object."""


class LayoutError(DecodeError):
    """Wrong dims, labels, offsets or sizes."""


class NonFiniteError(DecodeError):
    """NaN or infinity where a number is required."""


class DensityError(DecodeError):
    """A density that is negative or not normalised beyond tolerance."""


class SizeError(DecodeError):
    """A size beyond the sanity limits (protects nodes from absurd allocations)."""


class FieldError(DecodeError):
    """A field with an impossible value (unknown kind, non-integer id, bad quaternion, missing key)."""


# ---------------------------------------------------------------- time

def seconds_to_time(t: float) -> Time:
    """builtin_interfaces/Time from seconds (t ≥ 0), rounded to the nearest nanosecond."""
    total_ns = int(round(float(t) * 1e9))
    if total_ns < 0:
        raise ValueError(f'time must be non-negative, got {t}')
    return Time(sec=total_ns // 1_000_000_000, nanosec=total_ns % 1_000_000_000)


def time_to_seconds(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def encode_clock(t: float) -> Clock:
    return Clock(clock=seconds_to_time(t))


def decode_clock(msg: Clock) -> float:
    """Seconds of a /clock message, never raising (callers without a guard rely on that). Whether
    the message is acceptable is :class:`doc_msgs_py.runtime.GuardedClock`'s question."""
    return time_to_seconds(msg.clock)


def clock_is_malformed(msg: Clock) -> str | None:
    """Why a /clock message is not a valid Time (nanosec ≥ 10⁹), or None."""
    if not 0 <= msg.clock.nanosec < 1_000_000_000:
        return f'clock nanosec {msg.clock.nanosec} is not in [0, 1e9)'
    return None


# ---------------------------------------------------------------- density plan

@dataclass(frozen=True)
class DensityPlan:
    """℘*(x, t_k) on a cell-centred grid. SI units: m, s, 1/m²."""

    times: np.ndarray        # (K+1,)
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    density: np.ndarray      # (K+1, ny, nx)
    version: int = 0
    planner_id: int = 0      # which run's planner made it (0: not named)

    @property
    def nx(self) -> int:
        return self.density.shape[2]

    @property
    def ny(self) -> int:
        return self.density.shape[1]

    @property
    def cell_area(self) -> float:
        return (self.x_max - self.x_min) / self.nx * (self.y_max - self.y_min) / self.ny

    @property
    def x(self) -> np.ndarray:
        return self.x_min + (np.arange(self.nx) + 0.5) * (self.x_max - self.x_min) / self.nx

    @property
    def y(self) -> np.ndarray:
        return self.y_min + (np.arange(self.ny) + 0.5) * (self.y_max - self.y_min) / self.ny


def _dims(labels, sizes):
    dims, stride = [], int(np.prod(sizes))
    for label, size in zip(labels, sizes):
        dims.append(MultiArrayDimension(label=label, size=int(size), stride=int(stride)))
        stride //= max(int(size), 1)
    return dims


def _checked_layout(msg: Float64MultiArray, labels, what: str):
    """Validate a Float64MultiArray's layout; return (header, body reshaped)."""
    dims = msg.layout.dim
    got = [d.label for d in dims]
    if got != list(labels):
        raise LayoutError(f'{what}: dims must be labelled {list(labels)}, got {got}')
    sizes = [int(d.size) for d in dims]
    expected_strides = [d.stride for d in _dims(labels, sizes)]
    if [int(d.stride) for d in dims] != expected_strides:
        raise LayoutError(f'{what}: strides {[d.stride for d in dims]} are not row-major for sizes {sizes}')
    data = np.asarray(msg.data, dtype=float)
    offset = int(msg.layout.data_offset)
    if offset + int(np.prod(sizes)) != data.size:
        raise LayoutError(f'{what}: data has {data.size} values, layout says '
                          f'{offset} header + {int(np.prod(sizes))} = {offset + int(np.prod(sizes))}')
    if not np.all(np.isfinite(data)):
        bad = int(np.flatnonzero(~np.isfinite(data))[0])
        raise NonFiniteError(f'{what}: non-finite value at data[{bad}]')
    return data[:offset], data[offset:].reshape(sizes)


def _encode_plan_array(plan, labels, values) -> Float64MultiArray:
    """The plan header (format, version, grid bounds, times) followed by ``values`` with dims ``labels``."""
    values = np.asarray(values, dtype=float)
    header = [FORMAT_VERSION, float(plan.version), float(plan.planner_id), plan.x_min, plan.x_max, plan.y_min,
              plan.y_max]
    msg = Float64MultiArray()
    msg.layout.dim = _dims(labels, values.shape)
    msg.layout.data_offset = len(header) + len(plan.times)
    msg.data = np.concatenate([header, np.asarray(plan.times, float), values.ravel()]).tolist()
    return msg


def encode_plan(plan: DensityPlan) -> Float64MultiArray:
    return _encode_plan_array(plan, ('t', 'y', 'x'), plan.density)


def _check_plan_sizes(frames: int, ny: int, nx: int, what: str) -> None:
    if min(frames, ny, nx) < 1:
        raise LayoutError(f'{what}: every dimension must be at least 1, got {frames}, y={ny}, x={nx}')
    if nx > MAX_GRID_CELLS_PER_AXIS or ny > MAX_GRID_CELLS_PER_AXIS or frames > MAX_PLAN_FRAMES \
            or frames * ny * nx > MAX_PLAN_VALUES:
        raise SizeError(f'{what}: absurd size {frames} frames, y={ny}, x={nx}')


def _decode_plan_header(header: np.ndarray, n_times: int, what: str) -> dict:
    """The shared header of /doc/plan and /doc/plan/velocity → DensityPlan/PlanVelocity fields."""
    if header.size != len(PLAN_HEADER) + n_times:
        raise LayoutError(f'{what}: header must hold {len(PLAN_HEADER)} fields + {n_times} times, '
                          f'got {header.size} values')
    if header[0] != FORMAT_VERSION:
        raise FieldError(f'{what}: unsupported format {header[0]!r}, expected {FORMAT_VERSION}')
    version = header[1]
    if version != int(version) or version < 0:
        raise FieldError(f'{what}: plan_version must be a non-negative integer, got {version!r}')
    planner_id = header[2]
    if planner_id != int(planner_id) or not 0 <= planner_id < MAX_PLANNER_ID:
        raise FieldError(f'{what}: planner_id must be an integer in [0, 2^53), got {planner_id!r}')
    x_min, x_max, y_min, y_max = header[3:7]
    if not (x_max > x_min and y_max > y_min):
        raise FieldError(f'{what}: empty workspace x=[{x_min}, {x_max}], y=[{y_min}, {y_max}]')
    times = header[7:]
    if np.any(np.diff(times) <= 0):
        raise FieldError(f'{what}: times must be strictly increasing, got {times.tolist()}')
    return dict(times=times.copy(), x_min=float(x_min), x_max=float(x_max), y_min=float(y_min),
                y_max=float(y_max), version=int(version), planner_id=int(planner_id))


def decode_plan(msg: Float64MultiArray) -> DensityPlan:
    dims = msg.layout.dim
    if len(dims) == 3:
        _check_plan_sizes(*(int(d.size) for d in dims), 'plan')
    header, density = _checked_layout(msg, ('t', 'y', 'x'), 'plan')
    plan = DensityPlan(density=density.copy(), **_decode_plan_header(header, density.shape[0], 'plan'))
    most_negative = float(density.min()) * plan.cell_area
    if most_negative < -DENSITY_TOLERANCE:
        raise DensityError(f'plan: negative density {density.min():.3g} 1/m² (mass {most_negative:.3g})')
    mass = density.sum(axis=(1, 2)) * plan.cell_area
    worst = int(np.argmax(np.abs(mass - 1.0)))
    if abs(mass[worst] - 1.0) > DENSITY_TOLERANCE:
        raise DensityError(f'plan: frame {worst} integrates to {mass[worst]:.9g}, not 1')
    return plan


def from_other_planner(message, run_planner_id: int) -> bool:
    """Is this plan (or plan velocity) foreign? With the run's ``planner_id`` set (non-zero), one
    carrying another id is rejected whatever its version (README "Whose plan")."""
    return bool(run_planner_id) and message.planner_id != run_planner_id


@dataclass(frozen=True)
class PlanVelocity:
    """The planner's control u*(x, t) of plan ``version``: ``velocity`` (K, 2, ny, nx) in m/s on
    interval [t_k, t_{k+1}), on the grid and ``times`` (K+1,) of that plan."""

    times: np.ndarray
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    velocity: np.ndarray
    version: int = 0
    planner_id: int = 0

    def belongs_to(self, plan: DensityPlan) -> bool:
        """Same version, planner, grid and times as ``plan``."""
        return (self.version == plan.version and self.planner_id == plan.planner_id
                and self.velocity.shape[2:] == plan.density.shape[1:]
                and self.velocity.shape[0] + 1 == plan.density.shape[0]
                and np.allclose(self.times, plan.times)
                and np.allclose([self.x_min, self.x_max, self.y_min, self.y_max],
                                [plan.x_min, plan.x_max, plan.y_min, plan.y_max]))


def encode_plan_velocity(plan: PlanVelocity) -> Float64MultiArray:
    return _encode_plan_array(plan, ('interval', 'component', 'y', 'x'), plan.velocity)


def decode_plan_velocity(msg: Float64MultiArray) -> PlanVelocity:
    dims = msg.layout.dim
    if len(dims) == 4:
        k, components, ny, nx = (int(d.size) for d in dims)
        if components != 2:
            raise LayoutError(f'plan velocity: component dimension must have size 2, got {components}')
        _check_plan_sizes(k, ny, nx, 'plan velocity')
    header, velocity = _checked_layout(msg, ('interval', 'component', 'y', 'x'), 'plan velocity')
    return PlanVelocity(velocity=velocity.copy(),
                        **_decode_plan_header(header, velocity.shape[0] + 1, 'plan velocity'))


def encode_plan_frame_grid(plan: DensityPlan, k: int, stamp: float = 0.0) -> OccupancyGrid:
    """Frame k as an OccupancyGrid (0..100 scaled to the frame's maximum) for rviz/Foxglove.

    OccupancyGrid has square cells: the resolution is dx; with dx ≠ dy the picture is stretched.
    """
    frame = np.asarray(plan.density[k])
    peak = frame.max()
    scaled = np.zeros(frame.shape, dtype=np.int8) if peak <= 0 else \
        np.rint(100.0 * frame / peak).astype(np.int8)
    msg = OccupancyGrid()
    msg.header.frame_id = MAP_FRAME
    msg.header.stamp = seconds_to_time(stamp)
    msg.info.resolution = float((plan.x_max - plan.x_min) / plan.nx)
    msg.info.width, msg.info.height = plan.nx, plan.ny
    msg.info.origin.position.x, msg.info.origin.position.y = plan.x_min, plan.y_min
    msg.info.origin.orientation.w = 1.0
    msg.data = scaled.ravel().tolist()
    return msg


# ---------------------------------------------------------------- kernel messages (gossip)

def encode_kernel_message(message: KernelMessage) -> Float64MultiArray:
    rows = np.asarray(message.rows, dtype=float).reshape(-1, len(KERNEL_FIELDS))
    header = [FORMAT_VERSION, float(message.kind), float(message.sender_id), float(message.dest_id),
              float(message.sender_xy[0]), float(message.sender_xy[1]), float(message.stamp),
              float(message.digest[0]), float(message.digest[1]), float(message.seq)]
    msg = Float64MultiArray()
    msg.layout.dim = _dims(('kernel', 'field'), rows.shape)
    msg.layout.data_offset = len(header)
    # array('d') from the bytes: rclpy keeps it as is, 25× faster than a list for 1000 rows (encode
    # + serialise 3.6 → 0.2 ms; README "Benchmarks")
    msg.data = array.array('d', np.concatenate([header, rows.ravel()]).astype(float).tobytes())
    return msg


def _is_integral(values) -> bool:
    values = np.asarray(values)
    return bool(np.all(values == np.round(values)))


def decode_kernel_message(msg: Float64MultiArray) -> KernelMessage:
    dims = msg.layout.dim
    if len(dims) == 2 and int(dims[0].size) > MAX_KERNEL_ROWS:
        raise SizeError(f'kernel message: {dims[0].size} rows exceeds {MAX_KERNEL_ROWS}')
    if len(dims) == 2 and int(dims[1].size) != len(KERNEL_FIELDS):
        raise LayoutError(f'kernel message: rows must have {len(KERNEL_FIELDS)} fields '
                          f'{KERNEL_FIELDS}, got {dims[1].size}')
    header, rows = _checked_layout(msg, ('kernel', 'field'), 'kernel message')
    if header.size != len(KERNEL_HEADER):
        raise LayoutError(f'kernel message: header must hold {KERNEL_HEADER}, got {header.size} values')
    if header[0] != FORMAT_VERSION:
        raise FieldError(f'kernel message: unsupported format {header[0]!r}')
    kind, sender, dest = header[1], header[2], header[3]
    if kind not in KINDS:
        raise FieldError(f'kernel message: unknown kind {kind!r}')
    if not _is_integral([sender, dest]) or sender < 0 or dest < -1:
        raise FieldError(f'kernel message: bad sender/dest ids {sender!r}/{dest!r}')
    digest = header[7:9]
    if not _is_integral(digest) or digest.min() < 0 or digest[1] >= MAX_DIGEST_HASH:
        raise FieldError(f'kernel message: bad digest {digest.tolist()!r}')
    if not _is_integral(header[9:10]) or not 0 <= header[9] < MAX_DIGEST_HASH:
        raise FieldError(f'kernel message: bad seq {header[9]!r}')
    if rows.size and (not _is_integral(rows[:, 0]) or rows[:, 0].min() < 0):
        raise FieldError('kernel message: kernel ids must be non-negative integers')
    if rows.size and rows[:, 5].min() < 0:
        raise FieldError('kernel message: kernel speed v must be non-negative')
    return KernelMessage(kind=int(kind), sender_id=int(sender), dest_id=int(dest),
                         sender_xy=(float(header[4]), float(header[5])), stamp=float(header[6]),
                         rows=rows.copy(), digest=(int(digest[0]), int(digest[1])), seq=int(header[9]))


# ---------------------------------------------------------------- agent state

@dataclass(frozen=True)
class AgentState:
    """A robot's pose and velocity at sim time ``stamp`` (s, m, rad, m/s, rad/s).

    ``speed`` and ``lateral_speed`` are the velocity over ground in the body frame (REP-103: x
    forward, y left; the Odometry twist is in ``child_frame_id``). With currents a robot's velocity
    over ground is not along its heading, so both are needed to recover it (:meth:`map_velocity`).
    """

    stamp: float
    x: float
    y: float
    theta: float
    speed: float
    turn_rate: float
    lateral_speed: float = 0.0

    @classmethod
    def with_map_velocity(cls, stamp: float, x: float, y: float, theta: float, velocity, turn_rate: float):
        """The state of a robot whose velocity over ground is ``velocity`` (vx, vy) in the map frame."""
        c, s = math.cos(theta), math.sin(theta)
        vx, vy = (float(v) for v in velocity)
        return cls(stamp, x, y, theta, speed=c * vx + s * vy, turn_rate=turn_rate, lateral_speed=c * vy - s * vx)

    def map_velocity(self) -> tuple:
        """The velocity over ground in the map frame (m/s)."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return (c * self.speed - s * self.lateral_speed, s * self.speed + c * self.lateral_speed)


def encode_agent_state(state: AgentState, child_frame: str = 'base_link') -> Odometry:
    msg = Odometry()
    msg.header.frame_id = MAP_FRAME
    msg.header.stamp = seconds_to_time(state.stamp)
    msg.child_frame_id = child_frame
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(state.x), float(state.y)
    msg.pose.pose.orientation.z = math.sin(state.theta / 2.0)
    msg.pose.pose.orientation.w = math.cos(state.theta / 2.0)
    msg.twist.twist.linear.x = float(state.speed)
    msg.twist.twist.linear.y = float(state.lateral_speed)
    msg.twist.twist.angular.z = float(state.turn_rate)
    return msg


def decode_agent_state(msg: Odometry) -> AgentState:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    twist = msg.twist.twist
    values = [p.x, p.y, p.z, q.x, q.y, q.z, q.w, twist.linear.x, twist.linear.y, twist.angular.z]
    if not all(math.isfinite(v) for v in values):
        raise NonFiniteError('agent state: non-finite pose or twist')
    if msg.header.frame_id != MAP_FRAME:
        raise FieldError(f'agent state: frame must be {MAP_FRAME!r}, got {msg.header.frame_id!r}')
    norm = math.sqrt(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2)
    if abs(norm - 1.0) > 1e-6 or abs(q.x) > 1e-9 or abs(q.y) > 1e-9:
        raise FieldError('agent state: orientation must be a unit yaw quaternion')
    theta = 2.0 * math.atan2(q.z, q.w)
    theta = math.atan2(math.sin(theta), math.cos(theta))
    return AgentState(stamp=time_to_seconds(msg.header.stamp), x=p.x, y=p.y, theta=theta,
                      speed=twist.linear.x, turn_rate=twist.angular.z, lateral_speed=twist.linear.y)


# ---------------------------------------------------------------- key/value reports

LEVELS = {'ok': DiagnosticStatus.OK, 'warn': DiagnosticStatus.WARN, 'error': DiagnosticStatus.ERROR}


@dataclass(frozen=True)
class KeyValueReport:
    """A named set of numbers with a level and a one-line message (scores, planner status)."""

    name: str
    values: dict
    level: str = 'ok'
    message: str = ''


def encode_report(report: KeyValueReport, stamp: float = 0.0) -> DiagnosticArray:
    status = DiagnosticStatus(level=LEVELS[report.level], name=report.name, message=report.message)
    status.values = [KeyValue(key=str(k), value=repr(float(v))) for k, v in report.values.items()]
    msg = DiagnosticArray()
    msg.header.stamp = seconds_to_time(stamp)
    msg.status = [status]
    return msg


def decode_report(msg: DiagnosticArray, required=()) -> KeyValueReport:
    if len(msg.status) != 1:
        raise LayoutError(f'report: expected exactly one status, got {len(msg.status)}')
    status = msg.status[0]
    level = {v: k for k, v in LEVELS.items()}.get(status.level)
    if level is None:
        raise FieldError(f'report: unknown level {status.level!r}')
    values = {}
    for kv in status.values:
        try:
            value = float(kv.value)
        except ValueError:
            raise FieldError(f'report: value of {kv.key!r} is not a number: {kv.value!r}') from None
        if not math.isfinite(value) and not math.isinf(value):
            raise NonFiniteError(f'report: value of {kv.key!r} is NaN')
        values[kv.key] = value
    missing = [k for k in required if k not in values]
    if missing:
        raise FieldError(f'report {status.name!r}: missing keys {missing}')
    return KeyValueReport(name=status.name, values=values, level=level, message=status.message)


# ---------------------------------------------------------------- density estimate (replanning)

ESTIMATE_HEADER = ('format', 't', 'agents_alive', 'agents_lost', 'x_min', 'x_max', 'y_min', 'y_max')


@dataclass(frozen=True)
class DensityEstimate:
    """The monitor's ℘̂ (KDE of the robots heard at tick ``t``, on the plan grid's cell centres,
    1/m², integrating to 1) and how many robots it is made of; SI."""

    t: float
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    density: np.ndarray      # (ny, nx)
    agents_alive: int
    agents_lost: int


def encode_density_estimate(estimate: DensityEstimate) -> Float64MultiArray:
    values = np.asarray(estimate.density, dtype=float)
    header = [FORMAT_VERSION, float(estimate.t), float(estimate.agents_alive), float(estimate.agents_lost),
              estimate.x_min, estimate.x_max, estimate.y_min, estimate.y_max]
    msg = Float64MultiArray()
    msg.layout.dim = _dims(('y', 'x'), values.shape)
    msg.layout.data_offset = len(header)
    msg.data = np.concatenate([header, values.ravel()]).tolist()
    return msg


def decode_density_estimate(msg: Float64MultiArray) -> DensityEstimate:
    """Layout ``y, x`` with the ESTIMATE_HEADER; t ≥ 0, counts non-negative integers, at least one
    robot alive, a non-empty workspace, ℘̂ ≥ 0 integrating to 1 (DENSITY_TOLERANCE)."""
    dims = msg.layout.dim
    if len(dims) == 2:
        _check_plan_sizes(1, int(dims[0].size), int(dims[1].size), 'estimate')
    header, density = _checked_layout(msg, ('y', 'x'), 'estimate')
    if header.size != len(ESTIMATE_HEADER):
        raise LayoutError(f'estimate: header must hold {ESTIMATE_HEADER}, got {header.size} values')
    if header[0] != FORMAT_VERSION:
        raise FieldError(f'estimate: unsupported format {header[0]!r}')
    t, alive, lost = header[1:4]
    if t < 0:
        raise FieldError(f'estimate: negative time {t!r}')
    if not _is_integral([alive, lost]) or alive < 1 or lost < 0:
        raise FieldError(f'estimate: robot counts must be integers, alive >= 1, lost >= 0; got {alive!r}, {lost!r}')
    x_min, x_max, y_min, y_max = (float(v) for v in header[4:8])
    if not (x_max > x_min and y_max > y_min):
        raise FieldError(f'estimate: empty workspace x=[{x_min}, {x_max}], y=[{y_min}, {y_max}]')
    area = (x_max - x_min) / density.shape[1] * (y_max - y_min) / density.shape[0]
    if density.min() * area < -DENSITY_TOLERANCE:
        raise DensityError(f'estimate: negative density {density.min():.3g} 1/m²')
    mass = float(density.sum()) * area
    if abs(mass - 1.0) > DENSITY_TOLERANCE:
        raise DensityError(f'estimate: integrates to {mass:.9g}, not 1')
    return DensityEstimate(float(t), x_min, x_max, y_min, y_max, density.copy(), int(alive), int(lost))
