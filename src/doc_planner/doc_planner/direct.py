"""Direct DOC (6.1)–(6.8): a z-component GMM per plan frame, velocity recovered from continuity, SLSQP.

Reading of (6.5) used here (README, the choices table):

* Variables ζ = the GMM parameters of frames 1..K (:mod:`doc_planner.gmm`: softmax weights,
  means, Cholesky covariances with a floor ε = (½·max(dx, dy))², so Σ w = 1 and Σ ≻ εI by
  construction). Frame 0 is the problem's ``initial_density`` exactly (so replanning from an
  observed density works); a GMM fit of it only seeds frames 1..K.
* ℘_k on the grid = the GMM at the cell centres, ZEROED in obstacle cells and renormalised so
  Σ℘_k·A = 1 (the normalisation constraint of (6.5) holds by construction). Mass the GMM puts on
  obstacles is moved to the open cells; the obstacle cost term (w_r ∫℘U_rep) pushes the
  components away from obstacles.
* Dynamics (6.4)/(6.5): per interval the control is the potential flow u = ∇φ solving the
  discrete continuity equation ∇·(℘̄∇φ) = −(℘_{k+1} − ℘_k)/Δt + (drift terms) on the open cells,
  ℘̄ = (℘_k + ℘_{k+1})/2, no flux through walls or obstacle faces (the graph Laplacian has no such
  faces; one cell per connected region is pinned, φ = 0). Among all fields carrying ℘_k to ℘_{k+1}
  it has the least kinetic energy ∫℘̄|u|² (Benamou–Brenier), so energy and speed are functions of
  ζ. Currents ν and diffusion D enter as known face fluxes ℘̄ν − D∇℘̄, so u is the CONTROL
  (currents excluded). Conductances use ℘̄_f + δ, δ = 1e-6/|W_open| (keeps the Laplacian definite
  where GMM tails underflow). Cell-centre u = mean of the two face gradients per axis (a wall or
  obstacle face counts as zero normal velocity).
* Speed bound |u| ≤ v_max: SLSQP inequalities c_{k,b} = 1 − √LSE_τ(s_c|u_c|²/v_max²) ≥ 0, one
  per interval and per block b of cells (``speed_blocks`` × ``speed_blocks`` blocks: a max over
  the whole grid linearises badly when its argmax jumps). LSE (τ = 0.005) is a smooth upper bound
  of the max; s_c = 1 − exp(−m_c/m₀), cell mass m_c = ℘̄_c A, m₀ = 2e-6, restricts the bound to
  cells that hold agents. SLSQP iterates can be infeasible (e.g. at the iteration limit): the best
  iterate with every c ≥ −0.01 (|u| ≤ 1.01 v_max in cells with mass ≥ 5e-5) is returned, with
  success=False if that is not the last one.
* Published plan (:func:`track_frames`): the GMM frames satisfy (6.4) only approximately — the
  first-order upwind scheme adds numerical diffusion a GMM frame does not have (ch7_currents: one
  interval of (6.4) from a GMM frame under its flow lands within 0.1 km of the next frame's mean
  but with 0.2–0.6 km² more variance; L1 0.09–0.40 per interval, README) — so what is returned
  is the FV propagation from ℘0 of the control steering toward each GMM frame from the density
  reached, saturated at v_max. Its frames are exactly what its control produces; J is evaluated
  on them, the GMM frames' J is ``J_gmm``.
* ``fv_penalty`` w (default 0) adds w Σ_k ∫(FV(℘_k, u_k) − ℘_{k+1})² to the SQP's J (gradient by
  the discrete adjoint of (6.4)). Measured on ch7_currents (40 iterations): w = 1e3 and 1e4 lower
  the largest L1 between GMM and published frames from 0.43 to 0.36 and 0.25 — nowhere near
  0.02 — and raise the published J from 8509 to 8527 and 8702 (KL(℘(T)‖g) 0.87 → 1.06, 2.08
  bits). It cannot remove the smearing, so it is off.
* Cost: J = Σ_k Δt_k L(℘_k, u_{k−1}) (problem.total_cost) + Σ_k Δt_k w_S S(μ_k) for each of the
  problem's ``mixture_terms``, e.g. a :class:`FormationTerm` (7.6). Gradients are analytic: the GMM Jacobian, the renormalisation and
  the adjoint of the Laplacian solve (tests compare them with finite differences).
* Optimiser: scipy SLSQP (SQP with a BFGS Hessian, (6.6)–(6.8)). Means are scaled by a tenth of
  the workspace, J so that the first step is ≤ 0.05 in those units, and a box on ζ
  (:meth:`DirectObjective.bounds`) keeps steps where the linearised constraints mean something.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import Bounds, linear_sum_assignment, minimize, nnls
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.sparse.linalg import splu

from . import fv
from .gmm import GMM, PARAMS_PER_COMPONENT, as_gmm, fit_gmm, gmm_density_jacobian, pack_gmm, unpack_gmm
from .obstacles import obstacle_distance
from .problem import DOCProblem, PlanResult, fv_residual, lagrangian, total_cost

SPEED_LSE_TAU = 0.005
SPEED_MASS_SCALE = 2e-6
HEAVY_CELL_MASS = 5e-5        # s_c ≥ 1 − e^{−25}: the speed bound holds in full in these cells
FEASIBILITY_TOL = 0.01        # c ≥ −0.01 ⇒ |u| ≤ 1.01 v_max in heavy cells
GUESS_SPEED_FRACTION = 0.8
FIRST_STEP = 0.05


@dataclass
class FormationTerm:
    """w_S · S (7.6): S = Σ_{pairs m<ℓ} |‖μ_m − μ_ℓ‖ − a| on the GMM means of a frame.

    All pairs by default (z = 3 gives the equilateral triangle of edge a of 7.2.1). |·| is smoothed
    as √(x² + ε²) − ε, ε = 1e-3·a, so SQP sees a differentiable cost.
    """

    edge: float
    weight: float = 1.0
    pairs: tuple | None = None
    name: str = 'formation'

    def value_and_grad(self, means: np.ndarray) -> tuple[float, np.ndarray]:
        """S and dS/dμ (z, 2) for means (z, 2)."""
        z = means.shape[0]
        pairs = np.array(self.pairs if self.pairs is not None else
                         [(m, l) for m in range(z) for l in range(m + 1, z)], int).reshape(-1, 2)
        diff = means[pairs[:, 0]] - means[pairs[:, 1]]
        dist = np.maximum(np.linalg.norm(diff, axis=1), 1e-12)
        eps = 1e-3 * self.edge
        gap = dist - self.edge
        smooth = np.sqrt(gap ** 2 + eps ** 2)
        coeff = (gap / smooth / dist)[:, None] * diff
        grad = np.zeros_like(means)
        np.add.at(grad, pairs[:, 0], coeff)
        np.add.at(grad, pairs[:, 1], -coeff)
        return float((smooth - eps).sum()), grad


class ContinuityFlow:
    """Potential-flow control between two grid densities (module docstring) and its adjoint.

    Faces f join cells a_f → b_f (+x or +y). Sparse operators on flattened cells: E (faces × cells)
    the signed incidence (+1 at a, −1 at b), G = −diag(1/d) E the face gradient, M = |E|/2 the
    face average, C (2·cells × faces) the face-to-cell-centre velocity average.
    """

    def __init__(self, grid, currents=None, diffusion: float = 0.0):
        layout = fv.FaceLayout.from_grid(grid)
        self.grid, n = grid, grid.nx * grid.ny
        a = np.concatenate([layout.x_left, layout.y_low])
        b = np.concatenate([layout.x_right, layout.y_high])
        axis = np.concatenate([np.zeros(layout.x_left.size, int), np.ones(layout.y_low.size, int)])
        nf, faces = a.size, np.arange(a.size)
        self.spacing = np.where(axis == 0, grid.dx, grid.dy)
        self.length = np.where(axis == 0, grid.dy, grid.dx)
        self.E = sp.csr_matrix((np.r_[np.ones(nf), -np.ones(nf)], (np.r_[faces, faces], np.r_[a, b])), shape=(nf, n))
        self.G = sp.diags(-1.0 / self.spacing) @ self.E
        self.M = abs(self.E) * 0.5
        self.C = sp.csr_matrix((np.full(2 * nf, 0.5), (np.r_[axis * n + a, axis * n + b], np.r_[faces, faces])),
                               shape=(2 * n, nf))
        open_cells = ~grid.obstacle_mask().ravel()
        self.floor = 1e-6 / (open_cells.sum() * grid.cell_area)
        _, labels = connected_components(self.E.T @ self.E, directed=False)
        open_idx = np.flatnonzero(open_cells)
        pinned = np.zeros(n, bool)
        pinned[open_idx[np.unique(labels[open_idx], return_index=True)[1]]] = True
        self.free = np.flatnonzero(open_cells & ~pinned)
        self.E_free = self.E[:, self.free].tocsc()
        # Known face fluxes (currents, diffusion) are linear in ℘̄: flux = K ℘̄ (faces × cells).
        self.K = None
        if currents is not None or diffusion:
            K = sp.diags(diffusion * self.length / self.spacing) @ self.E   # −D (℘̄_b − ℘̄_a)/d · len
            if currents is not None:
                c = np.asarray(currents, float).reshape(2, -1)
                nu = 0.5 * (c[axis, a] + c[axis, b])
                K = K + sp.diags(nu * self.length) @ self.M
            self.K = K.tocsr()

    def solve(self, p_from, p_to, dt: float) -> dict:
        """Control u (2, ny, nx) carrying ``p_from`` to ``p_to`` over ``dt``; returns a cache dict."""
        pf, pt = np.ravel(p_from), np.ravel(p_to)
        pbar = 0.5 * (pf + pt)
        w = (self.M @ pbar + self.floor) * self.length / self.spacing
        # SPD graph Laplacian: a symmetric ordering (minimum degree on A + Aᵀ) factors ~1.5× faster.
        lu = splu((self.E_free.T @ sp.diags(w) @ self.E_free).tocsc(), permc_spec='MMD_AT_PLUS_A',
                  options=dict(SymmetricMode=True))
        rhs = (pt - pf) * self.grid.cell_area / dt
        if self.K is not None:
            rhs = rhs + self.E.T @ (self.K @ pbar)
        phi = np.zeros(pf.size)
        phi[self.free] = lu.solve(rhs[self.free])
        u = (self.C @ (self.G @ phi)).reshape((2,) + self.grid.shape)
        return dict(u=u, phi=phi, lu=lu, pbar=pbar, dt=dt)

    def vjp(self, cache: dict, grad_u, grad_pbar=None):
        """(∂/∂p_from, ∂/∂p_to) of Σ grad_u·u (+ Σ grad_pbar·℘̄): grad_u (..., 2, ny, nx) → (..., ny, nx) each."""
        n = self.grid.nx * self.grid.ny
        lead = np.shape(grad_u)[:-3]
        g_u = np.asarray(grad_u, float).reshape(-1, 2 * n)
        g_phi = (self.G.T @ (self.C.T @ g_u.T))                      # (cells, B)
        lam = np.zeros((n, g_u.shape[0]))
        lam[self.free] = cache['lu'].solve(np.ascontiguousarray(g_phi[self.free]), trans='T')
        e_lam = self.E @ lam                                         # λ_a − λ_b per face
        g_w = -e_lam * (self.E @ cache['phi'])[:, None]
        g_pbar = self.M.T @ (g_w * (self.length / self.spacing)[:, None])
        if self.K is not None:
            g_pbar = g_pbar + self.K.T @ e_lam
        if grad_pbar is not None:
            g_pbar = g_pbar + np.asarray(grad_pbar, float).reshape(-1, n).T
        g_rhs = lam * self.grid.cell_area / cache['dt']
        shape = lead + self.grid.shape
        return (0.5 * g_pbar - g_rhs).T.reshape(shape), (0.5 * g_pbar + g_rhs).T.reshape(shape)


def speed_constraints(u: np.ndarray, pbar: np.ndarray, cell_area: float, max_speed: float, blocks: np.ndarray,
                      n_blocks: int):
    """c_b = 1 − √LSE_τ over block b of s_c|u_c|²/v² (module docstring), b = 0..n_blocks−1.

    ``blocks`` (ny·nx,) block label per cell. Returns c (B,), ∂c/∂u (B, 2, ny, nx), ∂c/∂℘̄ (B, ny, nx).
    The square root makes c affine in |u|, a better model for SQP's linearisation.
    """
    mass = np.maximum(np.ravel(pbar) * cell_area, 0.0)
    decay = np.exp(-mass / SPEED_MASS_SCALE)
    gate = 1.0 - decay
    speed2 = (u.reshape(2, -1) ** 2).sum(0) / max_speed ** 2
    y = gate * speed2
    top = np.full(n_blocks, -np.inf)
    np.maximum.at(top, blocks, y)
    expo = np.exp((y - top[blocks]) / SPEED_LSE_TAU)
    total = np.bincount(blocks, expo, n_blocks)
    lse = np.maximum(top + SPEED_LSE_TAU * np.log(total), 1e-300)
    outer = -0.5 / np.sqrt(lse[blocks]) * expo / total[blocks]       # ∂c_b/∂y_c for the cell's block
    n = y.size
    cells = np.arange(n)
    grad_u = np.zeros((n_blocks, 2, n))
    grad_u[blocks, :, cells] = ((outer * gate * 2.0 / max_speed ** 2) * u.reshape(2, -1)).T
    grad_pbar = np.zeros((n_blocks, n))
    grad_pbar[blocks, cells] = outer * speed2 * decay * cell_area / SPEED_MASS_SCALE
    shape = u.shape[1:]
    return 1.0 - np.sqrt(lse), grad_u.reshape((n_blocks, 2) + shape), grad_pbar.reshape((n_blocks,) + shape)


def saturate_speed(u: np.ndarray, max_speed: float) -> np.ndarray:
    """u scaled down to |u| = v_max in the cells where it is faster (the delivered control)."""
    speed = np.sqrt((u ** 2).sum(axis=-3, keepdims=True))
    return u * np.minimum(1.0, max_speed / np.maximum(speed, 1e-300))


class DirectObjective:
    """x ↦ J, ∇J, speed constraints and their Jacobian for the direct method (cached per x)."""

    def __init__(self, problem: DOCProblem, components: int, cov_floor: float, speed_blocks: int = 4,
                 fv_penalty: float = 0.0):
        self.problem = problem
        self.fv_penalty = fv_penalty
        self.substeps = problem.fv_substeps()
        grid = problem.grid
        self.z, self.cov_floor = components, cov_floor
        self.centres = grid.centres()
        self.open = (~grid.obstacle_mask()).ravel().astype(float)
        self.flow = ContinuityFlow(grid, problem.currents, problem.diffusion)
        self.K = problem.n_intervals
        self.dts = np.diff(problem.times)
        by = np.minimum(np.arange(grid.ny) * speed_blocks // grid.ny, speed_blocks - 1)
        bx = np.minimum(np.arange(grid.nx) * speed_blocks // grid.nx, speed_blocks - 1)
        self.blocks = (by[:, None] * speed_blocks + bx[None, :]).ravel()
        self.n_blocks = speed_blocks ** 2
        length = 0.1 * max(grid.x_max - grid.x_min, grid.y_max - grid.y_min)
        per = np.array([1.0, length, length, 1.0, length, 1.0])       # a, μx, μy, l0, l1, l2
        self.scale = np.tile(per, self.K * components)
        self._cache_key, self._cache = None, None
        self.n_evaluations = 0

    def bounds(self) -> Bounds:
        """Box on ζ: logits in [−20, 20], means inside W, Cholesky diagonal in [1e-3, 2]·size and
        off-diagonal within ±2·size (size = the longer side of W)."""
        g = self.problem.grid
        size = max(g.x_max - g.x_min, g.y_max - g.y_min)
        lo = np.array([-20.0, g.x_min, g.y_min, np.log(1e-3 * size), -2.0 * size, np.log(1e-3 * size)])
        hi = np.array([20.0, g.x_max, g.y_max, np.log(2.0 * size), 2.0 * size, np.log(2.0 * size)])
        n = self.K * self.z
        return Bounds(np.tile(lo, n) / self.scale, np.tile(hi, n) / self.scale)

    def zeta(self, x) -> np.ndarray:
        return (np.asarray(x, float) * self.scale).reshape(self.K, self.z * PARAMS_PER_COMPONENT)

    def forward(self, x) -> dict:
        key = np.asarray(x, float).tobytes()
        if key == self._cache_key:
            return self._cache
        self.n_evaluations += 1
        prob = self.problem
        shape, cell_area = prob.grid.shape, prob.grid.cell_area
        zeta = self.zeta(x)
        f, jac_f = gmm_density_jacobian(self.centres, zeta, self.cov_floor)       # (K, N), (K, N, P)
        f, jac_f = f * self.open, jac_f * self.open[:, None]
        mass = f.sum(1) * cell_area
        p_flat = f / mass[:, None]
        # ℘ = m f / Z with Z = A Σ m f: ∂℘/∂ζ = (∂f/∂ζ − ℘ A Σ_x ∂f/∂ζ) / Z
        jac_p = (jac_f - p_flat[..., None] * cell_area * jac_f.sum(1, keepdims=True)) / mass[:, None, None]
        density = np.concatenate([prob.initial_density.reshape(1, -1), p_flat]).reshape((self.K + 1,) + shape)
        flows = [self.flow.solve(density[i], density[i + 1], self.dts[i]) for i in range(self.K)]
        u = np.stack([fl['u'] for fl in flows])
        lag = np.empty(self.K + 1)
        g_p, g_u, terms = np.zeros_like(density), np.zeros_like(u), {}
        for k in range(self.K + 1):
            lag[k], per_term, dl_p, dl_u = lagrangian(prob.terms, k, density[k], u[max(k - 1, 0)])
            if k > 0:
                g_p[k], g_u[k - 1] = self.dts[k - 1] * dl_p, self.dts[k - 1] * dl_u
                for name, value in per_term.items():
                    terms[name] = terms.get(name, 0.0) + self.dts[k - 1] * value
        J = float(np.dot(self.dts, lag[1:]))
        if self.fv_penalty:
            terms['fv_consistency'] = self._fv_penalty(density, u, g_p, g_u)
            J += terms['fv_consistency']
        g_means, f_values = None, None
        if prob.mixture_terms:          # terms on the frames' mixture means, e.g. (7.6)
            means = unpack_gmm(zeta, self.cov_floor).means                          # (K, z, 2)
            f_values, g_means = np.zeros(self.K), np.zeros(means.shape)
            for term in prob.mixture_terms:
                values, grads = zip(*(term.value_and_grad(m) for m in means))
                weighted = term.weight * np.array(values)
                f_values += weighted
                g_means += term.weight * self.dts[:, None, None] * np.stack(grads)
                charged = float(np.dot(self.dts, weighted))
                terms[term.name] = terms.get(term.name, 0.0) + charged
                J += charged
            lag[1:] += f_values
        speed = [speed_constraints(u[i], fl['pbar'], cell_area, prob.max_speed, self.blocks, self.n_blocks)
                 for i, fl in enumerate(flows)]
        self._cache_key = key
        self._cache = dict(zeta=zeta, density=density, jac_p=jac_p, flows=flows, u=u, J=J, lag=lag, terms=terms,
                           g_p=g_p, g_u=g_u, g_means=g_means, f_values=f_values, speed=speed,
                           cons=np.concatenate([s[0] for s in speed]))
        return self._cache

    def _fv_penalty(self, density, u, g_p, g_u) -> float:
        """w Σ_k ∫ r_k² dx, r_k = FV(℘_k, u_k) − ℘_{k+1} under (6.4) (raw flows u_k); adds its gradient
        to g_p, g_u in place (discrete adjoint of the scheme, as the indirect method's)."""
        prob, layout, total = self.problem, self.problem.fv_layout, 0.0
        area = prob.grid.cell_area
        for k in range(self.K):
            drift = prob.drift(u[k])
            h = self.dts[k] / self.substeps[k]
            step = fv.step_matrix(fv.transport_operator(layout, drift, prob.diffusion), h)
            states = fv.advance(density[k].ravel(), step, self.substeps[k], keep_states=True)
            r = states[-1] - density[k + 1].ravel()
            total += self.fv_penalty * area * float(r @ r)
            mus = fv.advance_adjoint(2.0 * self.fv_penalty * area * r, step, self.substeps[k])
            g_p[k] += mus[0].reshape(prob.grid.shape)
            g_p[k + 1] -= (2.0 * self.fv_penalty * area * r).reshape(prob.grid.shape)
            g_u[k] += fv.transport_vjp(layout, drift, states[:-1], mus[1:], h)
        return total

    def objective(self, x):
        """(J, ∂J/∂x)."""
        c = self.forward(x)
        g_p = c['g_p'].reshape(self.K + 1, -1).copy()
        for i, fl in enumerate(c['flows']):
            g_from, g_to = self.flow.vjp(fl, c['g_u'][i])
            g_p[i] += g_from.ravel()
            g_p[i + 1] += g_to.ravel()
        grad = np.einsum('kn,knp->kp', g_p[1:], c['jac_p'])
        if c['g_means'] is not None:
            grad.reshape(self.K, self.z, PARAMS_PER_COMPONENT)[..., 1:3] += c['g_means']
        return c['J'], grad.ravel() * self.scale

    def constraints(self, x):
        return self.forward(x)['cons']

    def constraints_jacobian(self, x) -> np.ndarray:
        """(K·B, n_x): the constraints of interval i depend on frames i and i+1 only."""
        c = self.forward(x)
        B, P = self.n_blocks, self.z * PARAMS_PER_COMPONENT
        jac = np.zeros((self.K, B, self.K, P))
        for i, (fl, (_, g_u, g_pbar)) in enumerate(zip(c['flows'], c['speed'])):
            g_from, g_to = self.flow.vjp(fl, g_u, g_pbar)                       # (B, ny, nx) each
            jac[i, :, i] = g_to.reshape(B, -1) @ c['jac_p'][i]                 # frame i+1 is variable row i
            if i > 0:
                jac[i, :, i - 1] = g_from.reshape(B, -1) @ c['jac_p'][i - 1]
        return jac.reshape(self.K * B, -1) * self.scale

    def plan(self, x) -> tuple:
        """Delivered (density (K+1, ny, nx), saturated control (K, 2, ny, nx), raw control)."""
        c = self.forward(x)
        return c['density'], saturate_speed(c['u'], self.problem.max_speed), c['u']


def _floored(gmm: GMM, cov_floor: float) -> GMM:
    """Covariances lifted so every eigenvalue exceeds 1.05·floor (the parameterisation needs Σ − εI ≻ 0)."""
    vals, vecs = np.linalg.eigh(gmm.covs)
    vals = np.maximum(vals, 1.05 * cov_floor + 1e-12)
    return GMM(gmm.weights, gmm.means, np.einsum('zij,zj,zkj->zik', vecs, vals, vecs))


def _fit_density(grid, density, components, cov_floor) -> GMM:
    return fit_gmm(grid.centres(), np.ravel(density) * grid.cell_area, components, cov_floor=1.05 * cov_floor)


def initial_guess(problem: DOCProblem, components: int, cov_floor: float, initial_gmm=None, guess=None) -> np.ndarray:
    """ζ (K, z·6) for frames 1..K.

    Frame-0 mixture: ``initial_gmm`` or an EM fit of the initial density. ``guess``: None → if a
    term carries a goal density ``g`` (the KL term), blend ζ (logits, log-Cholesky) linearly from the
    frame-0 mixture to an EM fit of g, components paired by the Hungarian method on their means,
    the means moving at 0.8·v_max along obstacle-avoiding routes (:func:`_route`) until they arrive
    (or the horizon ends first); otherwise hold the frame-0 mixture. A GMM-like ``guess`` replaces
    the fit of g; an array (K, z·6) is used as is.
    """
    K = problem.n_intervals
    if guess is not None and not hasattr(guess, 'weights') and np.ndim(guess) == 2:
        return np.asarray(guess, float).reshape(K, -1)
    start = _floored(as_gmm(initial_gmm), cov_floor) if initial_gmm is not None else \
        _fit_density(problem.grid, problem.initial_density, components, cov_floor)
    goal = None
    if guess is not None:
        goal = _floored(as_gmm(guess), cov_floor)
    else:
        for term in problem.terms:
            if getattr(term, 'g', None) is not None and np.shape(term.g) == problem.grid.shape:
                goal = _fit_density(problem.grid, term.g, start.components, cov_floor)
                break
    z0 = pack_gmm(start, cov_floor)
    if goal is None:
        return np.tile(z0, (K, 1))
    cost = np.linalg.norm(start.means[:, None] - goal.means[None], axis=2)
    _, order = linear_sum_assignment(cost)
    goal = GMM(goal.weights[order], goal.means[order], goal.covs[order])
    z1 = pack_gmm(goal, cov_floor)
    clearance = 2.0 * float(np.sqrt(np.linalg.eigvalsh(np.concatenate([start.covs, goal.covs]))[:, -1].max()))
    paths = [_route(problem.grid, a, b, clearance) for a, b in zip(start.means, goal.means)]
    lengths = np.array([np.linalg.norm(np.diff(p, axis=0), axis=1).sum() for p in paths])
    # Means travel along obstacle-avoiding routes at 0.8·v_max (a feasible start for SLSQP) and then
    # hold; weights and covariances blend over the same time.
    speed = GUESS_SPEED_FRACTION * problem.max_speed
    elapsed = problem.times[1:] - problem.times[0]
    reach = max(lengths.max() / speed, problem.times[1] - problem.times[0])
    frac = np.minimum(1.0, elapsed / reach)
    zeta = ((1.0 - frac)[:, None] * z0[None] + frac[:, None] * z1[None]).reshape(K, -1, PARAMS_PER_COMPONENT)
    for j, path in enumerate(paths):
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        s = np.minimum(speed * elapsed, arc[-1])
        zeta[:, j, 1] = np.interp(s, arc, path[:, 0])
        zeta[:, j, 2] = np.interp(s, arc, path[:, 1])
    return zeta.reshape(K, -1)


def _route(grid, a, b, clearance: float) -> np.ndarray:
    """Polyline (m, 2) from a to b avoiding obstacles: the straight segment when it keeps ``clearance``
    (or the endpoints' own clearance), else Dijkstra over the 8-connected open cells, with a cost that
    grows within ``clearance`` of obstacles, shortened by string pulling."""
    if not grid.obstacles:
        return np.array([a, b], float)
    rho_a, rho_b = obstacle_distance(np.array([a, b]), grid.obstacles)[0]

    def clear(p, q):
        n = max(2, int(np.ceil(np.linalg.norm(q - p) / (0.25 * min(grid.dx, grid.dy)))))
        pts = p[None] + np.linspace(0.0, 1.0, n)[:, None] * (q - p)[None]
        need = min(clearance, rho_a, rho_b, *obstacle_distance(np.array([p, q]), grid.obstacles)[0]) - 1e-9
        return obstacle_distance(pts, grid.obstacles)[0].min() >= need

    a, b = np.asarray(a, float), np.asarray(b, float)
    if clear(a, b):
        return np.array([a, b])
    ny, nx = grid.shape
    rho = grid.obstacle_distance().ravel()
    open_cells = rho > 0
    idx = np.arange(nx * ny).reshape(ny, nx)
    penalty = 1.0 + 4.0 * np.clip(1.0 - rho / clearance, 0.0, 1.0)
    rows, cols, vals = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):        # the four edge directions
        src = idx[max(0, -dy):ny - max(0, dy), max(0, -dx):nx - max(0, dx)].ravel()
        dst = src + dy * nx + dx
        ok = open_cells[src] & open_cells[dst]
        step = np.hypot(dx * grid.dx, dy * grid.dy)
        rows.append(src[ok]), cols.append(dst[ok])
        vals.append(step * 0.5 * (penalty[src[ok]] + penalty[dst[ok]]))
    graph = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nx * ny,) * 2)
    iy, ix = grid.cell_index(np.array([a, b]))
    src_cell, dst_cell = idx[iy[0], ix[0]], idx[iy[1], ix[1]]
    _, pred = dijkstra(graph, directed=False, indices=dst_cell, return_predecessors=True)
    cells = [src_cell]
    while cells[-1] != dst_cell and pred[cells[-1]] >= 0:          # walk the predecessor tree to b
        cells.append(pred[cells[-1]])
    centres = grid.centres()
    pts = np.vstack([a, centres[cells[1:-1]], b]) if len(cells) > 2 else np.array([a, b])
    keep, i = [pts[0]], 0
    while i < len(pts) - 1:                                        # string pulling
        j = len(pts) - 1
        while j > i + 1 and not clear(pts[i], pts[j]):
            j -= 1
        keep.append(pts[j])
        i = j
    return np.array(keep)


def plan_mixtures(result: PlanResult) -> GMM:
    """The per-frame mixtures of a direct plan: weights (K, z), means (K, z, 2), covs (K, z, 2, 2) of frames 1..K."""
    return unpack_gmm(np.asarray(result.x).reshape(result.extra['frames'], -1), result.extra['cov_floor'])


def solve_direct(problem: DOCProblem, components: int = 6, max_iter: int = 200, tol: float = 1e-6, callback=None,
                 initial_gmm=None, guess=None, speed_blocks: int = 4, fv_penalty: float = 0.0) -> PlanResult:
    """Solve the DOC problem by the direct method (module docstring) with scipy SLSQP.

    ``components`` z (ignored when ``initial_gmm`` is given: its component count is used);
    ``tol`` is SLSQP's ftol on the scaled J (module docstring); ``callback(iteration, J)`` after
    every iteration; ``speed_blocks`` per axis for the speed constraints;
    ``problem.mixture_terms`` (e.g. a :class:`FormationTerm`) are charged on the frames' mixture means;
    ``guess`` see :func:`initial_guess`. ``result.x`` holds ζ of frames 1..K (see
    :func:`plan_mixtures`); ``result.extra``: J_initial, cov_floor, components, frames, nfev,
    max_speed_raw (largest unsaturated |u| over cells with mass ≥ 5e-5), saturated_mass (mean over
    intervals of the mass in cells whose raw |u| exceeded v_max), optimizer_feasible (the returned
    iterate meets the speed constraints), J_trace (the optimiser's J after each iteration).

    The plan returned (density, velocity, J, terms, lagrangian) is :func:`track_frames` of the
    returned iterate's GMM frames: frames exactly the FV propagation (6.4) of the returned control,
    J re-evaluated on them with the same quadrature (problem.total_cost). ``extra`` keeps the
    optimiser's side: density_gmm (its frames), J_gmm / terms_gmm / J_gmm_initial (J on them and
    their saturated flows), fv_mismatch (Σ|℘_k − ℘^gmm_k|·A per interval k = 1..K, unit mass) and
    fv_mismatch_gmm (the GMM frames' own one-interval residual under (6.4), :func:`fv_residual`).
    J_initial is the published-plan J of the initial guess.
    """
    start = time.perf_counter()
    grid = problem.grid
    if initial_gmm is not None:
        components = as_gmm(initial_gmm).components
    cov_floor = (0.5 * max(grid.dx, grid.dy)) ** 2
    objective = DirectObjective(problem, components, cov_floor, speed_blocks, fv_penalty)
    zeta0 = initial_guess(problem, components, cov_floor, initial_gmm, guess)
    bounds = objective.bounds()
    x0 = np.clip(zeta0.ravel() / objective.scale, bounds.lb, bounds.ub)
    J0 = _published(problem, objective, x0)
    # SLSQP's first step is the steepest-descent step on the scaled J (identity Hessian): make it
    # FIRST_STEP long in the scaled variables so it stays where the linearisation holds.
    j_scale = max(float(np.abs(objective.objective(x0)[1]).max()) / FIRST_STEP, 1e-12)
    iteration, trace = [0], []
    best = dict(x=None, J=np.inf)

    def keep_if_best(x):
        state = objective.forward(x)
        if state['cons'].min() >= -FEASIBILITY_TOL and state['J'] < best['J']:
            best.update(x=np.array(x, copy=True), J=state['J'])

    keep_if_best(x0)

    def report(xk):
        iteration[0] += 1
        keep_if_best(xk)
        trace.append(objective.forward(xk)['J'])
        if callback is not None:
            callback(iteration[0], trace[-1])

    def fun(x):
        J, g = objective.objective(x)
        return J / j_scale, g / j_scale

    opt = minimize(fun, x0, jac=True, method='SLSQP', callback=report, bounds=bounds,
                   constraints=[dict(type='ineq', fun=objective.constraints, jac=objective.constraints_jacobian)],
                   options=dict(maxiter=max_iter, ftol=tol))
    # SLSQP iterates may violate the speed bound (e.g. at the iteration limit): deliver the best
    # iterate that satisfies it (|u| ≤ 1.01 v_max in cells with mass), if any.
    keep_if_best(opt.x)
    x_best, message, success = opt.x, str(opt.message), bool(opt.success)
    optimizer_feasible = best['x'] is not None
    if optimizer_feasible and not np.array_equal(best['x'], opt.x):
        x_best = best['x']
        message += '; returned the best iterate satisfying the speed bound'
        success = False
    elif best['x'] is None:
        message += '; no iterate satisfied the speed bound (delivered velocity saturated)'
        success = False
    opt.x = x_best
    gmm_density, gmm_velocity, raw = objective.plan(opt.x)
    gmm_J = _gmm_cost(problem, objective, opt.x)
    plan = _published(problem, objective, opt.x)
    _, grad = objective.objective(opt.x)
    cons = objective.constraints(opt.x)
    active = cons < 1e-6
    residual = grad
    if active.any():
        jac = objective.constraints_jacobian(opt.x)[active]
        mult, _ = nnls(jac.T, grad)
        residual = grad - jac.T @ mult
    pbar = 0.5 * (gmm_density[:-1] + gmm_density[1:])
    heavy = pbar * grid.cell_area >= HEAVY_CELL_MASS
    raw_speed = np.sqrt((raw ** 2).sum(1))
    saturated = raw_speed > problem.max_speed
    return PlanResult(
        method='direct', times=problem.times.copy(), density=plan['density'], velocity=plan['velocity'],
        J=plan['J'], terms=plan['terms'], lagrangian=plan['lagrangian'], nit=int(opt.nit),
        grad_norm=float(np.abs(residual).max()), success=success, message=message,
        runtime_s=time.perf_counter() - start, x=objective.zeta(opt.x).ravel(),
        extra=dict(J_initial=J0['J'], J_gmm=gmm_J[0], terms_gmm=gmm_J[1],
                   J_gmm_initial=_gmm_cost(problem, objective, x0)[0], density_gmm=gmm_density,
                   cov_floor=cov_floor, components=components, frames=problem.n_intervals,
                   nfev=objective.n_evaluations, optimizer_feasible=optimizer_feasible, J_trace=trace,
                   max_speed_raw=float(raw_speed[heavy].max()) if heavy.any() else 0.0,
                   saturated_mass=float((pbar * saturated).sum() * grid.cell_area / problem.n_intervals),
                   fv_mismatch=plan['fv_mismatch'].tolist(),
                   fv_mismatch_gmm=fv_residual(problem, gmm_density, gmm_velocity).tolist()))


def _gmm_cost(problem, objective, x) -> tuple:
    """(J, terms) on the optimiser's own GMM frames and their saturated flows (the J_gmm diagnostic)."""
    density, velocity, _ = objective.plan(x)
    J, terms, _ = total_cost(problem, density, velocity)
    for name in _mixture_names(problem):
        terms[name] = objective.forward(x)['terms'][name]
        J += terms[name]
    return float(J), terms


def _mixture_names(problem: DOCProblem) -> list:
    """Names of the problem's mixture terms, once each, in order."""
    return list(dict.fromkeys(t.name for t in problem.mixture_terms))


def track_frames(problem: DOCProblem, flow: ContinuityFlow, frames: np.ndarray) -> tuple:
    """The published plan: the FV propagation (6.4) from ℘0 of the control that steers toward each frame.

    Per interval k: u_k = the continuity flow (6.5) from the density the scheme has reached, ℘^fv_k,
    to the optimiser's frame ℘_{k+1}, saturated at v_max; ℘^fv_{k+1} = FV(℘^fv_k, u_k) with the
    control-independent substeps of :meth:`DOCProblem.fv_substeps` (the indirect method's). The
    frames are thus exactly what their control produces. Recovering u from ℘^fv_k rather than from
    ℘_k keeps the first-order upwind smearing of (6.4) from accumulating: propagated from ℘0 under
    the flows between the GMM frames themselves, ch7_currents ended 18.4 bits from g instead of 0.60
    (200 iterations; README).

    Returns (density (K+1, ny, nx), control (K, 2, ny, nx), fv_mismatch (K,) = Σ|℘^fv_{k+1} − ℘_{k+1}|·A).
    """
    substeps = problem.fv_substeps()
    dts = np.diff(problem.times)
    density = np.empty_like(frames)
    density[0] = problem.initial_density
    control = np.empty((problem.n_intervals, 2) + problem.grid.shape)
    for k in range(problem.n_intervals):
        control[k] = saturate_speed(flow.solve(density[k], frames[k + 1], dts[k])['u'], problem.max_speed)
        density[k + 1] = problem.fv_interval(k, density[k], control[k], substeps)
    mismatch = np.abs(density[1:] - frames[1:]).sum((1, 2)) * problem.grid.cell_area
    return density, control, mismatch


def _published(problem: DOCProblem, objective: DirectObjective, x) -> dict:
    """The plan published for iterate x (:func:`track_frames`) with J, terms and L re-evaluated on it.

    Mixture terms (e.g. the formation error (7.6)) are defined on the GMM means only; they are added
    as the optimiser has them.
    """
    state = objective.forward(x)
    density, velocity, mismatch = track_frames(problem, objective.flow, state['density'])
    J, terms, lag = total_cost(problem, density, velocity)
    for name in _mixture_names(problem):
        terms[name] = state['terms'][name]
        J += terms[name]
        lag[1:] += state['f_values']
    return dict(density=density, velocity=velocity, J=float(J), terms=terms, lagrangian=lag, fv_mismatch=mismatch)

