"""`doc-swarm topics list` waits for discovery to settle instead of a fixed window."""
import subprocess

import pytest

from doc_msgs_py import topics
from doc_swarm.inspect_topics import graph_settled
from doc_swarm import graph
from tests.conftest import spin_until

pytestmark = pytest.mark.ros


def test_settling_rule():
    assert not graph_settled(elapsed=1.0, quiet_for=1.0, others_seen=True)     # still changing recently
    assert graph_settled(elapsed=2.0, quiet_for=1.5, others_seen=True)
    assert not graph_settled(elapsed=2.0, quiet_for=2.0, others_seen=False)   # alone: give others time
    assert graph_settled(elapsed=4.0, quiet_for=2.0, others_seen=False)


def test_list_shows_a_running_nodes_topics(ros_node):
    ros_node.create_publisher(topics.SCORE.msg_type, topics.SCORE.name, topics.SCORE.qos)
    ros_node.create_publisher(topics.AGENT_STATE.msg_type, topics.AGENT_STATE.resolve(robot_id=7),
                              topics.AGENT_STATE.qos)
    proc = subprocess.Popen(graph.cli_command('topics', 'list', '-v'),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    spin_until(ros_node, lambda: proc.poll() is not None, timeout=60)      # keep our side of discovery alive
    out, err = proc.communicate(timeout=10)
    assert proc.returncode == 0, err
    assert f'{topics.SCORE.name}  diagnostic_msgs/msg/DiagnosticArray' in out, out
    assert '/robot_7/state  nav_msgs/msg/Odometry' in out, out
