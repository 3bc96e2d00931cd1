"""spin_nodes: a callback cut short by the shutdown of SIGINT/SIGTERM (it publishes on a context that
was just shut down) ends the node quietly, exit 0; an error while the context is alive still fails."""
import subprocess
import sys

import pytest

pytestmark = pytest.mark.ros

NODE = '''
import rclpy
from std_msgs.msg import Empty
from doc_msgs_py.runtime import spin_nodes

def make():
    node = rclpy.create_node('shutdown_race')
    pub = node.create_publisher(Empty, 'race', 1)
    def tick():
        if {shutdown_first}:
            rclpy.shutdown()          # what rclpy's SIGINT handler does between two lines of a callback
        pub.publish(Empty()) if {shutdown_first} else 1 / 0
    node.create_timer(0.01, tick)
    return node

spin_nodes(make)
'''


@pytest.mark.parametrize('shutdown_first, code', [(True, 0), (False, 1)])
def test_callback_cut_short_by_shutdown_is_not_a_failure(shutdown_first, code):
    result = subprocess.run([sys.executable, '-c', NODE.format(shutdown_first=shutdown_first)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == code, result.stderr[-2000:]
    assert ('Traceback' in result.stderr) == (code != 0), result.stderr[-2000:]
