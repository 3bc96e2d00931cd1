"""Gaussian mixture densities (6.1)–(6.3) / (7.3)–(7.4) and the unconstrained parameterisation ζ.

Shapes: ``points`` (N, n); a mixture of z components has ``weights`` (z,), ``means`` (z, n),
``covs`` (z, n, n). Units are the caller's (lengths in, 1/length^n out).

Parameterisation used by the direct method (6.3), per component, n = 2, 6 numbers:

    [a, μx, μy, l0, l1, l2]   w = softmax(a),   L = [[e^{l0}, 0], [l1, e^{l2}]],   Σ = L Lᵀ + ε I

so Σ w = 1, w > 0 and Σ SPD hold for every real ζ. ε (``cov_floor``, length²) is a floor on the
covariance eigenvalues: the direct method sets it from the grid spacing so a component can never
shrink below what the grid resolves (a spike between cell centres would be invisible to the cost).
The softmax logits have one redundant direction (adding a constant to all a changes nothing).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PARAMS_PER_COMPONENT = 6


@dataclass(frozen=True)
class GMM:
    """A Gaussian mixture: weights (z,), means (z, n), covs (z, n, n)."""

    weights: np.ndarray
    means: np.ndarray
    covs: np.ndarray

    @property
    def components(self) -> int:
        return self.weights.shape[0]


def as_gmm(spec) -> GMM:
    """A :class:`GMM` from a GMM, anything with .weights/.means/.covs (e.g. the scenario's GMMSpec),
    a (weights, means, covs) tuple, or a list of {'weight', 'mean', 'cov'} dicts."""
    if isinstance(spec, GMM):
        return spec
    if hasattr(spec, 'weights'):
        w, m, c = spec.weights, spec.means, spec.covs
    elif isinstance(spec, (list, tuple)) and spec and isinstance(spec[0], dict):
        w = [comp['weight'] for comp in spec]
        m = [comp['mean'] for comp in spec]
        c = [comp['cov'] for comp in spec]
    else:
        w, m, c = spec
    w = np.atleast_1d(np.asarray(w, float))
    m = np.atleast_2d(np.asarray(m, float))
    c = np.asarray(c, float).reshape(m.shape[0], m.shape[1], m.shape[1])
    if not np.isclose(w.sum(), 1.0, atol=1e-6) or np.any(w < 0):
        raise ValueError(f'mixture weights must be >= 0 and sum to 1, got {w}')
    return GMM(w, m, c)


def gaussian_components(points, means, covs) -> np.ndarray:
    """Component densities f_j(x) (6.1)/(7.3), shape (..., z, N) for means (..., z, n), covs (..., z, n, n).

    Evaluated through the Cholesky factor (log-domain exponent, so far tails underflow to 0
    rather than overflow).
    """
    x = np.atleast_2d(np.asarray(points, float))
    means = np.asarray(means, float)
    chol = np.linalg.cholesky(np.asarray(covs, float))
    diff = x[None, :, :] - means[..., :, None, :]                        # (..., z, N, n)
    # Solve L y = d for every point: y has the Mahalanobis norm |y|² = dᵀΣ⁻¹d.
    n = x.shape[1]
    if n == 2:                                                           # forward substitution, 2×2
        l00, l10, l11 = chol[..., 0, 0, None], chol[..., 1, 0, None], chol[..., 1, 1, None]
        y0 = diff[..., 0] / l00
        y = np.stack([y0, (diff[..., 1] - l10 * y0) / l11], axis=-1)
    else:
        y = np.linalg.solve(chol[..., None, :, :], diff[..., None])[..., 0]
    log_det_half = np.log(np.diagonal(chol, axis1=-2, axis2=-1)).sum(-1)  # ½ log|Σ|
    log_f = -0.5 * (y ** 2).sum(-1) - log_det_half[..., None] - 0.5 * n * np.log(2.0 * np.pi)
    return np.exp(log_f)


def gmm_density(points, weights, means, covs) -> np.ndarray:
    """Mixture density ℘(x) = Σ_j w_j f_j(x) (6.2)/(7.4), shape (..., N)."""
    f = gaussian_components(points, means, covs)
    return np.einsum('...j,...jn->...n', np.asarray(weights, float), f)


def sample_gmm(gmm, n: int, rng: np.random.Generator) -> np.ndarray:
    """n points (n, dim) drawn from the mixture (component by weight, then its Gaussian)."""
    g = as_gmm(gmm)
    comp = rng.choice(g.components, size=n, p=g.weights / g.weights.sum())
    chol = np.linalg.cholesky(g.covs)
    z = rng.standard_normal((n, g.means.shape[1]))
    return g.means[comp] + np.einsum('nij,nj->ni', chol[comp], z)


# ---------------------------------------------------------------- parameterisation ζ (n = 2)

def softmax_weights(logits: np.ndarray) -> np.ndarray:
    """w = softmax(a) along the last axis (max-shifted for stability)."""
    a = logits - logits.max(axis=-1, keepdims=True)
    e = np.exp(a)
    return e / e.sum(axis=-1, keepdims=True)


def cholesky_factor(chol_params: np.ndarray) -> np.ndarray:
    """L = [[e^{l0}, 0], [l1, e^{l2}]] from (..., 3) parameters, shape (..., 2, 2)."""
    L = np.zeros(chol_params.shape[:-1] + (2, 2))
    L[..., 0, 0] = np.exp(chol_params[..., 0])
    L[..., 1, 0] = chol_params[..., 1]
    L[..., 1, 1] = np.exp(chol_params[..., 2])
    return L


def unpack_gmm(zeta, cov_floor: float = 0.0) -> GMM:
    """ζ (..., z·6) → GMM with weights (..., z), means (..., z, 2), covs (..., z, 2, 2) = LLᵀ + εI."""
    par = np.asarray(zeta, float).reshape(np.shape(zeta)[:-1] + (-1, PARAMS_PER_COMPONENT))
    L = cholesky_factor(par[..., 3:6])
    covs = L @ np.swapaxes(L, -1, -2) + cov_floor * np.eye(2)
    return GMM(softmax_weights(par[..., 0]), par[..., 1:3].copy(), covs)


def pack_gmm(gmm, cov_floor: float = 0.0) -> np.ndarray:
    """Inverse of :func:`unpack_gmm` for one mixture: ζ (z·6,).

    Covariances must exceed the floor (Σ − εI SPD); the logits are log w (softmax is invariant to
    the additive constant).
    """
    g = as_gmm(gmm)
    reduced = g.covs - cov_floor * np.eye(2)
    if np.any(np.linalg.eigvalsh(reduced)[:, 0] <= 0):
        raise ValueError(f'covariances must exceed the floor {cov_floor} on every axis')
    L = np.linalg.cholesky(reduced)
    par = np.column_stack([np.log(np.maximum(g.weights, 1e-300)), g.means,
                           np.log(L[:, 0, 0]), L[:, 1, 0], np.log(L[:, 1, 1])])
    return par.ravel()


def gmm_density_jacobian(points, zeta, cov_floor: float = 0.0):
    """℘(x; ζ) on ``points`` and its Jacobian ∂℘(x)/∂ζ.

    ``zeta`` (..., z·6). Returns (density (..., N), jacobian (..., N, z·6)). Closed forms:
    ∂℘/∂a_j = w_j (f_j − ℘); ∂℘/∂μ_j = w_j f_j Σ_j⁻¹d; ∂℘/∂Σ_j = ½ w_j f_j (Σ⁻¹ddᵀΣ⁻¹ − Σ⁻¹) with
    d = x − μ_j, then through Σ = LLᵀ + εI: ∂/∂L = 2 (∂/∂Σ) L and the exp of the diagonal.
    """
    x = np.atleast_2d(np.asarray(points, float))
    zeta = np.asarray(zeta, float)
    par = zeta.reshape(zeta.shape[:-1] + (-1, PARAMS_PER_COMPONENT))
    g = unpack_gmm(zeta, cov_floor)
    f = gaussian_components(x, g.means, g.covs)                          # (..., z, N)
    density = np.einsum('...j,...jn->...n', g.weights, f)
    wf = g.weights[..., None] * f                                        # w_j f_j
    prec = np.linalg.inv(g.covs)                                         # (..., z, 2, 2)
    s = (x[None, :, :] - g.means[..., :, None, :]) @ prec                # Σ⁻¹ d (Σ⁻¹ symmetric)
    d_sigma = 0.5 * wf[..., None, None] * (s[..., :, None] * s[..., None, :] - prec[..., None, :, :])
    d_L = 2.0 * d_sigma @ cholesky_factor(par[..., 3:6])[..., None, :, :]   # (..., z, N, 2, 2)
    jac = np.empty(par.shape[:-1] + (x.shape[0], PARAMS_PER_COMPONENT))     # (..., z, N, 6)
    jac[..., 0] = wf - g.weights[..., None] * density[..., None, :]
    jac[..., 1:3] = wf[..., None] * s
    jac[..., 3] = d_L[..., 0, 0] * np.exp(par[..., 3])[..., None]
    jac[..., 4] = d_L[..., 1, 0]
    jac[..., 5] = d_L[..., 1, 1] * np.exp(par[..., 5])[..., None]
    jac = np.moveaxis(jac, -3, -2)                                       # (..., N, z, 6)
    return density, jac.reshape(jac.shape[:-2] + (-1,))


# ---------------------------------------------------------------- fitting

def fit_gmm(points, point_weights, components: int, rng: np.random.Generator | None = None,
            max_iter: int = 300, tol: float = 1e-9, cov_floor: float = 0.0) -> GMM:
    """Weighted EM fit of a z-component mixture to weighted samples (e.g. cell centres with mass ℘·A).

    Initialised by weighted k-means++ seeding (``rng``, default seed 0, so fits are repeatable);
    ``cov_floor`` (length²) is added to every M-step covariance, keeping them SPD and above the
    floor the direct method's parameterisation needs. Stops when the weighted log-likelihood
    changes by less than ``tol`` (relative).
    """
    rng = np.random.default_rng(0) if rng is None else rng
    x = np.atleast_2d(np.asarray(points, float))
    wts = np.asarray(point_weights, float)
    keep = wts > 0
    x, wts = x[keep], wts[keep] / wts[keep].sum()
    dim = x.shape[1]
    centres = [x[rng.choice(len(x), p=wts)]]
    for _ in range(1, components):
        d2 = ((x[:, None, :] - np.asarray(centres)[None]) ** 2).sum(-1).min(axis=1)
        prob = wts * d2
        centres.append(x[rng.choice(len(x), p=prob / prob.sum())] if prob.sum() > 0 else x[rng.choice(len(x), p=wts)])
    means = np.asarray(centres)
    spread = np.cov(x.T, aweights=wts).reshape(dim, dim)
    covs = np.repeat((spread / components + cov_floor * np.eye(dim))[None], components, axis=0)
    weights = np.full(components, 1.0 / components)
    previous = -np.inf
    for _ in range(max_iter):
        joint = weights[:, None] * gaussian_components(x, means, covs)  # (z, N)
        total = np.maximum(joint.sum(0), 1e-300)
        loglik = float((wts * np.log(total)).sum())
        resp = joint / total * wts                                      # weighted responsibilities
        mass = np.maximum(resp.sum(1), 1e-300)
        weights = mass / mass.sum()
        means = resp @ x / mass[:, None]
        diff = x[None] - means[:, None]
        covs = np.einsum('jn,jna,jnb->jab', resp, diff, diff) / mass[:, None, None] + cov_floor * np.eye(dim)
        covs += 1e-12 * np.trace(spread) * np.eye(dim)                 # never exactly singular
        if abs(loglik - previous) <= tol * max(1.0, abs(loglik)):
            break
        previous = loglik
    return GMM(weights, means, covs)
