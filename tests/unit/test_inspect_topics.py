"""`doc-swarm topics echo` decodes the robot interface like the nodes do (no ROS graph needed)."""
import math

import pytest
from nav_msgs.msg import Odometry
from visualization_msgs.msg import Marker, MarkerArray

from doc_agents import robot_io
from doc_msgs_py import codecs, topics
from doc_swarm.inspect_topics import summarize


def _odometry(frame='odom', yaw=0.5):
    msg = Odometry()
    msg.header.frame_id = frame
    msg.pose.pose.position.x, msg.pose.pose.position.y = 120.0, -3.5
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    msg.twist.twist.linear.x = 0.25
    return msg


def test_odometry_is_echoed_in_si_with_its_frame():
    view = summarize(topics.ODOM, _odometry())
    assert view['frame'] == 'odom' and (view['x'], view['y']) == (120.0, -3.5)
    assert view['theta'] == pytest.approx(0.5) and view['speed'] == 0.25


def test_cmd_vel_and_markers_are_echoed_decoded():
    assert summarize(topics.CMD_VEL, robot_io.encode_twist(0.2, 0.0, -0.1)) == {
        'forward': 0.2, 'left': 0.0, 'turn': -0.1}
    markers = MarkerArray(markers=[Marker(ns='robots'), Marker(ns='radio'), Marker(ns='robots')])
    assert summarize(topics.MARKERS, markers) == {'markers': 3, 'namespaces': ['radio', 'robots']}


def test_malformed_odometry_is_a_decode_error_not_data():
    bad = _odometry()
    bad.pose.pose.orientation.w = 3.0
    with pytest.raises(codecs.DecodeError):
        summarize(topics.ODOM, bad)
