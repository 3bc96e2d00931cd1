"""take_pending: a node stepping tick after tick merges every gossip message already delivered,
not the one per subscription per wait that rclpy's executor hands over."""
import pytest
from std_msgs.msg import Float64MultiArray

from doc_msgs_py import topics
from doc_msgs_py.runtime import take_pending
from tests.conftest import spin_until

pytestmark = pytest.mark.ros

MESSAGES = 30


def test_take_pending_drains_what_the_executor_leaves_queued(ros_node):
    received = []
    topic = topics.gossip_cell_topic(3, 4)
    subscription = ros_node.create_subscription(Float64MultiArray, topic, lambda m: received.append(m.data[0]),
                                                topics.GOSSIP_CELL.qos)
    publisher = ros_node.create_publisher(Float64MultiArray, topic, topics.GOSSIP_CELL.qos)
    assert spin_until(ros_node, lambda: publisher.get_subscription_count() == 1)
    for i in range(MESSAGES):
        publisher.publish(Float64MultiArray(data=[float(i)]))
    # Fast DDS delivers to a reader of the same process as it publishes, and the depth (100) holds
    # them all; one wait of the executor hands over one of them.
    ros_node.executor_for_test.spin_once(timeout_sec=5.0)
    assert len(received) == 1
    assert take_pending(subscription, lambda m: received.append(m.data[0])) == MESSAGES - 1
    assert received == [float(i) for i in range(MESSAGES)], 'every message once, in order'
    assert take_pending(subscription, received.append) == 0, 'nothing left to take'
