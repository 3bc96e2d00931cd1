"""Messages of the robot interface (external dynamics): odometry in, cmd_vel out, markers (SI, REP-103).

Strict like :mod:`doc_msgs_py.codecs`: anything malformed raises a ``DecodeError`` naming the field,
and the receiving node counts it and goes on. Odometry from real robots is accepted as robots publish
it: any unit quaternion (yaw extracted; a tilted IMU's small roll/pitch is ignored), the twist in the
body frame ``child_frame_id``, the pose in the configured frame (``map`` by default).
"""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point, Twist
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from doc_msgs_py.codecs import AgentState, DecodeError, FieldError, NonFiniteError, seconds_to_time, time_to_seconds


def decode_odometry(msg, frame: str = 'map') -> AgentState:
    """nav_msgs/Odometry → AgentState (stamp s, pose m/rad, body-frame twist m/s, rad/s)."""
    p, q, tw = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
    values = [p.x, p.y, q.x, q.y, q.z, q.w, tw.linear.x, tw.linear.y, tw.angular.z]
    if not all(math.isfinite(v) for v in values):
        raise NonFiniteError('odometry: non-finite pose or twist')
    if msg.header.frame_id != frame:
        raise FieldError(f'odometry: frame must be {frame!r} (parameter odom_frame), got {msg.header.frame_id!r}')
    norm = math.sqrt(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2)
    if abs(norm - 1.0) > 1e-3:
        raise FieldError(f'odometry: orientation must be a unit quaternion (norm {norm:.6g})')
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y ** 2 + q.z ** 2))
    return AgentState(stamp=time_to_seconds(msg.header.stamp), x=p.x, y=p.y, theta=yaw, speed=tw.linear.x,
                      turn_rate=tw.angular.z, lateral_speed=tw.linear.y)


def encode_twist(forward: float, left: float, turn: float) -> Twist:
    msg = Twist()
    msg.linear.x, msg.linear.y, msg.angular.z = float(forward), float(left), float(turn)
    return msg


def decode_twist(msg: Twist) -> tuple:
    """geometry_msgs/Twist → (forward m/s, left m/s, turn rad/s); the planar robots ignore the rest."""
    values = (msg.linear.x, msg.linear.y, msg.angular.z)
    if not all(math.isfinite(v) for v in values):
        raise NonFiniteError('cmd_vel: non-finite linear.x, linear.y or angular.z')
    return tuple(float(v) for v in values)


def robot_markers(stamp: float, poses, comm_radius: float = 0.0, frame: str = 'map',
                  marker_size: float = 1.0) -> MarkerArray:
    """Robots as arrows (namespace ``robots``, id = robot id) at ``poses`` (N, 3) m/rad; with
    ``comm_radius`` > 0 also their radio ranges as circles (namespace ``radio``)."""
    out = MarkerArray()
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    circle = np.linspace(0.0, 2.0 * np.pi, 33)
    for i, (x, y, theta) in enumerate(poses):
        m = Marker(ns='robots', id=i, type=Marker.ARROW, action=Marker.ADD)
        m.header.frame_id, m.header.stamp = frame, seconds_to_time(stamp)
        m.pose.position.x, m.pose.position.y = float(x), float(y)
        m.pose.orientation.z, m.pose.orientation.w = math.sin(theta / 2.0), math.cos(theta / 2.0)
        m.scale.x, m.scale.y, m.scale.z = marker_size, 0.3 * marker_size, 0.3 * marker_size
        m.color = ColorRGBA(r=0.1, g=0.4, b=0.9, a=1.0)
        out.markers.append(m)
        if comm_radius > 0:
            r = Marker(ns='radio', id=i, type=Marker.LINE_STRIP, action=Marker.ADD)
            r.header = m.header
            r.pose.orientation.w = 1.0
            r.scale.x = 0.05 * marker_size
            r.color = ColorRGBA(r=0.1, g=0.7, b=0.3, a=0.4)
            r.points = [Point(x=float(x + comm_radius * math.cos(a)), y=float(y + comm_radius * math.sin(a)))
                        for a in circle]
            out.markers.append(r)
    return out


__all__ = ['DecodeError', 'decode_odometry', 'decode_twist', 'encode_twist', 'robot_markers']
