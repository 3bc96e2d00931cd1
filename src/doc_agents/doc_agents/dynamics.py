"""Agent kinematics, vectorised over agents: unicycle (7.1)/(8.16) and noisy single integrator (7.8).

Both accept additive currents ν(q) (7.2.2) through ``drift``: a callable mapping positions (N, 2) to
velocities (N, 2) in the caller's units (None: no currents). Time step ``dt`` is one integration step
(the paper's 3 s, expressed in the caller's time unit); turn rates are in rad per that time unit.
"""
from __future__ import annotations

import numpy as np


def wrap_angle(angle):
    """Angles wrapped to (−π, π] (so −π maps to +π)."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)


def unicycle_step(poses, speed, turn_rate, dt: float, drift=None):
    """One step of the unicycle (7.1)/(8.16) with constant ``speed`` v and ``turn_rate`` ω over ``dt``.

    ``poses`` (N, 3) rows [x, y, θ]; ``speed``, ``turn_rate`` scalars or (N,). The body motion is
    integrated exactly for constant (v, ω) — an arc, chord length v·dt·sinc(ω·dt/2) at heading
    θ + ω·dt/2 — so no step-size error enters the kinematics. Currents ν(q) are added by explicit
    Euler at the start point (ν is smooth on the scale of one step). Returns new poses, θ wrapped.
    """
    q = np.asarray(poses, dtype=float)
    v = np.broadcast_to(np.asarray(speed, dtype=float), q.shape[:1])
    w = np.broadcast_to(np.asarray(turn_rate, dtype=float), q.shape[:1])
    half_turn = 0.5 * w * dt
    chord = v * dt * np.sinc(half_turn / np.pi)          # np.sinc(x) = sin(πx)/(πx)
    mid_heading = q[:, 2] + half_turn
    out = np.empty_like(q)
    out[:, 0] = q[:, 0] + chord * np.cos(mid_heading)
    out[:, 1] = q[:, 1] + chord * np.sin(mid_heading)
    out[:, 2] = wrap_angle(q[:, 2] + w * dt)
    if drift is not None:
        out[:, :2] += np.asarray(drift(q[:, :2]), dtype=float) * dt
    return out


def integrator_step(positions, velocity, dt: float, noise_sigma: float = 0.0, rng=None, drift=None):
    """One Euler–Maruyama step of the single integrator (7.8): ẋ = u + ν(x) + σ·η.

    ``positions`` (N, 2), ``velocity`` (N, 2) commanded u; ``noise_sigma`` σ in L/√T (white noise:
    the displacement noise over dt has standard deviation σ·√dt per axis). Returns new positions.
    """
    x = np.asarray(positions, dtype=float)
    out = x + np.asarray(velocity, dtype=float) * dt
    if drift is not None:
        out = out + np.asarray(drift(x), dtype=float) * dt
    if noise_sigma > 0.0:
        if rng is None:
            raise ValueError('noise_sigma > 0 needs an rng')
        out = out + noise_sigma * np.sqrt(dt) * rng.standard_normal(x.shape)
    return out


def clip_to_workspace(points, bounds):
    """Positions (N, 2) clipped into ``bounds`` = (x_min, x_max, y_min, y_max) (walls of W, (3.8))."""
    p = np.array(points, dtype=float)
    p[:, 0] = np.clip(p[:, 0], bounds[0], bounds[1])
    p[:, 1] = np.clip(p[:, 1], bounds[2], bounds[3])
    return p
