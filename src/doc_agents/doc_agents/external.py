"""External dynamics (pure, no ROS): the control law's velocity command for robots that are measured,
not simulated by their agent (README "External dynamics").

The agent's pose and own kernel are its latest odometry (:func:`adopt_odometry`). Its command is what
the embedded agents' own step (:func:`doc_agents.core.step_cores`, the same control law of
:mod:`doc_agents.control`) applies over one command period from there: (v, ω) of (7.5) for the
unicycle, u of (7.8) for the single integrator. The command period stands in for control_dt — the
heading gain of (7.5) becomes 1/period, so a robot holding ω for the period turns onto the desired
heading by its end (ω_max permitting) instead of overshooting — and neither noise nor currents
enter the command (the robot's real motion has them). Commands are in the body frame (REP-103:
forward, left, turn), as a geometry_msgs/Twist on cmd_vel carries them.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from .core import step_cores
from .dynamics import wrap_angle
from doc_msgs_py.kernels import STAMP
from .swarm_sim import RobotLimits, saturate


def make_external(core, period: float) -> None:
    """Turn an :class:`~doc_agents.core.AgentCore` into one whose step only computes a command:
    control step = ``period``, no noise, no currents (the robot's motion has them)."""
    if not period > 0:
        raise ValueError(f'command period must be > 0, got {period}')
    core.config = dataclasses.replace(core.config, control_dt=float(period), noise_sigma=0.0)
    core.drift = None


def adopt_odometry(core, pose, velocity, stamp: float) -> None:
    """The core's pose (x, y, θ) and inertial velocity (vx, vy), scenario units, become the measured
    ones, and so does its own kernel row (stamped ``stamp``)."""
    core.adopt_state(np.asarray(pose, dtype=float), np.asarray(velocity, dtype=float), float(stamp))


def limits_of(config) -> RobotLimits:
    return RobotLimits(config.model, config.speed, config.max_turn_rate)


def compute_commands(cores: list, t: float, period: float) -> np.ndarray:
    """Body-frame commands (N, 3) [forward, left, turn] (L/T, rad/T) of cores made by :func:`make_external`
    sharing one plan, at time ``t``: one vectorised step of the control law over ``period``, read off
    as the velocity it applied; the cores are left as they were (pose, velocity, own kernel).

    Unicycle: forward = the commanded speed, turn = the heading change over the period / period
    (exact: (7.1) turns at constant ω). Single integrator: (forward, left) = u rotated into the body
    frame of the measured heading, turn = 0. Saturated at the robots' limits.
    """
    if not cores:
        return np.zeros((0, 3))
    saved = [(c.pose, c.velocity, float(c.gossip.kernels.own_row()[STAMP])) for c in cores]
    step_cores(cores, t, period)
    after = np.array([c.pose for c in cores])
    applied = np.array([c.velocity for c in cores])
    for c, (pose, velocity, stamp) in zip(cores, saved):
        c.adopt_state(pose, velocity, stamp)
    theta = np.array([pose[2] for pose, _, _ in saved])
    config = cores[0].config
    out = np.zeros((len(cores), 3))
    if config.model == 'unicycle':
        out[:, 0] = np.linalg.norm(applied, axis=1)
        out[:, 2] = wrap_angle(after[:, 2] - theta) / period
    else:
        c, s = np.cos(theta), np.sin(theta)
        out[:, 0] = c * applied[:, 0] + s * applied[:, 1]
        out[:, 1] = -s * applied[:, 0] + c * applied[:, 1]
    return saturate(out, limits_of(config))[0]


def is_stale(odom_stamp: float | None, now: float, timeout: float) -> bool:
    """Odometry older than ``timeout`` (sim s) at ``now``, or none yet: the command must be zero."""
    return odom_stamp is None or now - odom_stamp > timeout * (1 + 1e-9)
