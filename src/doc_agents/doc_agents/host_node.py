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

from doc_msgs_py.runtime import spin_nodes

from .agent_node import AgentNode


def hosted_nodes() -> list:
    host = rclpy.create_node('agent_host')
    host.declare_parameter('first_robot_id', 0, ParameterDescriptor(description='id of the first hosted robot'))
    host.declare_parameter('count', 1, ParameterDescriptor(description='number of hosted robots'))
    first = host.get_parameter('first_robot_id').value
    count = host.get_parameter('count').value
    if first < 0 or count < 1:
        raise SystemExit(f'agent_host: need first_robot_id >= 0 and count >= 1, got {first}, {count}')
    host.get_logger().info(f'hosting robots {first}..{first + count - 1}')
    return [host, *(AgentNode(robot_id=i) for i in range(first, first + count))]


def main(args=None):
    spin_nodes(hosted_nodes, args,
               before_destroy=lambda node: node.publish_stats() if isinstance(node, AgentNode) else None)


if __name__ == '__main__':
    main()
