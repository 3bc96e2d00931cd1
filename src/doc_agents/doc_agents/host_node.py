"""agent_host: k agent nodes in one process and one executor, for swarms larger than one process
per robot allows (an rclpy process costs ~65 MB; Fast DDS allows ~120 participants per host).

Parameters (of the host node ``agent_host``)
----------
first_robot_id : int   id of the first hosted robot
count : int            number of robots hosted (ids first_robot_id .. first_robot_id + count - 1)

Every other parameter (scenario, policy, gossip_variant, ...) is given on the command line as for
`agent` and applies to each hosted agent node; each robot stays its own node, /robot_<i>/agent.
"""
from __future__ import annotations

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from .agent_node import AgentNode


def main(args=None):
    rclpy.init(args=args)
    host = rclpy.create_node('agent_host')
    host.declare_parameter('first_robot_id', 0, ParameterDescriptor(description='id of the first hosted robot'))
    host.declare_parameter('count', 1, ParameterDescriptor(description='number of hosted robots'))
    first = host.get_parameter('first_robot_id').value
    count = host.get_parameter('count').value
    if first < 0 or count < 1:
        raise SystemExit(f'agent_host: need first_robot_id >= 0 and count >= 1, got {first}, {count}')
    nodes = [AgentNode(robot_id=i) for i in range(first, first + count)]
    host.get_logger().info(f'hosting robots {first}..{first + count - 1}')
    executor = SingleThreadedExecutor()
    for node in [host, *nodes]:
        executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            try:
                node.publish_stats()
            except Exception:  # the context may already be shut down
                pass
            node.destroy_node()
        host.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
