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


def kde(points, centres, bandwidth: float, mask=None, values=None):
    """℘̂ (5.10) and ∇℘̂ at ``points``.

    ``points`` (..., M, 2); ``centres`` (..., n, 2) kernel centres; leading axes broadcast.
    ``mask`` (..., n) bool marks the valid centres of padded batches (weights 1/N_i over the valid
    ones). ``values`` (..., n), optional, multiplies each kernel (Σ w_k v_k K: e.g. a momentum
    density for the monitor's kernel-averaged velocity). Returns ``density`` (..., M) and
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
        weights = m / np.maximum(m.sum(axis=-1, keepdims=True), 1.0)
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
