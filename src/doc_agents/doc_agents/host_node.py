"""agent_host: k agent nodes in one process and one executor, for swarms larger than one process
per robot allows (an rclpy process costs ~65 MB; Fast DDS allows ~120 participants per host).

Parameters (of the host node ``agent_host``)
----------
first_robot_id : int   id of the first hosted robot
count : int            number of robots hosted (ids first_robot_id .. first_robot_id + count - 1)

Every other parameter (scenario, policy, gossip_variant, ...) is given on the command line as for
`agent` and applies to each hosted agent node; each robot stays its own node, /robot_<i>/agent,
with its own kernel set, gossip and state topic. Only the clock is the host's — one
:class:`~doc_msgs_py.runtime.GuardedClock` (the clock authority) for all of them: per tick it steps
all its robots in one vectorised call (:func:`doc_agents.core.step_cores`, each robot with its own
KDE) instead of one call per robot — the control substeps are what costs CPU at scale — and it
receives the neighbourhood gossip topics once for all of them (:mod:`doc_agents.host_radio`).
"""
from __future__ import annotations

import rclpy
from rcl_interfaces.msg import ParameterDescriptor

from doc_msgs_py import topics
from doc_msgs_py.runtime import GuardedClock, spin_nodes

from .agent_node import AgentNode
from .core import step_cores
from .external_agent import ExternalRunner
from .gossip import VARIANTS
from .host_radio import HostRadio


def step_together(agents: list, t: float) -> None:
    """Step every agent behind ``t`` (s) to ``t``: one :func:`step_cores` per group sharing a start
    time and a plan (robots whose plan has not arrived yet form their own group), then each finishes
    its tick (gossip, topics) and every agent answers with its state."""
    due = [a for a in agents if t > a.t]
    groups: dict = {}
    for a in due:
        groups.setdefault((a.t, id(a.core.plan)), []).append(a)
    for (t_start, _), members in groups.items():
        headings = [a.core.pose[2] for a in members]
        T = members[0].setup.T
        step_cores([a.core for a in members], t_start / T, (t - t_start) / T)
        for a, heading in zip(members, headings):
            a.finish_tick(t, heading)
    for a in agents:
        a.publish_state()          # a repeated time (the start announcement) is answered too


def hosted_nodes() -> list:
    host = rclpy.create_node('agent_host')
    host.declare_parameter('first_robot_id', 0, ParameterDescriptor(description='id of the first hosted robot'))
    host.declare_parameter('count', 1, ParameterDescriptor(description='number of hosted robots'))
    first = host.get_parameter('first_robot_id').value
    count = host.get_parameter('count').value
    if first < 0 or count < 1:
        raise SystemExit(f'agent_host: need first_robot_id >= 0 and count >= 1, got {first}, {count}')
    variant = host.declare_parameter('gossip_variant', 'push_pull').value
    if variant not in VARIANTS:
        raise SystemExit(f'agent_host: gossip_variant must be one of {tuple(VARIANTS)}, got {variant!r}')
    radio = HostRadio(host, overhear=VARIANTS[variant]['overhear'])
    # No parameter services per hosted robot (their parameters come from this command line): each rclpy
    # node brings 6 services, i.e. 12 DDS endpoints to discover — 200 nodes took 6.5 s CPU with them and
    # 0.7 s without (README "Benchmarks"). `ros2 param` works on /agent_host, not on /robot_<i>/agent.
    agents = [AgentNode(robot_id=i, own_clock=False, radio=radio, start_parameter_services=False)
              for i in range(first, first + count)]
    # One clock authority per host; its first robot reports the rejections (counted once per host).
    clock = GuardedClock.for_scenario(host, agents[0].setup.scenario)
    agents[0].clock = clock
    external = ExternalRunner(host, agents, lambda: clock.now) if agents[0].drive else None

    def on_clock(msg):
        t = clock.accept(msg)       # None: not the run's next tick (counted, warned)
        if t is None:
            return
        radio.take_pending()
        radio.flush()               # what arrived since the last hand-over is merged before the step
        if external is not None:
            external.on_tick(t)     # odometry in, commands out (doc_agents.external_agent)
        else:
            step_together(agents, t)

    host.create_subscription(topics.CLOCK.msg_type, topics.CLOCK.name, on_clock, topics.CLOCK.qos)
    host.get_logger().info(f'hosting robots {first}..{first + count - 1}, stepped together')
    return [host, *agents]


def main(args=None):
    spin_nodes(hosted_nodes, args,
               before_destroy=lambda node: node.publish_stats() if isinstance(node, AgentNode) else None)


if __name__ == '__main__':
    main()
