"""Microscopic feedback laws: potentials (5.1)–(5.5), the goal potential of the SGD baseline (8.3) and
the heading law (7.5). Vectorised over agents; units are the caller's.

Defaults and why (:func:`default_eta_doc`, :func:`default_eta_goal`, :data:`DEFAULT_W_A` ...):

* The heading law (7.5) uses only the *direction* of −∇U, so of w_a, w_r and η only the ratio
  w_r·η / w_a matters. We keep w_a = w_r = 1 and set the scale through η with a unit-free rule, so
  the same defaults work in km/h and in m/s:
  - DOC: η = (℘*_max·ρ₀)², i.e. U_rep(ρ₀/2) = ½·℘*_max², the largest value U_att can take where
    ℘̂ ≈ 0. Attraction rules beyond about ρ₀/2 from an obstacle, repulsion closer in.
  - ``functional`` attraction (:func:`mismatch_gradient`): η = 2·℘*_max·ρ₀², the same rule for a
    potential that scales like ℘ rather than ℘².
  - SGD / assignment (U = w_a‖s − q‖ + w_b·U_rep, w_a = 1, w_b = 2.5 as in 8.3): η = ρ₀³/4, so
    |∇U_rep(ρ₀/2)| = 1 = |∇‖s − q‖| and with w_b = 2.5 the repulsion wins inside ≈ 0.6·ρ₀.
* ρ₀ defaults (in :mod:`doc_agents.core`) to twice the KDE bandwidth: an obstacle is felt about one
  kernel diameter away, the scale on which ℘̂ itself resolves the workspace.
* δt (lookahead of (5.1)) is a scenario value (the scenario schema's example 0.05 h ≈ 17 control steps, 5 % of a
  1 h plan frame): enough lead to stop agents lagging ℘*, small against the plan's time scale.
"""
from __future__ import annotations

import numpy as np

from doc_planner.obstacles import obstacle_distance, repulsive_potential, repulsive_potential_slope

from .dynamics import wrap_angle

DEFAULT_W_A = 1.0          # DOC attraction weight w_a (5.5)
DEFAULT_W_R = 1.0          # DOC repulsion weight w_r (5.5)
SGD_W_A = 1.0              # goal attraction weight w_a of 8.3
SGD_W_B = 2.5              # goal repulsion weight w_b of 8.3


def attractive_potential(p_hat, p_star):
    """U_att (5.1) = ½(℘̂ − ℘*)², with both densities taken at t + δt. Shapes broadcast."""
    return 0.5 * (np.asarray(p_hat) - np.asarray(p_star)) ** 2


def attractive_potential_gradient(p_hat, grad_p_hat, p_star, grad_p_star):
    """∇U_att of (5.1): (℘̂ − ℘*)(∇℘̂ − ∇℘*). Densities (N,), gradients (N, 2); returns (N, 2)."""
    err = np.asarray(p_hat) - np.asarray(p_star)
    return err[..., None] * (np.asarray(grad_p_hat) - np.asarray(grad_p_star))


def mismatch_gradient(grad_p_hat_wide, grad_p_star_smoothed):
    """∇[(℘̂ − ℘*) ∗ K_H](x_i) = ∇℘̂_{√2·h} − ∇(℘* ∗ K_H): the ``functional`` attraction (beyond the paper).

    N times the gradient, with respect to agent i's position, of the global mismatch
    ∫ ½(℘̂ − ℘*)² dy, where ℘̂ contains agent i's own kernel K_H(y − x_i)/N: moving the agent moves
    its kernel. With Gaussian kernels K_H ∗ K_H = K_2H, so ℘̂ ∗ K_H is the KDE with bandwidth √2·h.
    (5.1) instead differentiates ½(℘̂ − ℘*)² at the agent's position with ℘̂ held fixed.
    """
    return np.asarray(grad_p_hat_wide) - np.asarray(grad_p_star_smoothed)


def repulsive_field(points, obstacles, eta: float, rho0: float):
    """U_rep (5.3) with ρ of (5.4), and ∇U_rep = (dU_rep/dρ)·∇ρ, at ``points`` (N, 2).

    Distances and the potential come from :mod:`doc_planner.obstacles` (exact polygon/circle
    distance; ρ ≤ 0 floored there at 10⁻³·ρ₀). No obstacles: zeros.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    if obstacles is None or len(obstacles) == 0:
        return np.zeros(pts.shape[0]), np.zeros_like(pts)
    rho, grad_rho = obstacle_distance(pts, obstacles, within=rho0)     # U_rep = 0 beyond ρ₀
    value = repulsive_potential(rho, eta, rho0)
    slope = repulsive_potential_slope(rho, eta, rho0)
    return value, slope[:, None] * grad_rho


def combined_potential(attractive, repulsive, w_a: float, w_r: float):
    """U = w_a·U_att + w_r·U_rep (5.5). Linear, so it applies to values and to gradients alike."""
    return w_a * np.asarray(attractive) + w_r * np.asarray(repulsive)


def goal_attraction(points, goals):
    """‖s − q‖ and its gradient (q − s)/‖q − s‖ (zero at the goal): the SGD pull of 8.3 (after [58])."""
    diff = np.asarray(points, dtype=float) - np.asarray(goals, dtype=float)
    dist = np.linalg.norm(diff, axis=-1)
    grad = np.divide(diff, dist[..., None], out=np.zeros_like(diff), where=dist[..., None] > 0)
    return dist, grad


def goal_potential(points, goals, obstacles, w_a, w_b, eta, rho0):
    """U = w_a‖s − q‖ + w_b·U_rep (8.3) and its gradient at ``points`` (N, 2) toward ``goals`` (N, 2)."""
    dist, g_att = goal_attraction(points, goals)
    u_rep, g_rep = repulsive_field(points, obstacles, eta, rho0)
    return combined_potential(dist, u_rep, w_a, w_b), combined_potential(g_att, g_rep, w_a, w_b)


def navigation_potential(points, goals, navigation, stack, obstacles, w_a, w_b, eta, rho0):
    """U = w_a·D(q) + w_b·U_rep and its gradient at ``points`` (N, 2): the ``navfn`` baseline, (8.3)'s
    potential with the geodesic distance D to the goal (:mod:`doc_agents.navfn`) for ‖s − q‖.

    ``stack`` = ``navigation.stacked(ids)``, row i the field of agent i's goal ``goals[i]``. Where
    D is not resolved — within ``navigation.near`` of the goal, or no reachable corner of the cell —
    the straight pull (q − s)/‖q − s‖ of sgd is used, and its distance.
    """
    dist, g_att = goal_attraction(points, goals)
    value, descent = navigation.sample(stack, points)
    straight = (dist < navigation.near) | ~np.isfinite(value) | ~np.isfinite(descent).all(axis=1)
    value = np.where(straight, dist, value)
    g_att = np.where(straight[:, None], g_att, -np.nan_to_num(descent))
    u_rep, g_rep = repulsive_field(points, obstacles, eta, rho0)
    return combined_potential(value, u_rep, w_a, w_b), combined_potential(g_att, g_rep, w_a, w_b)


def default_eta_doc(max_plan_density: float, rho0: float) -> float:
    """η for the DOC law: (℘*_max·ρ₀)², so U_rep(ρ₀/2) = ½℘*_max² (see module docstring)."""
    return (float(max_plan_density) * float(rho0)) ** 2


def default_eta_functional(max_plan_density: float, rho0: float) -> float:
    """η for the ``functional`` attraction: 2·℘*_max·ρ₀², so U_rep(ρ₀/2) = ℘*_max, the largest value
    of the smoothed mismatch (℘̂ − ℘*) ∗ K_H where ℘̂ ≈ 0."""
    return 2.0 * float(max_plan_density) * float(rho0) ** 2


def default_eta_goal(rho0: float) -> float:
    """η for the goal potential of 8.3: ρ₀³/4, so |∇U_rep(ρ₀/2)| = 1 = |∇‖s − q‖|."""
    return float(rho0) ** 3 / 4.0


def heading_error(theta, desired):
    """Q of (7.5): the minimal signed difference desired − actual heading, in (−π, π].

    The text writes Q = {a(θ) − a(Θ)}·sgn{a(Θ) − a(θ)}, which is −|a(θ) − a(Θ)| ≤ 0 as printed (a
    slip: it could only turn one way); the stated meaning, "the minimum differential", is this.
    """
    return wrap_angle(np.asarray(desired, dtype=float) - np.asarray(theta, dtype=float))


def turn_rate(theta, direction, max_turn_rate: float, dt: float, gain: float | None = None):
    """Angular velocity ω of (7.5) steering heading ``theta`` (N,) toward ``direction`` (N, 2) = −∇U.

    ω = sat(gain·Q, ±ω_max). ``gain`` defaults to 1/dt: the discrete-time reading of u = [v_c, Q]ᵀ —
    the agent turns onto the desired heading within one control step when ω_max allows (with the
    paper's ω_max = 0.52 rad/s and dt = 3 s it nearly always does). A literal ω = Q rad/s with
    dt = 3 s would overshoot threefold and oscillate. A zero direction (flat U) gives ω = 0.
    """
    d = np.asarray(direction, dtype=float)
    flat = ~(np.abs(d) > 0).any(axis=-1)
    desired = np.arctan2(d[..., 1], d[..., 0])
    k = 1.0 / dt if gain is None else gain
    omega = np.clip(k * heading_error(theta, desired), -max_turn_rate, max_turn_rate)
    return np.where(flat, 0.0, omega)


def speed_command(v_c: float, distance=None, slow_radius: float = 0.0):
    """Linear speed: constant v_c (7.5). Optional slow-down (off by default, ``slow_radius = 0``):
    v_c·min(1, distance/slow_radius) within ``slow_radius`` of a goal. Returns (N,) or a scalar."""
    if slow_radius <= 0.0 or distance is None:
        return np.asarray(v_c, dtype=float)
    return v_c * np.minimum(1.0, np.asarray(distance, dtype=float) / slow_radius)


def feedforward_velocity(plan_control, direction, speed, feedback_gain: float):
    """Desired velocity u*(x, t) + feedback_gain·speed·(−∇U)/‖∇U‖ (N, 2) (beyond the paper).

    ``plan_control`` (N, 2) is the planner's own control field at the agents: advected by it, agents
    move as the PDE moves ℘* — the feedback along −∇U (5.5) only corrects their deviation. Without
    it, a plan that moves at the agents' top speed (the planner saturates u at v_max) leaves
    feedback-only agents hours behind. A zero direction adds no feedback.
    """
    return np.asarray(plan_control, dtype=float) + feedback_gain * integrator_velocity(direction, speed)


def slide_along_obstacles(velocity, rho, away, rho0: float):
    """``velocity`` (N, 2) without its component toward the nearest obstacle where ρ < ρ₀.

    ``rho`` (N,) and ``away`` (N, 2) are ρ and ∇ρ of (5.4). The feed-forward velocity comes from a
    grid plan that is blind to an obstacle's exact edge; within the repulsion's reach the agent keeps
    only the tangential part of it (and whatever the feedback's repulsion adds), so it can still
    pass a gap but never drives into a wall.
    """
    v = np.asarray(velocity, dtype=float)
    n = np.asarray(away, dtype=float)
    approach = np.minimum(np.einsum('ij,ij->i', v, n), 0.0)
    return v - np.where(np.asarray(rho) < rho0, approach, 0.0)[:, None] * n


def integrator_velocity(direction, speed):
    """Single-integrator command: ``speed`` (≤ v_max, scalar or (N,)) along ``direction`` (N, 2) = −∇U;
    zero where the direction vanishes."""
    d = np.asarray(direction, dtype=float)
    norm = np.linalg.norm(d, axis=-1, keepdims=True)
    unit = np.divide(d, norm, out=np.zeros_like(d), where=norm > 0)
    return unit * np.asarray(speed, dtype=float)[..., None]
