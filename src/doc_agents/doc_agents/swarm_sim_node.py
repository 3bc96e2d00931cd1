"""swarm_sim node: stands in for Gazebo or the hardware of a swarm in external-dynamics mode.

Parameters
----------
scenario : str          scenario file or shipped name (robots, model, limits, currents, noise, seed)
show_radio : bool       also draw every robot's radio range in /doc/markers
odom_frame : str        frame_id of the odometry and markers (default map)
odom_period : float     free (wall) time: sim s between odometry messages between ticks (0: tick / 5)

Integrates every robot of the roster 0..N−1 from its latest /robot_<i>/cmd_vel (zero-order hold,
:class:`doc_agents.swarm_sim.SwarmDynamics`, substeps ≤ time.control_dt, the embedded agents' dynamics
functions, currents and noise) and publishes /robot_<i>/odom stamped with the sim time, plus
/doc/markers. Time is the sim_clock's /clock through the clock authority
(:class:`~doc_msgs_py.runtime.GuardedClock`). On tick t it first takes every command already delivered
(:func:`~doc_msgs_py.runtime.take_pending`; an agent publishes its command for t − tick before the state
that lets the sim_clock release t), integrates t − tick → t, then publishes odometry for t, which the
agents read to compute their commands for t. A repeated time (the start announcement) re-publishes
the current odometry. In free (wall) time the commands are held in continuous time: the sim
integrates to the current sim time (the last tick + wall time since × sim.real_time_factor, at most
one tick ahead) before it takes each command, and publishes odometry every odom_period too, as a
robot's driver does — a robot commanded more often than once a tick must also be measured so. Initial poses are the agents' seeded ones (:mod:`doc_agents.swarm_setup`).
Malformed commands are counted and dropped; the node keeps running.
"""
from __future__ import annotations

import time

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from doc_msgs_py import topics
from doc_msgs_py.codecs import AgentState, DecodeError, encode_agent_state
from doc_msgs_py.policies import policy_info
from doc_msgs_py.runtime import GuardedClock, spin_nodes, take_pending

from .baselines import seeded_rng
from .robot_io import decode_twist, robot_markers
from .swarm_sim import RobotLimits, SwarmDynamics


class SwarmSimNode(Node):
    def __init__(self):
        super().__init__('swarm_sim')
        d = lambda text: ParameterDescriptor(description=text)  # noqa: E731
        self.declare_parameter('scenario', '', d('scenario file or shipped name'))
        self.declare_parameter('show_radio', False, d('draw radio ranges in /doc/markers'))
        self.declare_parameter('odom_frame', 'map', d('frame_id of odometry and markers'))
        self.declare_parameter('odom_period', 0.0, d('free time: sim s between odometry messages (0: tick / 5)'))
        from doc_msgs_py.scenario_files import load_named_scenario

        from .agent_node import shared_setup
        scenario = self.get_parameter('scenario').value
        s = load_named_scenario(scenario)
        # Goal-sample baselines draw their initial poses as doc does (their goals need not be computed here).
        policy = 'doc' if policy_info(s.policy).goal_samples else s.policy
        setup = shared_setup(scenario, policy, 'push_pull', '')
        self.L, self.T, self.scenario = setup.L, setup.T, s
        c = setup.config
        self.sim = SwarmDynamics(setup.baseline.initial_poses, RobotLimits(c.model, c.speed, c.max_turn_rate),
                                 max_step=c.control_dt, drift=setup.drift(), noise_sigma=c.noise_sigma,
                                 rng=seeded_rng(s.seed, 'swarm_sim'), bounds=c.bounds)
        self.frame = self.get_parameter('odom_frame').value
        self.clock = GuardedClock.for_scenario(self, s)
        self.malformed = 0
        self.commands_received = 0
        self._odom = []
        self._cmd_subs = []
        for i in range(self.sim.count):
            self._odom.append(self.create_publisher(topics.ODOM.msg_type, topics.ODOM.resolve(robot_id=i),
                                                    topics.ODOM.qos))
            self._cmd_subs.append(self.create_subscription(
                topics.CMD_VEL.msg_type, topics.CMD_VEL.resolve(robot_id=i),
                lambda msg, i=i: self._on_cmd(i, msg), topics.CMD_VEL.qos))
        self._markers = self.create_publisher(topics.MARKERS.msg_type, topics.MARKERS.name, topics.MARKERS.qos)
        self.create_subscription(topics.CLOCK.msg_type, topics.CLOCK.name, self._on_clock, topics.CLOCK.qos)
        self._free = s.sim.mode == 'free'
        self._heard_at = None             # wall time of the last accepted tick (free mode)
        if self._free:
            period = self.get_parameter('odom_period').value or s.time.tick / 5.0
            self.create_timer(period / s.sim.real_time_factor, self._between_ticks)
        self.get_logger().info(f'simulating {self.sim.count} {c.model} robots (substeps <= {s.time.control_dt:g} s)')

    def _on_cmd(self, robot: int, msg) -> None:
        try:
            forward, left, turn = decode_twist(msg)
        except DecodeError as exc:
            self.malformed += 1
            self.get_logger().warn(f'{topics.CMD_VEL.resolve(robot_id=robot)}: rejected ({exc}); '
                                   f'{self.malformed} so far', throttle_duration_sec=5.0)
            return
        self.commands_received += 1
        if self._free:
            self.sim.step_to(self._now() / self.T)      # the previous command held until now
        # SI (m/s, rad/s) → scenario units, those of the dynamics
        self.sim.command(robot, forward * self.T / self.L, left * self.T / self.L, turn * self.T)

    def _on_clock(self, msg) -> None:
        t = self.clock.accept(msg)       # None: not the run's next tick (counted, warned)
        if t is None:
            return
        for i, sub in enumerate(self._cmd_subs):
            take_pending(sub, lambda m, i=i: self._on_cmd(i, m))
        self.sim.step_to(t / self.T)
        self._heard_at = time.monotonic()
        self.publish(max(t, self.sim.t * self.T))

    def _now(self) -> float:
        """Free mode: the current sim time, s (at most one tick past the last one heard)."""
        s, t = self.scenario, self.clock.now
        if self._heard_at is None:
            return t
        return t + min(s.time.tick, (time.monotonic() - self._heard_at) * s.sim.real_time_factor)

    def _between_ticks(self) -> None:
        if self._heard_at is not None and self.sim.step_to(self._now() / self.T):
            self.publish(self.sim.t * self.T)

    def publish(self, t: float) -> None:
        L, T = self.L, self.T
        poses = self.sim.poses
        for i, pub in enumerate(self._odom):
            x, y, theta = poses[i]
            state = AgentState.with_map_velocity(t, x * L, y * L, theta, self.sim.velocity[i] * L / T,
                                                 self.sim.turn[i] / T)
            msg = encode_agent_state(state, child_frame=f'robot_{i}/base_link')
            msg.header.frame_id = self.frame
            pub.publish(msg)
        radio = self.scenario.agents.comm_radius if self.get_parameter('show_radio').value else 0.0
        xy_theta = poses.copy()
        xy_theta[:, :2] *= L
        self._markers.publish(robot_markers(t, xy_theta, radio, self.frame,
                                            marker_size=self.scenario.agents.kde_bandwidth))

    def summary(self) -> None:
        self.get_logger().info(f'commands received {self.commands_received}, malformed {self.malformed}, '
                               f'saturated {self.sim.saturated}')


def main(args=None):
    spin_nodes(SwarmSimNode, args, before_destroy=lambda node: node.summary())


if __name__ == '__main__':
    main()
