"""Every codec round-trips through a real rclpy publisher/subscriber, and every malformed input
kind raises its named error."""
import math

import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from doc_msgs_py import codecs, topics
from doc_msgs_py.kernels import KERNEL_HEADER, PUSH, KernelMessage
from tests.conftest import spin_until

pytestmark = pytest.mark.ros


def _plan(k1=4, ny=5, nx=6, seed=0):
    rng = np.random.default_rng(seed)
    x_min, x_max, y_min, y_max = 0.0, 1200.0, -300.0, 700.0
    density = rng.random((k1, ny, nx))
    cell = (x_max - x_min) / nx * (y_max - y_min) / ny
    density /= density.sum(axis=(1, 2), keepdims=True) * cell
    return codecs.DensityPlan(times=np.linspace(0.0, 3600.0 * (k1 - 1), k1), x_min=x_min, x_max=x_max,
                              y_min=y_min, y_max=y_max, density=density, version=3)


def _through_ros(node, spec, msg, topic_name=None):
    received = []
    name = topic_name or spec.name
    node.create_subscription(spec.msg_type, name, received.append, spec.qos)
    pub = node.create_publisher(spec.msg_type, name, spec.qos)
    assert spin_until(node, lambda: pub.get_subscription_count() > 0)
    pub.publish(msg)
    assert spin_until(node, lambda: received), f'nothing received on {name}'
    return received[0]


def test_plan_roundtrip(ros_node):
    plan = _plan()
    got = codecs.decode_plan(_through_ros(ros_node, topics.PLAN, codecs.encode_plan(plan)))
    assert got.version == 3
    np.testing.assert_array_equal(got.times, plan.times)
    np.testing.assert_array_equal(got.density, plan.density)
    assert (got.x_min, got.x_max, got.y_min, got.y_max) == (plan.x_min, plan.x_max, plan.y_min, plan.y_max)


def _plan_velocity(plan, seed=1):
    rng = np.random.default_rng(seed)
    return codecs.PlanVelocity(times=plan.times, x_min=plan.x_min, x_max=plan.x_max, y_min=plan.y_min,
                               y_max=plan.y_max, velocity=rng.normal(0.0, 0.3, (plan.density.shape[0] - 1, 2)
                                                                      + plan.density.shape[1:]),
                               version=plan.version)


def test_plan_velocity_roundtrip_and_pairing(ros_node):
    plan = _plan()
    sent = _plan_velocity(plan)
    got = codecs.decode_plan_velocity(_through_ros(ros_node, topics.PLAN_VELOCITY,
                                                   codecs.encode_plan_velocity(sent)))
    np.testing.assert_array_equal(got.velocity, sent.velocity)
    np.testing.assert_array_equal(got.times, plan.times)
    assert got.version == 3 and got.belongs_to(plan)
    other = codecs.DensityPlan(plan.times, plan.x_min, plan.x_max, plan.y_min, plan.y_max, plan.density, version=4)
    assert not got.belongs_to(other)
    shifted = codecs.DensityPlan(plan.times + 1.0, plan.x_min, plan.x_max, plan.y_min, plan.y_max, plan.density,
                                 version=3)
    assert not got.belongs_to(shifted)


def _drop_one_time(msg):
    msg.data = list(msg.data[:6]) + list(msg.data[7:])
    msg.layout.data_offset -= 1


@pytest.mark.parametrize('mutate, error, words', [
    (lambda m: setattr(m.layout.dim[1], 'label', 'axis'), codecs.LayoutError, 'labelled'),
    (lambda m: setattr(m.layout.dim[1], 'size', 3), codecs.LayoutError, 'size 2'),
    (lambda m: _set(m, HEADER + 1, float('nan')), codecs.NonFiniteError, 'non-finite'),
    (lambda m: _set(m, 1, 0.5), codecs.FieldError, 'plan_version'),
    (_drop_one_time, codecs.LayoutError, 'header must hold'),
])
def test_malformed_plan_velocity_rejected(mutate, error, words):
    msg = codecs.encode_plan_velocity(_plan_velocity(_plan()))
    mutate(msg)
    with pytest.raises(error, match=words):
        codecs.decode_plan_velocity(msg)


def test_kernel_message_roundtrip(ros_node):
    rows = np.array([[0, 10.0, 1.5, -2.0, 0.3, 0.2], [7, 9.5, 100.0, 50.0, -3.0, 0.0]])
    msg = KernelMessage(kind=PUSH, sender_id=7, dest_id=0, sender_xy=(100.0, 50.0),
                               stamp=10.0, rows=rows, digest=(2, 2 ** 53 - 1))
    wire = _through_ros(ros_node, topics.GOSSIP_CELL, codecs.encode_kernel_message(msg),
                        topics.gossip_cell_topic(-1, 2))
    got = codecs.decode_kernel_message(wire)
    assert (got.kind, got.sender_id, got.dest_id, got.sender_xy, got.stamp) == (1, 7, 0, (100.0, 50.0), 10.0)
    assert got.digest == (2, 2 ** 53 - 1)
    np.testing.assert_array_equal(got.rows, rows)


def test_agent_state_roundtrip(ros_node):
    state = codecs.AgentState(stamp=123.456789, x=10.5, y=-3.25, theta=-2.9, speed=0.19, turn_rate=-0.52,
                              lateral_speed=-0.04)
    wire = _through_ros(ros_node, topics.AGENT_STATE, codecs.encode_agent_state(state),
                        topics.AGENT_STATE.resolve(robot_id=4))
    got = codecs.decode_agent_state(wire)
    assert got.stamp == pytest.approx(state.stamp, abs=1e-9)
    assert (got.x, got.y, got.speed, got.turn_rate, got.lateral_speed) == \
        (state.x, state.y, state.speed, state.turn_rate, state.lateral_speed)
    assert got.theta == pytest.approx(state.theta, abs=1e-12)


def test_agent_state_twist_is_in_the_body_frame():
    """REP-103: x forward, y left. Heading north (θ = π/2) and carried east by a current at 0.5 m/s
    while making 1 m/s forward: over ground (0.5, 1) m/s, i.e. 1 forward and 0.5 to the right."""
    state = codecs.AgentState.with_map_velocity(0.0, 0.0, 0.0, math.pi / 2, (0.5, 1.0), 0.0)
    assert state.speed == pytest.approx(1.0, abs=1e-12)
    assert state.lateral_speed == pytest.approx(-0.5, abs=1e-12)
    assert state.map_velocity() == pytest.approx((0.5, 1.0), abs=1e-12)
    msg = codecs.encode_agent_state(state)
    assert (msg.twist.twist.linear.x, msg.twist.twist.linear.y) == pytest.approx((1.0, -0.5), abs=1e-12)


def test_report_roundtrip(ros_node):
    report = codecs.KeyValueReport('score', {'kl_goal': 0.123456789012345, 'agents_heard': 24.0,
                                             'cost_J': -13.8, 'lost': math.inf}, 'warn', 'agent 3 lost')
    got = codecs.decode_report(_through_ros(ros_node, topics.SCORE, codecs.encode_report(report)),
                               required=('kl_goal',))
    assert got == report


def test_clock_roundtrip(ros_node):
    got = codecs.decode_clock(_through_ros(ros_node, topics.CLOCK, codecs.encode_clock(54000.003)))
    assert got == pytest.approx(54000.003, abs=1e-9)


def test_plan_frame_grid():
    plan = _plan()
    grid = codecs.encode_plan_frame_grid(plan, 2)
    assert (grid.info.width, grid.info.height) == (plan.nx, plan.ny)
    data = np.array(grid.data).reshape(plan.ny, plan.nx)
    assert data.max() == 100 and data.min() >= 0
    assert np.unravel_index(data.argmax(), data.shape) == np.unravel_index(plan.density[2].argmax(), data.shape)


# ---------------------------------------------------------------- malformed inputs

def _mutated_plan(mutate):
    msg = codecs.encode_plan(_plan())
    mutate(msg)
    return msg


def _set(msg, index, value):
    data = list(msg.data)
    data[index] = value
    msg.data = data


HEADER = len(codecs.PLAN_HEADER) + 4   # 4 frames


@pytest.mark.parametrize('mutate, error, words', [
    (lambda m: setattr(m.layout.dim[0], 'label', 'time'), codecs.LayoutError, 'labelled'),
    (lambda m: setattr(m, 'data', list(m.data)[:-1]), codecs.LayoutError, 'layout says'),
    (lambda m: setattr(m.layout.dim[2], 'stride', 5), codecs.LayoutError, 'row-major'),
    (lambda m: _set(m, HEADER + 3, float('nan')), codecs.NonFiniteError, 'non-finite'),
    (lambda m: _set(m, 2, float('inf')), codecs.NonFiniteError, 'non-finite'),
    (lambda m: _set(m, HEADER, -1.0), codecs.DensityError, 'negative density'),
    (lambda m: setattr(m, 'data', list(m.data[:HEADER]) + [2 * v for v in m.data[HEADER:]]),
     codecs.DensityError, 'integrates to'),
    (lambda m: _set(m, len(codecs.PLAN_HEADER) + 1, 0.0), codecs.FieldError, 'strictly increasing'),
    (lambda m: _set(m, 0, 9.0), codecs.FieldError, 'unsupported format'),
    (lambda m: _set(m, codecs.PLAN_HEADER.index('x_max'), -5.0), codecs.FieldError, 'empty workspace'),
    (lambda m: setattr(m.layout.dim[1], 'size', 10 ** 6), codecs.SizeError, 'absurd size'),
])
def test_malformed_plan_rejected(mutate, error, words):
    with pytest.raises(error, match=words):
        codecs.decode_plan(_mutated_plan(mutate))


def _kernel_msg(wire_header=None, **changes):
    """A kernel message on the wire; ``wire_header`` overwrites header values after encoding (values
    the record itself would not hold, e.g. a fractional sender id)."""
    fields = dict(kind=0, sender_id=1, dest_id=-1, sender_xy=(0.0, 0.0), stamp=1.0,
                  rows=np.array([[1, 1.0, 0.0, 0.0, 0.0, 0.1]]))
    fields.update(changes)
    msg = codecs.encode_kernel_message(KernelMessage(**fields))
    for name, value in (wire_header or {}).items():
        msg.data[KERNEL_HEADER.index(name)] = value
    return msg


@pytest.mark.parametrize('msg, error, words', [
    (_kernel_msg(kind=5), codecs.FieldError, 'unknown kind'),
    (_kernel_msg(wire_header={'sender_id': 1.5}), codecs.FieldError, 'sender/dest'),
    (_kernel_msg(dest_id=-7), codecs.FieldError, 'sender/dest'),
    (_kernel_msg(digest=(3, 2 ** 53)), codecs.FieldError, 'digest'),
    (_kernel_msg(digest=(-1, 0)), codecs.FieldError, 'digest'),
    (_kernel_msg(rows=np.array([[1.2, 1.0, 0.0, 0.0, 0.0, 0.1]])), codecs.FieldError, 'kernel ids'),
    (_kernel_msg(rows=np.array([[1, 1.0, 0.0, 0.0, 0.0, -0.1]])), codecs.FieldError, 'speed'),
    (_kernel_msg(rows=np.array([[1, np.nan, 0.0, 0.0, 0.0, 0.1]])), codecs.NonFiniteError, 'non-finite'),
    (Float64MultiArray(data=[1.0, 2.0]), codecs.LayoutError, 'labelled'),
])
def test_malformed_kernel_message_rejected(msg, error, words):
    with pytest.raises(error, match=words):
        codecs.decode_kernel_message(msg)


def test_kernel_message_size_limits():
    msg = _kernel_msg(rows=np.zeros((3, 6)))
    msg.layout.dim[0].size = codecs.MAX_KERNEL_ROWS + 1
    with pytest.raises(codecs.SizeError):
        codecs.decode_kernel_message(msg)
    msg = _kernel_msg(rows=np.zeros((3, 6)))
    msg.layout.dim[1].size = 5
    with pytest.raises(codecs.LayoutError, match='fields'):
        codecs.decode_kernel_message(msg)


def test_malformed_agent_state_rejected():
    good = codecs.encode_agent_state(codecs.AgentState(1.0, 0.0, 0.0, 0.5, 0.1, 0.0))
    bad_nan = codecs.encode_agent_state(codecs.AgentState(1.0, float('nan'), 0.0, 0.5, 0.1, 0.0))
    with pytest.raises(codecs.NonFiniteError):
        codecs.decode_agent_state(bad_nan)
    good.pose.pose.orientation.w = 3.0
    with pytest.raises(codecs.FieldError, match='unit yaw quaternion'):
        codecs.decode_agent_state(good)
    other = codecs.encode_agent_state(codecs.AgentState(1.0, 0.0, 0.0, 0.5, 0.1, 0.0))
    other.header.frame_id = 'odom'
    with pytest.raises(codecs.FieldError, match='frame'):
        codecs.decode_agent_state(other)


def test_malformed_report_rejected():
    msg = codecs.encode_report(codecs.KeyValueReport('score', {'a': 1.0}))
    msg.status[0].values[0].value = 'lots'
    with pytest.raises(codecs.FieldError, match='not a number'):
        codecs.decode_report(msg)
    msg = codecs.encode_report(codecs.KeyValueReport('score', {'a': float('nan')}))
    with pytest.raises(codecs.NonFiniteError):
        codecs.decode_report(msg)
    with pytest.raises(codecs.FieldError, match='missing keys'):
        codecs.decode_report(codecs.encode_report(codecs.KeyValueReport('score', {'a': 1.0})), required=('b',))
    empty = codecs.encode_report(codecs.KeyValueReport('score', {}))
    empty.status = []
    with pytest.raises(codecs.LayoutError):
        codecs.decode_report(empty)
