"""The kernels that can matter to a robot during one tick: O(kernels near it), not O(N).

A robot's kernel set holds (nearly) every robot of the swarm once gossip has spread (5.1.1), but a
Gaussian kernel (5.8) farther than a few bandwidths from the evaluation point adds almost nothing to
℘̂ (5.10) or ∇℘̂ (:func:`doc_planner.kde.truncation_error_bound`). Once per tick, before the control
substeps, :func:`near_kernel_state` keeps only the kernels whose predicted centre (5.1) can come
within ``kde_cutoff`` bandwidths of the robot's predicted position at some substep of the tick: both
move on straight lines during a tick — a kernel at its row's velocity (dead reckoning), the robot
at most at v_c plus the fastest current any kernel carries, plus 4σ√dt of integrator noise. The
weights stay 1/N_i over the whole set (``count``), so ℘̂ is the paper's estimate with only the
far terms left out.
"""
from __future__ import annotations

import numpy as np

from doc_planner.kde import near_kernels, predict_centres

from doc_msgs_py.kernels import SPEED, STAMP, THETA, X, Y


def tick_reach(config, kernels, mask, dt: float) -> float:
    """The distance within which a kernel must be now to matter during a tick of ``dt``.

    ``kde_cutoff`` bandwidths (√2·h for the ``functional`` attraction, which evaluates K_2H),
    plus how far a kernel and the robot can close in during ``dt``: the fastest kernel's speed
    twice (its own motion and, as a bound of the currents, the robot's drift) and v_c, plus 4σ√dt.
    """
    h = config.bandwidth * (np.sqrt(2.0) if config.attraction == 'functional' else 1.0)
    v_kernel = float(np.max(np.where(mask, kernels[..., SPEED], 0.0), initial=0.0))
    return (config.kde_cutoff * h + dt * (2.0 * v_kernel + config.speed)
            + 4.0 * config.noise_sigma * np.sqrt(dt))


def near_kernel_state(config, kernels, mask, own, t: float, dt: float):
    """(kernels, mask, own, count) restricted to the kernels near each robot for the tick [t, t + dt].

    ``kernels`` (B, n, 6), ``mask`` (B, n), ``own`` (B,) as in :class:`doc_agents.core.SwarmState`.
    ``count`` (B,) is every robot's N_i (valid kernels before the restriction). With
    ``config.kde_cutoff`` infinite the input is returned unchanged (count None: full sums).
    """
    if not np.isfinite(config.kde_cutoff):
        return kernels, mask, own, None
    horizon = (t + config.lookahead - kernels[..., STAMP]) if config.dead_reckoning else config.lookahead
    centres = predict_centres(kernels[..., [X, Y]], kernels[..., THETA], kernels[..., SPEED],
                              np.maximum(horizon, 0.0))
    rows = np.arange(kernels.shape[0])
    index, valid = near_kernels(centres[rows, own], centres, mask, tick_reach(config, kernels, mask, dt))
    near_own = np.argmax(index == np.asarray(own)[:, None], axis=1)     # the own kernel is at distance 0
    return (np.take_along_axis(kernels, index[..., None], axis=1), valid, near_own,
            np.asarray(mask, bool).sum(axis=1))
