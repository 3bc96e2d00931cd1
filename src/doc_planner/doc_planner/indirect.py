"""Indirect DOC (6.2): parameterised control, forward PDE, discrete adjoint, gradient (6.12), L-BFGS-B.

Control parameterisation (6.9): u_j(x, t) = V · sat(w)_j, w_j(x, t) = Σ_m φ_m(x) α_{j,m}(t), with

* φ_m: bilinear hat functions on a ``basis_size`` × ``basis_size`` lattice of nodes spanning W
  (corners included). They are a partition of unity, so a uniform flow is representable, and
  sparse (each cell touches 4 nodes).
* α piecewise constant over each plan interval [t_k, t_{k+1}), dimensionless (scaled by V).
* speed bound by smooth saturation sat(w) = w/(1 + |w|^P)^(1/P), P = ``SATURATION_POWER`` = 4:
  |u| < V = ``max_speed`` holds exactly at every cell and interval, with no optimiser bounds, and
  u ≈ V·w for small w. P = 4 rather than 2 because the optimum usually runs at the speed bound:
  with P = 2 reaching 99 % of V needs |w| ≈ 7 where the slope has decayed as |w|⁻³ and L-BFGS
  crawls; with P = 4, |w| = 3 already gives 99.7 % (measured on the test navigation problem:
  P = 2 stopped at 300 iterations with |pg|∞ = 2e-2, P = 4 converged in 129).

Gradient: the *discrete* adjoint of exactly the forward scheme of :mod:`doc_planner.fv` (every
Euler substep transposed, :func:`fv.advance_adjoint`), plus the velocity sensitivity of the fluxes
(:func:`fv.transport_vjp`) — the discrete counterpart of (4.22) and of the integrand of (6.11)/(6.12)
(∂L/∂u − ∇λ·(℘ ∂f/∂u)), chained through the saturation and the basis. It matches central finite
differences to round-off level (tests/unit/test_indirect.py).

Substeps are fixed per interval from the a-priori speed bound (V + max|currents| per axis), not
from the current control, so the discrete J is a smooth function of α (a control-dependent step
count would make J jump whenever the count changes).
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from scipy.optimize import minimize

from . import fv
from .problem import DOCProblem, PlanResult, lagrangian


def hat_basis(grid, basis_size) -> sp.csr_matrix:
    """Bilinear hat functions φ_m at the cell centres, (ny·nx, my·mx) sparse, columns row-major (y, x).

    ``basis_size``: nodes per axis (int, ≥ 2) or (mx, my). Node lattice spans [x_min, x_max] ×
    [y_min, y_max]; rows sum to one (partition of unity).
    """
    mx, my = (basis_size, basis_size) if np.isscalar(basis_size) else tuple(basis_size)
    if mx < 2 or my < 2:
        raise ValueError(f'basis_size needs at least 2 nodes per axis, got {basis_size}')

    def hats_1d(centres, lo, hi, m):
        nodes = np.linspace(lo, hi, m)
        spacing = nodes[1] - nodes[0]
        return sp.csr_matrix(np.maximum(0.0, 1.0 - np.abs(centres[:, None] - nodes[None, :]) / spacing))

    return sp.kron(hats_1d(grid.y, grid.y_min, grid.y_max, my),
                   hats_1d(grid.x, grid.x_min, grid.x_max, mx), format='csr')


SATURATION_POWER = 4    # even, so |w|^P is a polynomial in w and the saturation is smooth


def saturate(w: np.ndarray, max_speed: float, power: int = SATURATION_POWER) -> tuple[np.ndarray, np.ndarray]:
    """u = V·w·s, s = (1 + |w|^P)^(−1/P), |·| over axis −3 (the (2, ny, nx) component axis). Returns (u, s)."""
    s = (1.0 + (w ** 2).sum(axis=-3, keepdims=True) ** (power // 2)) ** (-1.0 / power)
    return max_speed * w * s, s


def saturate_vjp(w: np.ndarray, s: np.ndarray, grad_u: np.ndarray, max_speed: float,
                 power: int = SATURATION_POWER) -> np.ndarray:
    """Pull ∂J/∂u back through :func:`saturate`: V (s g − s^(P+1) |w|^(P−2) (w·g) w)."""
    w_dot_g = (w * grad_u).sum(axis=-3, keepdims=True)
    r_pm2 = (w ** 2).sum(axis=-3, keepdims=True) ** ((power - 2) // 2)
    return max_speed * (s * grad_u - s ** (power + 1) * r_pm2 * w_dot_g * w)


class IndirectObjective:
    """x ↦ J(x) and ∇J(x) for the indirect method; x = α/V flattened from (K, 2, M)."""

    def __init__(self, problem: DOCProblem, basis_size=8, cfl: float = 0.9):
        self.problem = problem
        grid = problem.grid
        self.layout = fv.FaceLayout.from_grid(grid)
        self.basis = hat_basis(grid, basis_size)
        self.basis_t = self.basis.T.tocsr()
        self.n_basis = self.basis.shape[1]
        self.n_intervals = problem.n_intervals
        self.shape_x = (self.n_intervals, 2, self.n_basis)
        cur = np.zeros(2) if problem.currents is None else np.abs(problem.currents).reshape(2, -1).max(axis=1)
        self.speed_bound = (problem.max_speed + cur[0], problem.max_speed + cur[1])
        self.substeps = fv.interval_substeps(self.layout, None, problem.times, problem.diffusion, cfl,
                                             speed_bound=self.speed_bound)
        self.dts = np.diff(problem.times)
        self.n_evaluations = 0

    @property
    def size(self) -> int:
        return int(np.prod(self.shape_x))

    def _field(self, x: np.ndarray) -> np.ndarray:
        """w = Σ φ_m α_m at the cell centres, (K, 2, ny, nx)."""
        coeffs = np.asarray(x, float).reshape(-1, self.n_basis)
        return (self.basis @ coeffs.T).T.reshape((self.n_intervals, 2) + self.problem.grid.shape)

    def control(self, x: np.ndarray) -> np.ndarray:
        """The delivered control u (K, 2, ny, nx), |u| < max_speed."""
        return saturate(self._field(x), self.problem.max_speed)[0]

    def evaluate(self, x: np.ndarray, gradient: bool = True) -> dict:
        """Forward solve, cost and (optionally) the adjoint gradient at x.

        Returns dict: J, grad (flat, or None), density (K+1, ny, nx), velocity (control), lagrangian
        (K+1,), terms.
        """
        self.n_evaluations += 1
        prob = self.problem
        shape = prob.grid.shape
        w = self._field(x)
        u, s = saturate(w, prob.max_speed)
        drift = prob.drift(u)

        density = np.empty((self.n_intervals + 1,) + shape)
        density[0] = prob.initial_density
        lag = np.empty(self.n_intervals + 1)
        lag[0] = lagrangian(prob.terms, 0, density[0], u[0])[0]
        terms: dict = {}
        steps, states, d_lp, d_lu = [], [], [], []
        q = density[0].ravel()
        for k in range(self.n_intervals):
            h = self.dts[k] / self.substeps[k]
            step = fv.step_matrix(fv.transport_operator(self.layout, drift[k], prob.diffusion), h)
            traj = fv.advance(q, step, self.substeps[k], keep_states=gradient)
            q = traj[-1] if gradient else traj
            density[k + 1] = q.reshape(shape)
            lag[k + 1], per_term, g_p, g_u = lagrangian(prob.terms, k + 1, density[k + 1], u[k])
            for name, value in per_term.items():
                terms[name] = terms.get(name, 0.0) + self.dts[k] * value
            if gradient:
                steps.append(step)
                states.append(traj)
                d_lp.append(g_p.ravel())
                d_lu.append(g_u)
        J = float(np.dot(self.dts, lag[1:]))
        out = dict(J=J, grad=None, density=density, velocity=u, lagrangian=lag, terms=terms)
        if not gradient:
            return out

        # Reverse sweep: λ is the cotangent of the density at the end of interval k.
        grad_u = np.empty_like(u)
        lam = self.dts[-1] * d_lp[-1]
        for k in range(self.n_intervals - 1, -1, -1):
            h = self.dts[k] / self.substeps[k]
            mus = fv.advance_adjoint(lam, steps[k], self.substeps[k])
            grad_u[k] = (fv.transport_vjp(self.layout, drift[k], states[k][:-1], mus[1:], h)
                         + self.dts[k] * d_lu[k])
            lam = mus[0] + (self.dts[k - 1] * d_lp[k - 1] if k > 0 else 0.0)
        grad_w = saturate_vjp(w, s, grad_u, prob.max_speed)
        out['grad'] = (self.basis_t @ grad_w.reshape(-1, self.basis.shape[0]).T).T.ravel()
        return out

    def __call__(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        res = self.evaluate(x)
        return res['J'], res['grad']


def solve_indirect(problem: DOCProblem, basis_size=8, max_iter: int = 200, tol: float = 1e-5, callback=None,
                   x0: np.ndarray | None = None, ftol: float = 1e-10, cfl: float = 0.9) -> PlanResult:
    """Minimise J over the control parameters with scipy L-BFGS-B (no bounds: the speed bound is built in).

    Stops when the projected-gradient ∞-norm ≤ ``tol`` (J per unit of x = α/V) or the relative
    decrease of J per iteration ≤ ``ftol`` ("no decrease"), or after ``max_iter`` iterations.
    ``callback(iteration, J)`` is called after each iteration. ``x0`` warm-starts (e.g. replanning);
    default zero control. ``result.extra`` holds J_initial, basis_size, n_basis, substeps, nfev.
    """
    if problem.mixture_terms:       # the registry's validation keeps them away (doc_msgs_py.cost_terms)
        raise ValueError(f'the indirect method cannot optimise {[t.name for t in problem.mixture_terms]}: '
                         'they act on the direct method\'s mixture means')
    start = time.perf_counter()
    objective = IndirectObjective(problem, basis_size, cfl)
    x_start = np.zeros(objective.size) if x0 is None else np.asarray(x0, float).ravel()
    if x_start.size != objective.size:
        raise ValueError(f'x0 has {x_start.size} entries, expected {objective.size}')
    initial = objective.evaluate(x_start, gradient=False)
    iteration = [0]

    def report(intermediate_result):
        iteration[0] += 1
        if callback is not None:
            callback(iteration[0], float(intermediate_result.fun))

    opt = minimize(objective, x_start, jac=True, method='L-BFGS-B', callback=report,
                   options=dict(maxiter=max_iter, gtol=tol, ftol=ftol, maxcor=20))
    final = objective.evaluate(opt.x)
    # |V·w·s| < V holds exactly; this only removes a possible 1-ulp rounding excess.
    speed = np.linalg.norm(final['velocity'], axis=1, keepdims=True)
    velocity = final['velocity'] * np.minimum(1.0, problem.max_speed / np.maximum(speed, 1e-300))
    return PlanResult(
        method='indirect', times=problem.times.copy(), density=final['density'], velocity=velocity,
        J=final['J'], terms=final['terms'], lagrangian=final['lagrangian'], nit=int(opt.nit),
        grad_norm=float(np.abs(final['grad']).max()), success=bool(opt.success), message=str(opt.message),
        runtime_s=time.perf_counter() - start, x=opt.x,
        extra=dict(J_initial=initial['J'], basis_size=basis_size, n_basis=objective.n_basis,
                   substeps=objective.substeps.tolist(), nfev=int(opt.nfev)))
