"""Conservative finite-volume transport of the agent PDF ℘: ∂℘/∂t + ∇·(℘ v) = ν∇²℘.

This is (3.4) / (4.21) discretised as in (6.4): the divergence theorem on every cell, with

* advective face flux F = L_f · (a⁺ ℘_upwind) — first-order upwind, the face velocity a being the
  mean of the two adjacent cell-centre velocity components normal to the face;
* diffusive face flux −ν L_f (℘_R − ℘_L)/d (two-point, second order);
* no flux through the outer walls (the zero-flux form of (3.8)) and none through any face that
  touches an obstacle cell, so obstacle cells keep exactly the mass they start with (zero, (3.9));
* explicit Euler in time with ``n`` equal substeps per plan interval, ``n`` chosen so that the
  diagonal of I + hA stays ≥ 0 (h·outflow-rate ≤ cfl ≤ 1, default 0.9). Every entry of I + hA is then ≥ 0, so
  ℘ ≥ 0 holds exactly, and each column of A sums to zero, so mass is conserved to round-off.

The spatial operator is a ``scipy.sparse`` matrix A(v) with d℘/dt = A ℘ on the flattened cells
(row-major (ny, nx): flat index = iy·nx + ix). A step is linear in ℘, the discrete adjoint of a
step is its transpose, and :func:`transport_vjp` gives the derivative of μᵀA(v)q with respect to
the cell-centre velocities — exactly what the indirect method needs.

Units are the caller's: lengths as in the grid, velocities length/time, ν length²/time.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp


@dataclass(frozen=True)
class FaceLayout:
    """The open interior faces of a grid.

    x-faces join cell ``x_left[f]`` to its +x neighbour ``x_right[f]``; y-faces join ``y_low[f]``
    to its +y neighbour ``y_high[f]`` (flat cell indices). Faces on the outer wall do not exist
    and faces touching a blocked (obstacle) cell are left out: that is the zero-flux condition.
    """

    shape: tuple
    dx: float
    dy: float
    open_x: np.ndarray      # (ny, nx−1) bool: x-face between (iy, ix) and (iy, ix+1) is open
    open_y: np.ndarray      # (ny−1, nx) bool: y-face between (iy, ix) and (iy+1, ix) is open
    x_left: np.ndarray
    x_right: np.ndarray
    y_low: np.ndarray
    y_high: np.ndarray

    @property
    def n_cells(self) -> int:
        return self.shape[0] * self.shape[1]

    @property
    def cell_area(self) -> float:
        return self.dx * self.dy

    @classmethod
    def from_grid(cls, grid, blocked: np.ndarray | None = None) -> 'FaceLayout':
        """Faces of ``grid``; ``blocked`` (ny, nx) bool defaults to ``grid.obstacle_mask()``."""
        ny, nx = grid.shape
        blocked = grid.obstacle_mask() if blocked is None else np.asarray(blocked, bool)
        index = np.arange(ny * nx).reshape(ny, nx)
        open_x = ~(blocked[:, :-1] | blocked[:, 1:])
        open_y = ~(blocked[:-1, :] | blocked[1:, :])
        return cls(shape=(ny, nx), dx=grid.dx, dy=grid.dy, open_x=open_x, open_y=open_y,
                   x_left=index[:, :-1][open_x], x_right=index[:, 1:][open_x],
                   y_low=index[:-1, :][open_y], y_high=index[1:, :][open_y])

    @cached_property
    def csr_pattern(self) -> tuple:
        """Fixed sparsity of A: (slot of each face entry, indices, indptr, slot of each diagonal).

        Entries are ordered as :func:`transport_operator` emits them (per axis: high←low, low←high,
        low diagonal, high diagonal), then one explicit diagonal per cell so I + hA keeps the same
        pattern. Building A is then a ``bincount`` into fixed slots instead of a COO conversion.
        """
        n = self.n_cells
        rows = [np.concatenate([hi, lo, lo, hi]) for lo, hi in ((self.x_left, self.x_right), (self.y_low, self.y_high))]
        cols = [np.concatenate([lo, hi, lo, hi]) for lo, hi in ((self.x_left, self.x_right), (self.y_low, self.y_high))]
        cells = np.arange(n)
        keys = np.concatenate(rows + [cells]) * n + np.concatenate(cols + [cells])
        unique, slot = np.unique(keys, return_inverse=True)
        indptr = np.searchsorted(unique // n, np.arange(n + 1))
        # int32 indices: scipy then skips its per-construction scan of int64 index contents (2.4× faster)
        index_dtype = np.int32 if keys.size < np.iinfo(np.int32).max else np.int64
        return slot[:-n], (unique % n).astype(index_dtype), indptr.astype(index_dtype), slot[-n:]

    def face_velocities(self, velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normal velocity at open x- and y-faces: the mean of the two cell-centre values.

        ``velocity`` (2, ny, nx), component 0 = x. Returns (a_x (n_xfaces,), a_y (n_yfaces,)).
        """
        vx = velocity[0].ravel()
        vy = velocity[1].ravel()
        return (0.5 * (vx[self.x_left] + vx[self.x_right]),
                0.5 * (vy[self.y_low] + vy[self.y_high]))


def transport_operator(layout: FaceLayout, velocity: np.ndarray, diffusion: float = 0.0) -> sp.csr_matrix:
    """Sparse A(v) with d℘/dt = A ℘ (flattened cells): the FV form (6.4) of (3.4)/(4.21).

    ``velocity`` (2, ny, nx) is the total drift v = u + currents at cell centres. For a face
    between cells L (low side) and R with normal velocity a and diffusivity ν, the rate of mass
    moving L→R is c_RL = a⁺/d + ν/d² and R→L is c_LR = a⁻/d + ν/d² (per unit density, d the cell
    spacing normal to the face, a⁺ = max(a, 0), a⁻ = max(−a, 0)). Each goes once into a source
    diagonal and once into the receiving row, so every column of A sums to zero.
    """
    ax, ay = layout.face_velocities(velocity)
    vals = []
    for a, d in ((ax, layout.dx), (ay, layout.dy)):
        low_to_high = np.maximum(a, 0.0) / d + diffusion / d ** 2
        high_to_low = np.maximum(-a, 0.0) / d + diffusion / d ** 2
        vals += [low_to_high, high_to_low, -low_to_high, -high_to_low]
    slot, indices, indptr, _ = layout.csr_pattern
    n = layout.n_cells
    data = np.bincount(slot, np.concatenate(vals), indices.size)
    return sp.csr_matrix((data, indices, indptr), shape=(n, n))


def max_outflow_rate(operator: sp.spmatrix) -> float:
    """Largest per-cell outflow rate −A_ii (1/time): the explicit-Euler positivity limit is h ≤ 1/rate."""
    return float(max(0.0, -operator.diagonal().min()))


def outflow_rate_bound(dx: float, dy: float, speed_x: float, speed_y: float, diffusion: float = 0.0) -> float:
    """Tight upper bound on −A_ii for any field with |v_x| ≤ speed_x, |v_y| ≤ speed_y.

    With face velocities that are means of cell values, a cell's outflow through its two x-faces
    is max((v_i + v_{i+1})/2, 0) + max(−(v_{i−1} + v_i)/2, 0): each term alone is ≤ speed_x and
    when both are positive their sum is (v_{i+1} − v_{i−1})/2 ≤ speed_x (attained by
    v_{i−1} = −speed_x, v_{i+1} = +speed_x); per dx, likewise in y. Used to fix the
    substep count a priori so that it does not jump with the control, which keeps the discrete
    cost a smooth function of the control.
    """
    return speed_x / dx + speed_y / dy + 2.0 * diffusion * (1.0 / dx ** 2 + 1.0 / dy ** 2)


def substep_count(rate: float, dt: float, cfl: float = 0.9) -> int:
    """Explicit-Euler substeps over an interval ``dt`` so that h·rate ≤ cfl (cfl ≤ 1 keeps ℘ ≥ 0)."""
    if not 0.0 < cfl <= 1.0:
        raise ValueError(f'cfl must be in (0, 1], got {cfl}')
    return max(1, math.ceil(dt * rate / cfl))


def step_matrix(operator: sp.spmatrix, h: float) -> sp.csr_matrix:
    """One explicit Euler substep as a matrix: ℘ ← (I + hA) ℘ (same sparsity as A when A stores its diagonal)."""
    a = operator if sp.isspmatrix_csr(operator) else sp.csr_matrix(operator)
    rows = np.repeat(np.arange(a.shape[0]), np.diff(a.indptr))
    on_diagonal = a.indices == rows
    if np.count_nonzero(on_diagonal) != a.shape[0]:
        return (sp.identity(a.shape[0], format='csr') + h * a).tocsr()
    return sp.csr_matrix((h * a.data + on_diagonal, a.indices, a.indptr), shape=a.shape)


def advance(p: np.ndarray, step: sp.spmatrix, n_substeps: int, keep_states: bool = False):
    """Apply ``step`` (from :func:`step_matrix`) ``n_substeps`` times to the flat density ``p``.

    Returns the final density, or with ``keep_states`` all states (n_substeps + 1, n_cells),
    state 0 being ``p`` (the adjoint needs the states the fluxes were computed from).
    """
    q = np.asarray(p, dtype=float)
    if not keep_states:
        for _ in range(n_substeps):
            q = step @ q
        return q
    states = np.empty((n_substeps + 1, q.size))
    states[0] = q
    for s in range(n_substeps):
        states[s + 1] = step @ states[s]
    return states


def advance_adjoint(cotangent: np.ndarray, step: sp.spmatrix, n_substeps: int) -> np.ndarray:
    """Discrete adjoint of :func:`advance`: μ_s = (I + hA)ᵀ μ_{s+1}, from μ_n = ``cotangent``.

    Returns all cotangents (n_substeps + 1, n_cells); row s is the sensitivity to state s.
    """
    step_t = step.T          # CSC view of the same arrays: its matvec is as fast, and nothing is copied
    mus = np.empty((n_substeps + 1, cotangent.size))
    mus[n_substeps] = cotangent
    for s in range(n_substeps - 1, -1, -1):
        mus[s] = step_t @ mus[s + 1]
    return mus


def transport_vjp(layout: FaceLayout, velocity: np.ndarray, states: np.ndarray, cotangents: np.ndarray,
                  h: float) -> np.ndarray:
    """∂/∂v of Σ_s μ_{s+1}ᵀ (h A(v) q_s), the velocity sensitivity of the substeps of one interval.

    ``states`` (n, n_cells) holds q_0..q_{n−1} (the states each step was taken from) and
    ``cotangents`` (n, n_cells) μ_1..μ_n. The advective flux of :func:`transport_operator` is
    piecewise linear in the face velocity a: ∂F/∂a = q_L for a > 0, q_R for a < 0; at a = 0
    exactly (e.g. the zero initial guess) the mean of the two is used (a central subgradient).
    Returns (2, ny, nx): each face's sensitivity split ½/½ onto its two cells (face velocity is
    their mean). Diffusion does not depend on v and contributes nothing.
    """
    n_cells = layout.n_cells
    shape = (states.shape[0],) + layout.shape
    q = states.reshape(shape)
    mu = cotangents.reshape(shape)
    # Σ_s over substeps before touching faces: the upwind side of a face is the same for every
    # substep of the interval, so only four neighbour correlations and one self term are needed.
    self_term = np.einsum('syx,syx->yx', mu, q)
    ax, ay = layout.face_velocities(velocity)
    grads = []
    for axis, a, d, low, high, is_open in ((2, ax, layout.dx, layout.x_left, layout.x_right, layout.open_x),
                                           (1, ay, layout.dy, layout.y_low, layout.y_high, layout.open_y)):
        lo = (slice(None),) * axis + (slice(None, -1),)
        hi = (slice(None),) * axis + (slice(1, None),)
        mu_high_q_low = np.einsum('syx,syx->yx', mu[hi], q[lo])[is_open]     # Σ μ_R q_L
        mu_low_q_high = np.einsum('syx,syx->yx', mu[lo], q[hi])[is_open]     # Σ μ_L q_R
        self_low = self_term[lo[1:]][is_open]                                 # Σ μ_L q_L
        self_high = self_term[hi[1:]][is_open]                                # Σ μ_R q_R
        from_low = mu_high_q_low - self_low        # Σ (μ_R − μ_L) q_L
        from_high = self_high - mu_low_q_high      # Σ (μ_R − μ_L) q_R
        face = (h / d) * np.where(a > 0, from_low, np.where(a < 0, from_high, 0.5 * (from_low + from_high)))
        grads.append(0.5 * (np.bincount(low, face, n_cells) + np.bincount(high, face, n_cells)))
    return np.stack(grads).reshape((2,) + layout.shape)


def interval_substeps(layout: FaceLayout, velocities: np.ndarray, times: np.ndarray, diffusion: float = 0.0,
                      cfl: float = 0.9, speed_bound: tuple | None = None) -> np.ndarray:
    """Substep count per interval (K,) for total velocities (K, 2, ny, nx) over ``times`` (K+1,).

    With ``speed_bound`` = (sx, sy) the count comes from :func:`outflow_rate_bound` (fixed,
    control-independent); otherwise from the actual operator of each interval.
    """
    dts = np.diff(times)
    if speed_bound is not None:
        rate = outflow_rate_bound(layout.dx, layout.dy, speed_bound[0], speed_bound[1], diffusion)
        return np.array([substep_count(rate, dt, cfl) for dt in dts])
    return np.array([substep_count(max_outflow_rate(transport_operator(layout, v, diffusion)), dt, cfl)
                     for v, dt in zip(velocities, dts)])


def propagate(grid, initial_density: np.ndarray, velocities: np.ndarray, times: np.ndarray,
              diffusion: float = 0.0, cfl: float = 0.9, blocked: np.ndarray | None = None) -> np.ndarray:
    """Forward solve of (3.4): densities (K+1, ny, nx) at ``times`` from ℘(t_0) = ``initial_density``.

    ``velocities`` (K, 2, ny, nx): total drift (control + currents) held constant over each
    interval [t_k, t_{k+1}). Substeps per interval from the actual operator's outflow rate.
    """
    layout = FaceLayout.from_grid(grid, blocked)
    velocities = np.asarray(velocities, float)
    substeps = interval_substeps(layout, velocities, times, diffusion, cfl)
    frames = np.empty((len(times),) + grid.shape)
    frames[0] = initial_density
    q = np.asarray(initial_density, float).ravel()
    for k, (v, n) in enumerate(zip(velocities, substeps)):
        step = step_matrix(transport_operator(layout, v, diffusion), (times[k + 1] - times[k]) / n)
        q = advance(q, step, n)
        frames[k + 1] = q.reshape(grid.shape)
    return frames
