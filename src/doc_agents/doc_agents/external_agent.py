"""The ROS side of external dynamics (``agents.dynamics: external``): an agent reads its robot's
odometry and publishes velocity commands instead of integrating its own model.

Agent parameters (of ``agent``, and of every node an ``agent_host`` hosts)
----------
dynamics : str         'embedded' | 'external' | '' (the scenario's agents.dynamics)
odom_frame : str       frame_id the odometry must be in (default map; the planner's frame)
control_period : float free/wall time: sim s between commands (0: one tick); lockstep: always one tick
odom_timeout : float   sim s after which odometry is stale: zero command, a throttled warning, counted
                       as rejected.odom.stale (0: three command periods)
odom_wait : float      lockstep: wall s a tick waits for odometry stamped with it (0: sim.stale_timeout)

Topics (relative, in the robot's namespace, so ``--ros-args -r odom:=...`` remaps them): ``odom`` in,
``cmd_vel`` out (:data:`doc_msgs_py.topics.ODOM`, :data:`~doc_msgs_py.topics.CMD_VEL`).

Lockstep: on /clock t the agents wait (at most odom_wait) for odometry stamped t — the swarm_sim
publishes it after integrating to t — then adopt it (pose, velocity and own kernel), compute their
commands for [t, t + tick] (:func:`doc_agents.external.compute_commands`, one vectorised call per plan),
publish them, gossip and report their state stamped t, as embedded agents do. Free (wall) time: on
/clock t they adopt their latest odometry, gossip and report; on a wall timer of control_period /
sim.real_time_factor they publish commands from their latest odometry.
"""
from __future__ import annotations

import time

from rcl_interfaces.msg import ParameterDescriptor

from doc_msgs_py import topics
from doc_msgs_py.codecs import DecodeError
from doc_msgs_py.runtime import take_pending

from .external import adopt_odometry, compute_commands, is_stale, make_external
from .robot_io import decode_odometry, encode_twist

POLL_PERIOD_S = 0.05
STALE_PERIODS = 3


class ExternalDrive:
    """One robot's odometry subscription and cmd_vel publisher, on its agent node."""

    def __init__(self, agent, period: float):
        self.agent = agent
        self.frame = agent.get_parameter('odom_frame').value
        self.period = period                      # sim s between commands
        timeout = agent.get_parameter('odom_timeout').value
        self.timeout = timeout if timeout > 0 else STALE_PERIODS * period
        self.latest = None                        # newest AgentState decoded from odom
        agent.malformed.setdefault('odom', 0)
        make_external(agent.core, period / agent.setup.T)
        self.sub = agent.create_subscription(topics.ODOM.msg_type, topics.ODOM.relative_name, self._on_odom,
                                             topics.ODOM.qos)
        self.pub = agent.create_publisher(topics.CMD_VEL.msg_type, topics.CMD_VEL.relative_name, topics.CMD_VEL.qos)
        self.on_odom = None                       # callback after each accepted message (the lockstep gate)

    def _on_odom(self, msg) -> None:
        try:
            state = decode_odometry(msg, self.frame)
        except DecodeError as exc:
            self.agent.malformed['odom'] += 1
            self.agent.get_logger().warn(f'rejected odometry: {exc}', throttle_duration_sec=5.0)
            return
        if self.latest is None or state.stamp >= self.latest.stamp:
            self.latest = state
        if self.on_odom is not None:
            self.on_odom()

    def take_pending(self) -> None:
        take_pending(self.sub, self._on_odom)

    def adopt(self, now: float, count: bool = True) -> bool:
        """The latest odometry becomes the robot's pose and kernel; False if stale (with ``count``:
        counted and warned — not before the run's first tick, when no robot need have reported yet)."""
        a, s = self.agent, self.latest
        if s is not None:
            L, T = a.setup.L, a.setup.T
            vx, vy = s.map_velocity()
            adopt_odometry(a.core, (s.x / L, s.y / L, s.theta), (vx * T / L, vy * T / L), min(s.stamp, now) / T)
        if not is_stale(None if s is None else s.stamp, now, self.timeout):
            return True
        if not count or (s is None and a.ticks == 0):
            return False
        a.rejected[('odom', 'stale')] += 1
        age = 'none received' if s is None else f'newest stamped {s.stamp:.6g} s'
        a.get_logger().warn(f'odometry stale at t = {now:.6g} s ({age}; timeout {self.timeout:g} s): zero command',
                            throttle_duration_sec=5.0)
        return False

    def publish(self, command) -> None:
        """``command`` [forward, left, turn] in scenario units (None: stop)."""
        L, T = self.agent.setup.L, self.agent.setup.T
        f, l, w = (0.0, 0.0, 0.0) if command is None else (command[0] * L / T, command[1] * L / T, command[2] / T)
        self.pub.publish(encode_twist(f, l, w))


def declare_parameters(agent) -> str:
    """Declare the external-dynamics parameters on an agent node; returns its dynamics."""
    d = lambda text: ParameterDescriptor(description=text)  # noqa: E731
    dynamics = agent.declare_parameter('dynamics', '', d("embedded | external | '' (scenario's)")).value
    agent.declare_parameter('odom_frame', 'map', d('frame of the odometry'))
    agent.declare_parameter('control_period', 0.0, d('free time: sim s between commands (0: one tick)'))
    agent.declare_parameter('odom_timeout', 0.0, d('sim s before odometry is stale (0: 3 command periods)'))
    agent.declare_parameter('odom_wait', 0.0, d('lockstep: wall s to wait for odometry (0: sim.stale_timeout)'))
    dynamics = dynamics or agent.setup.scenario.agents.dynamics
    if dynamics not in ('embedded', 'external'):
        raise ValueError(f"parameter 'dynamics' must be embedded, external or '', got {dynamics!r}")
    return dynamics


def make_drive(agent) -> ExternalDrive | None:
    """The agent's ExternalDrive when it runs in external mode, else None."""
    if declare_parameters(agent) != 'external':
        return None
    s = agent.setup.scenario
    period = agent.get_parameter('control_period').value
    if s.sim.mode == 'lockstep' or period <= 0:
        period = s.time.tick
    return ExternalDrive(agent, float(period))


class ExternalRunner:
    """Steps external-dynamics agents (one agent node, or all of a host) on /clock ticks and, in free
    time, on a command timer. ``node`` owns the timers; ``now()`` is the clock authority's time."""

    def __init__(self, node, agents: list, now):
        self.node, self.agents, self.now = node, list(agents), now
        s = agents[0].setup.scenario
        self.mode = s.sim.mode
        wait = agents[0].get_parameter('odom_wait').value
        self.odom_wait = wait if wait > 0 else s.sim.stale_timeout
        self.pending = None                  # lockstep: (tick, wall time it arrived)
        for a in self.agents:
            a.drive.on_odom = self.poll
        if self.mode == 'lockstep':
            node.create_timer(POLL_PERIOD_S, self.poll)
        else:
            period = agents[0].drive.period / s.sim.real_time_factor
            node.create_timer(period, self.command_tick)

    def on_tick(self, t: float) -> None:
        if self.mode == 'lockstep':
            self.pending = (t, time.monotonic())
            self.poll()
            return
        for a in self.agents:
            a.drive.adopt(t, count=False)        # the command timer counts stale odometry
        self._report(t)

    def poll(self) -> None:
        """Lockstep: run the pending tick once every robot's odometry for it is in (or odom_wait passed)."""
        if self.pending is None:
            return
        t, since = self.pending
        ready = all(a.drive.latest is not None and a.drive.latest.stamp >= t - 1e-9 for a in self.agents)
        if not ready:
            for a in self.agents:
                a.drive.take_pending()
            ready = all(a.drive.latest is not None and a.drive.latest.stamp >= t - 1e-9 for a in self.agents)
        if not ready and time.monotonic() - since < self.odom_wait:
            return
        self.pending = None
        for a in self.agents:
            a.take_pending_gossip()
        self.command(t)
        self._report(t)

    def command_tick(self) -> None:
        self.command(self.now())

    def command(self, t: float) -> None:
        """Adopt odometry, compute every robot's command (one call per plan), publish (zero when stale)."""
        fresh = [a.drive.adopt(t) for a in self.agents]
        groups: dict = {}
        for a, ok in zip(self.agents, fresh):
            if ok:
                groups.setdefault(id(a.core.plan), []).append(a)
            else:
                a.drive.publish(None)
        for members in groups.values():
            T = members[0].setup.T
            commands = compute_commands([a.core for a in members], t / T, members[0].drive.period / T)
            for a, cmd in zip(members, commands):
                a.drive.publish(cmd)

    def _report(self, t: float) -> None:
        """Gossip and state of tick t (after the commands, so the sim has them before the next tick)."""
        for a in self.agents:
            if t > a.t:
                a.finish_tick(t, a.core.pose[2])
            if a.drive.latest is not None:
                a._turn_rate = float(a.drive.latest.turn_rate)
            a.publish_state()


