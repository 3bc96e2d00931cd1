"""Kernel density estimate ℘̂ of the agents (dissertation (5.6)–(5.10)) and its prediction (5.1).

Choices of the paper, kept: Gaussian kernel (5.8), bandwidth matrix H = c·I with c = bandwidth²
(so |H|^(-1/2) = 1/c), equal weights w = 1/N_i (5.1.1). Units: positions in any length unit L,
density in 1/L², gradient in 1/L³. Everything is vectorised and broadcasts over leading batch axes,
so the same function serves one agent (its own position, its own kernel set), a whole simulated
swarm at once (one kernel set per agent, padded + masked) and the monitor's grid.
"""
from __future__ import annotations

import numpy as np

_GRID_CHUNK = 4096          # grid points per evaluation block (bounds memory to chunk × n × 16 bytes)
# Kernels farther than this many bandwidths from an evaluation point are left out of the sum (the
# agents' control): each contributes less than e^{-6²/2} = 1.5e-8 of a kernel's peak 1/(2πc) to ℘̂
# (see :func:`truncation_error_bound`). Measured (README "Benchmarks"): at 6 bandwidths ℘̂ and ∇℘̂
# change by ~1e-15 relative and the KL/J of a run not at all; 4.5 is barely cheaper.
TRUNCATION_BANDWIDTHS = 6.0


def truncation_error_bound(bandwidth: float, n_bandwidths: float) -> tuple:
    """Upper bounds on |Δ℘̂| and |Δ∇℘̂| when kernels beyond r = n_bandwidths·h are left out of (5.10).

    With weights w_k = 1/N_i summing to at most 1, every left-out kernel has d ≥ r, so
    |Δ℘̂| ≤ K(r) = e^{−r²/2c}/(2πc) and, since |∇K(d)| = K(d)·d/c decreases for d ≥ h,
    |Δ∇℘̂| ≤ K(r)·r/c (for n_bandwidths ≥ 1). Returns (density bound, gradient bound).
    """
    c = float(bandwidth) ** 2
    r = float(n_bandwidths) * float(bandwidth)
    peak = np.exp(-0.5 * r * r / c) / (2.0 * np.pi * c)
    return peak, peak * max(r, float(bandwidth)) / c


def near_kernels(points, centres, mask, radius: float):
    """Indices of the kernels within ``radius`` of each point, compacted to the front.

    ``points`` (B, 2), ``centres`` (B, n, 2), ``mask`` (B, n) valid entries. Returns ``index``
    (B, m) into the n kernels and ``valid`` (B, m), m the largest count of near kernels in the
    batch (padding entries point at kernel 0 and are invalid). A stable sort keeps the kernels'
    order, so the sums over them add the same terms as the full sum minus the far ones.
    """
    d2 = ((np.asarray(centres, float) - np.asarray(points, float)[:, None, :]) ** 2).sum(axis=-1)
    near = np.asarray(mask, bool) & (d2 <= float(radius) ** 2)
    m = max(int(near.sum(axis=1).max(initial=0)), 1)
    index = np.argsort(~near, axis=1, kind='stable')[:, :m]
    return index, np.take_along_axis(near, index, axis=1)


def kde(points, centres, bandwidth: float, mask=None, values=None, count=None):
    """℘̂ (5.10) and ∇℘̂ at ``points``.

    ``points`` (..., M, 2); ``centres`` (..., n, 2) kernel centres; leading axes broadcast.
    ``mask`` (..., n) bool marks the valid centres of padded batches (weights 1/N_i over the valid
    ones). ``values`` (..., n), optional, multiplies each kernel (Σ w_k v_k K: e.g. a momentum
    density for the monitor's kernel-averaged velocity). ``count`` (...,), optional: N_i of the
    weights 1/N_i when ``centres`` holds only the kernels near the points (:func:`near_kernels`);
    default the number of valid centres. Returns ``density`` (..., M) and
    ``gradient`` (..., M, 2). An empty kernel set gives 0.
    """
    pts = np.asarray(points, dtype=float)
    ctr = np.asarray(centres, dtype=float)
    c = float(bandwidth) ** 2
    diff = pts[..., :, None, :] - ctr[..., None, :, :]                     # (..., M, n, 2)
    kernel = np.exp(-0.5 * np.einsum('...k,...k->...', diff, diff) / c) / (2.0 * np.pi * c)
    if mask is None:
        weights = np.full(ctr.shape[:-1], 1.0 / max(ctr.shape[-2], 1))
    else:
        m = np.asarray(mask, dtype=float)
        n_i = m.sum(axis=-1, keepdims=True) if count is None else np.asarray(count, float)[..., None]
        weights = m / np.maximum(n_i, 1.0)
    if values is not None:
        weights = weights * np.asarray(values, dtype=float)
    wk = kernel * weights[..., None, :]                                      # (..., M, n)
    density = wk.sum(axis=-1)
    gradient = -np.einsum('...mn,...mnk->...mk', wk, diff) / c
    return density, gradient


def kde_on_grid(x, y, centres, bandwidth: float, values=None):
    """℘̂ and ∇℘̂ on the grid of cell centres ``x`` (nx,), ``y`` (ny,) from ``centres`` (n, 2).

    ``values`` as in :func:`kde`. Returns density (ny, nx) and gradient (ny, nx, 2) — the project's
    row = y convention.
    """
    xx, yy = np.meshgrid(np.asarray(x, float), np.asarray(y, float))
    pts = np.column_stack([xx.ravel(), yy.ravel()])
    dens = np.empty(pts.shape[0])
    grad = np.empty((pts.shape[0], 2))
    for start in range(0, pts.shape[0], _GRID_CHUNK):
        block = slice(start, start + _GRID_CHUNK)
        dens[block], grad[block] = kde(pts[block], centres, bandwidth, values=values)
    return dens.reshape(xx.shape), grad.reshape(xx.shape + (2,))


def predict_centres(xy, theta, speed, horizon):
    """Kernel centres advected over ``horizon`` with their agents' velocities (v cosθ, v sinθ).

    For a mixture of kernels each moving with a constant velocity this is the exact solution of the
    advection equation (3.5), i.e. ℘̂(x, t + δt) of (5.1). ``xy`` (..., n, 2); ``theta``, ``speed``,
    ``horizon`` broadcast to (..., n) (horizon may differ per kernel, e.g. t + δt − stamp).
    """
    step = np.asarray(speed, dtype=float) * np.asarray(horizon, dtype=float)
    th = np.asarray(theta, dtype=float)
    return np.asarray(xy, dtype=float) + np.stack([step * np.cos(th), step * np.sin(th)], axis=-1)
