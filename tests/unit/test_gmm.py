"""GMM densities (6.1)-(6.3)/(7.3)-(7.4), the ζ parameterisation and the EM fit."""
import numpy as np
import pytest
from scipy.stats import multivariate_normal

from doc_planner.gmm import (GMM, as_gmm, fit_gmm, gmm_density, gmm_density_jacobian, pack_gmm, sample_gmm,
                             unpack_gmm)

WEIGHTS = np.array([0.2, 0.5, 0.3])
MEANS = np.array([[0.0, 0.0], [3.0, 1.0], [-1.0, 4.0]])
COVS = np.array([[[1.0, 0.3], [0.3, 0.5]], [[2.0, -0.7], [-0.7, 1.0]], [[0.4, 0.0], [0.0, 1.5]]])


def test_density_matches_scipy_multivariate_normal():
    pts = np.random.default_rng(0).normal(scale=3.0, size=(200, 2))
    expected = sum(w * multivariate_normal(m, c).pdf(pts) for w, m, c in zip(WEIGHTS, MEANS, COVS))
    np.testing.assert_allclose(gmm_density(pts, WEIGHTS, MEANS, COVS), expected, rtol=1e-12, atol=1e-300)


def test_density_far_tail_underflows_to_zero_not_nan():
    value = gmm_density(np.array([[1e4, 1e4]]), WEIGHTS, MEANS, COVS)
    assert np.all(np.isfinite(value)) and value[0] == 0.0


def test_pack_unpack_round_trip_and_constraints_by_construction():
    floor = 0.05
    g = unpack_gmm(pack_gmm(GMM(WEIGHTS, MEANS, COVS), floor), floor)
    np.testing.assert_allclose(g.weights, WEIGHTS, rtol=1e-12)
    np.testing.assert_allclose(g.means, MEANS)
    np.testing.assert_allclose(g.covs, COVS, atol=1e-12)
    # Any real ζ gives a valid mixture: weights on the simplex, covariances SPD above the floor.
    zeta = np.random.default_rng(1).normal(scale=3.0, size=(7, 3 * 6))
    h = unpack_gmm(zeta, floor)
    np.testing.assert_allclose(h.weights.sum(-1), 1.0)
    assert np.all(h.weights > 0)
    assert np.all(np.linalg.eigvalsh(h.covs) >= floor * (1 - 1e-12))


def test_param_jacobian_matches_finite_differences():
    rng = np.random.default_rng(2)
    floor = 0.1
    zeta = pack_gmm(GMM(WEIGHTS, MEANS, COVS), floor) + 0.1 * rng.normal(size=18)
    pts = rng.normal(scale=2.0, size=(50, 2))

    def density(z):
        g = unpack_gmm(z, floor)
        return gmm_density(pts, g.weights, g.means, g.covs)

    value, jac = gmm_density_jacobian(pts, zeta, floor)
    h = 1e-6
    fd = np.stack([(density(zeta + h * e) - density(zeta - h * e)) / (2 * h) for e in np.eye(zeta.size)], axis=1)
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-10)
    np.testing.assert_allclose(value, density(zeta))
    # Leading batch axes (one mixture per frame) give the per-frame Jacobians.
    batch = np.stack([zeta, zeta + 0.05])
    _, jac_b = gmm_density_jacobian(pts, batch, floor)
    np.testing.assert_allclose(jac_b[0], jac)
    np.testing.assert_allclose(jac_b[1], gmm_density_jacobian(pts, zeta + 0.05, floor)[1])


def test_sampling_and_weighted_em_fit_recover_the_mixture():
    rng = np.random.default_rng(3)
    truth = GMM(np.array([0.35, 0.65]), np.array([[0.0, 0.0], [5.0, 2.0]]),
                np.array([[[1.0, 0.4], [0.4, 0.8]], [[0.6, 0.0], [0.0, 1.4]]]))
    pts = sample_gmm(truth, 40000, rng)
    fit = fit_gmm(pts, np.ones(len(pts)), 2, rng=np.random.default_rng(0))
    order = np.argsort(fit.means[:, 0])
    np.testing.assert_allclose(fit.weights[order], truth.weights, atol=0.01)
    np.testing.assert_allclose(fit.means[order], truth.means, atol=0.05)
    np.testing.assert_allclose(fit.covs[order], truth.covs, atol=0.06)


def test_as_gmm_accepts_dicts_tuples_and_attribute_objects():
    spec = [{'weight': 0.4, 'mean': [1, 2], 'cov': [[1, 0], [0, 1]]}, {'weight': 0.6, 'mean': [3, 4], 'cov': [[2, 0], [0, 2]]}]
    g = as_gmm(spec)
    assert g.components == 2 and g.covs.shape == (2, 2, 2)
    assert as_gmm((g.weights, g.means, g.covs)).means[1, 1] == 4
    assert as_gmm(g) is g
    with pytest.raises(ValueError):
        as_gmm(([0.5, 0.6], [[0, 0], [1, 1]], [np.eye(2)] * 2))
