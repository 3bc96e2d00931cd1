"""Swarm simulator core (pure, no ROS): every robot's motion from its held velocity command.

What the ``swarm_sim`` node integrates in external-dynamics mode (README "External dynamics"): a
command [forward, left, turn] in the body frame (REP-103; the cmd_vel Twist's linear.x, linear.y,
angular.z) is held constant (zero-order hold) for dt and integrated in substeps ≤ ``max_step`` with
the functions the embedded agents use (:mod:`doc_agents.dynamics`): the unicycle (7.1)/(8.16) moves
along its heading at ``forward`` and turns at ``turn`` (``left`` has no effect); the single integrator
(7.8) moves at the body velocity (forward, left) rotated into the map frame by its heading, which only
``turn`` changes. Currents ν(q) and the noise of (7.8) are added per substep, positions are clipped into
W as in :func:`doc_agents.core.advance`, and the velocity over ground is body velocity + ν at the new
position, as there. Commands beyond the robots' limits are saturated (the hardware's job). All arrays
are over robots at once; the only loop is over substeps.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .dynamics import clip_to_workspace, integrator_step, unicycle_step, wrap_angle

MODELS = ('unicycle', 'single_integrator')


@dataclass(frozen=True)
class RobotLimits:
    """Model and limits of the simulated robots (one unit system, e.g. the scenario's)."""
    model: str
    speed: float              # top speed (unicycle |forward|, single integrator |(forward, left)|)
    max_turn_rate: float      # |turn| limit

    def __post_init__(self):
        if self.model not in MODELS:
            raise ValueError(f'model must be one of {MODELS}, got {self.model!r}')


def saturate(commands, limits: RobotLimits) -> tuple:
    """Commands (N, 3) within the limits, and how many rows were changed. The unicycle's
    ``left`` is zeroed (it cannot move sideways); a too-fast single integrator keeps its direction."""
    c = np.array(commands, dtype=float).reshape(-1, 3)
    before = c.copy()
    if limits.model == 'unicycle':
        c[:, 0] = np.clip(c[:, 0], -limits.speed, limits.speed)
        c[:, 1] = 0.0
    else:
        norm = np.hypot(c[:, 0], c[:, 1])
        scale = np.where(norm > limits.speed, limits.speed / np.maximum(norm, 1e-300), 1.0)
        c[:, :2] *= scale[:, None]
    c[:, 2] = np.clip(c[:, 2], -limits.max_turn_rate, limits.max_turn_rate)
    changed = int(np.count_nonzero(np.any(np.abs(c - before) > 1e-12 * (1.0 + np.abs(before)), axis=1)))
    return c, changed


def body_to_map(theta, forward, left) -> np.ndarray:
    """Body-frame velocity (forward, left) at headings ``theta`` (N,) → map frame (N, 2)."""
    c, s = np.cos(theta), np.sin(theta)
    return np.column_stack([c * forward - s * left, s * forward + c * left])


def integrate(poses, commands, dt: float, max_step: float, limits: RobotLimits, drift=None,
              noise_sigma: float = 0.0, rng=None, bounds=None) -> tuple:
    """Poses (N, 3) after holding ``commands`` (N, 3) for ``dt``; returns (poses, velocity over ground (N, 2)).

    ``commands`` must already be saturated (:func:`saturate`). Substeps: ⌈dt / max_step⌉ equal steps,
    as :func:`doc_agents.core.advance` splits a tick. ``noise_sigma`` is σ of (7.8) (single
    integrator only, as in the embedded agents), drawn from ``rng``.
    """
    q = np.array(poses, dtype=float).reshape(-1, 3)
    cmd = np.asarray(commands, dtype=float).reshape(-1, 3)
    forward, left, turn = cmd[:, 0], cmd[:, 1], cmd[:, 2]
    velocity = np.zeros((q.shape[0], 2))
    if dt <= 0:
        return q, velocity
    n_sub = max(1, int(np.ceil(dt / max_step - 1e-9)))
    h = dt / n_sub
    for _ in range(n_sub):
        if limits.model == 'unicycle':
            q = unicycle_step(q, forward, turn, h, drift)
            body = forward[:, None] * np.column_stack([np.cos(q[:, 2]), np.sin(q[:, 2])])
        else:
            body = body_to_map(q[:, 2], forward, left)
            q[:, :2] = integrator_step(q[:, :2], body, h, noise_sigma, rng, drift)
            q[:, 2] = wrap_angle(q[:, 2] + turn * h)
        if bounds is not None:
            q[:, :2] = clip_to_workspace(q[:, :2], bounds)
        velocity = body + (np.asarray(drift(q[:, :2]), float) if drift is not None else 0.0)
    return q, velocity


class SwarmDynamics:
    """The simulated swarm: poses, the held commands and the clock of the integration.

    ``step_to(t)`` integrates from the current time to ``t`` with the commands held since the last
    step (the zero-order hold); ``command(i, ...)`` replaces robot i's held command.
    """

    def __init__(self, initial_poses, limits: RobotLimits, max_step: float, drift=None, noise_sigma: float = 0.0,
                 rng=None, bounds=None, t0: float = 0.0):
        self.poses = np.array(initial_poses, dtype=float).reshape(-1, 3)
        self.velocity = np.zeros((self.poses.shape[0], 2))
        self.turn = np.zeros(self.poses.shape[0])
        self.commands = np.zeros((self.poses.shape[0], 3))
        self.limits, self.max_step, self.drift = limits, float(max_step), drift
        self.noise_sigma, self.rng, self.bounds = float(noise_sigma), rng, bounds
        self.t = float(t0)
        self.saturated = 0          # commands changed by :func:`saturate`

    @property
    def count(self) -> int:
        return self.poses.shape[0]

    def command(self, robot: int, forward: float, left: float, turn: float) -> None:
        held, changed = saturate([[forward, left, turn]], self.limits)
        self.commands[robot] = held[0]
        self.saturated += changed

    def step_to(self, t: float) -> bool:
        """Integrate to ``t`` (no-op, False, unless t is later than the current time)."""
        if t <= self.t:
            return False
        self.poses, self.velocity = integrate(self.poses, self.commands, t - self.t, self.max_step, self.limits,
                                              self.drift, self.noise_sigma, self.rng, self.bounds)
        self.turn = self.commands[:, 2].copy()
        self.t = float(t)
        return True
