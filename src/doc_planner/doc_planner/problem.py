"""The discretised DOC problem shared by the direct and indirect methods (3.10), (6.5), (7.3).

Time quadrature of the running cost (right-end rule):

    J = Σ_{k=1..K} dt_k · L(℘_k, u_{k−1}),   dt_k = t_k − t_{k−1},

i.e. each interval is charged with the density reached at its end under the control that produced
it; ℘_0 is given, so it carries no cost (a control cannot change it). L(t_0) is still reported,
evaluated with the control of interval 0, so plots of L(t) start at t_0. There is no terminal
cost φ (the seed's navigation and coverage costs have none).

L(t) = Σ_terms weight · value(℘, u): see :class:`CostTerm`; the direct method adds the terms on its
mixture means (:class:`MixtureTerm`). Which terms a scenario has, and which methods support them:
the cost-term registry (:mod:`doc_planner.cost_registry`).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Protocol, Sequence, runtime_checkable

import numpy as np

from . import fv
from .grid import Grid


@runtime_checkable
class CostTerm(Protocol):
    """A running-cost term of the Lagrangian L(t)."""

    name: str       # 'kl', 'obstacle', 'energy', 'coverage', 'formation', ...
    weight: float

    def value_and_grad(self, k: int, p: np.ndarray, u: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """Value at frame k (enters L with +weight), d value/dp (ny, nx) — derivative w.r.t. the
        cell values p[i, j], NOT divided by cell area — and d value/du (2, ny, nx) (zeros if the
        term does not depend on u)."""
        ...


@runtime_checkable
class MixtureTerm(Protocol):
    """A running-cost term on the means μ (z, 2) of a frame's Gaussian mixture — defined only for the
    direct method's variables (e.g. the formation error (7.6)); it enters L(t_k), k ≥ 1, with +weight."""

    name: str
    weight: float

    def value_and_grad(self, means: np.ndarray) -> tuple[float, np.ndarray]:
        """Value and d value/dμ (z, 2)."""
        ...


@dataclass
class DOCProblem:
    """One planning problem, in the caller's consistent units (e.g. km and h)."""

    grid: Grid
    times: np.ndarray              # (K+1,) frame times t_0..t_K
    initial_density: np.ndarray    # (ny, nx), grid.integrate(p0) == 1, zero in obstacle cells
    terms: Sequence[CostTerm]
    max_speed: float               # |u| <= max_speed everywhere
    diffusion: float = 0.0         # ν in (3.4), length²/time
    currents: np.ndarray | None = None   # (2, ny, nx) additive drift at cell centres (7.2.2), not a control
    mixture_terms: Sequence[MixtureTerm] = ()   # terms on the direct method's mixture means (direct only)

    def __post_init__(self):
        self.times = np.asarray(self.times, dtype=float)
        self.initial_density = np.asarray(self.initial_density, dtype=float)
        if self.times.ndim != 1 or self.times.size < 2 or np.any(np.diff(self.times) <= 0):
            raise ValueError(f'times must be strictly increasing with at least 2 entries, got {self.times}')
        if self.initial_density.shape != self.grid.shape:
            raise ValueError(f'initial_density shape {self.initial_density.shape} != grid shape {self.grid.shape}')
        if np.any(self.initial_density < 0):
            raise ValueError('initial_density has negative values')
        mass = float(self.grid.integrate(self.initial_density))
        if abs(mass - 1.0) > 1e-6:
            raise ValueError(f'initial_density integrates to {mass}, expected 1')
        if np.any(self.initial_density[self.grid.obstacle_mask()] != 0):
            raise ValueError('initial_density must be zero in obstacle cells')
        if not self.max_speed > 0:
            raise ValueError(f'max_speed must be positive, got {self.max_speed}')
        if self.diffusion < 0:
            raise ValueError(f'diffusion must be >= 0, got {self.diffusion}')
        if self.currents is not None:
            self.currents = np.asarray(self.currents, dtype=float)
            if self.currents.shape != (2,) + self.grid.shape:
                raise ValueError(f'currents shape {self.currents.shape} != {(2,) + self.grid.shape}')

    @property
    def n_intervals(self) -> int:
        return self.times.size - 1

    def drift(self, control: np.ndarray) -> np.ndarray:
        """Total velocity v = u + currents, (..., 2, ny, nx)."""
        return control if self.currents is None else control + self.currents

    @cached_property
    def fv_layout(self) -> fv.FaceLayout:
        """The open faces of the grid (walls and obstacle faces carry no flux, (3.8)–(3.9))."""
        return fv.FaceLayout.from_grid(self.grid)

    def fv_substeps(self, cfl: float = 0.9) -> np.ndarray:
        """Explicit-Euler substeps per interval of the scheme (6.4) for any control with |u| ≤ max_speed.

        From the a-priori outflow bound with speeds V + max|ν| per axis (:func:`fv.outflow_rate_bound`),
        so the count does not depend on the control: the rule of the indirect method, and the one every
        published plan is checked against (:func:`fv_residual`).
        """
        cur = np.zeros(2) if self.currents is None else np.abs(self.currents).reshape(2, -1).max(axis=1)
        return fv.interval_substeps(self.fv_layout, None, self.times, self.diffusion, cfl,
                                    speed_bound=(self.max_speed + cur[0], self.max_speed + cur[1]))

    def fv_interval(self, k: int, density: np.ndarray, control: np.ndarray, substeps: np.ndarray) -> np.ndarray:
        """℘ at t_{k+1} from ℘ = ``density`` at t_k under the control (2, ny, nx) held over interval k, by (6.4)."""
        h = (self.times[k + 1] - self.times[k]) / substeps[k]
        step = fv.step_matrix(fv.transport_operator(self.fv_layout, self.drift(control), self.diffusion), h)
        return fv.advance(np.ravel(density), step, int(substeps[k])).reshape(self.grid.shape)


@dataclass
class PlanResult:
    """Outcome of a DOC solve, modelled on ``scipy.optimize.OptimizeResult``."""

    method: str
    times: np.ndarray          # (K+1,)
    density: np.ndarray        # (K+1, ny, nx), integrates to 1 per frame
    velocity: np.ndarray       # (K, 2, ny, nx) the CONTROL u per interval at cell centres (currents excluded)
    J: float
    terms: dict                # name -> weight * time-integral of that term (sum over terms == J)
    lagrangian: np.ndarray     # (K+1,) L(t_k); L(t_0) evaluated with u of interval 0
    nit: int
    grad_norm: float
    success: bool
    message: str
    runtime_s: float
    x: np.ndarray              # the optimiser's variables at the solution
    extra: dict = field(default_factory=dict)   # method-specific diagnostics (basis size, substeps, ...)


def lagrangian(terms: Sequence[CostTerm], k: int, p: np.ndarray, u: np.ndarray):
    """L(t_k) = Σ weight·value and its derivatives.

    Returns (L, per-term dict name -> weight·value, dL/dp (ny, nx), dL/du (2, ny, nx)); terms
    sharing a name are summed under it.
    """
    total = 0.0
    per_term: dict = {}
    d_p = np.zeros(np.shape(p))
    d_u = np.zeros(np.shape(u))
    for term in terms:
        value, g_p, g_u = term.value_and_grad(k, p, u)
        weighted = term.weight * float(value)
        total += weighted
        per_term[term.name] = per_term.get(term.name, 0.0) + weighted
        d_p += term.weight * g_p
        d_u += term.weight * g_u
    return total, per_term, d_p, d_u


def lagrangian_value(terms, k: int, p: np.ndarray, u: np.ndarray):
    """L(t_k) = Σ weight·value and the per-term dict, without derivatives (evaluation, e.g. the
    monitor's): a term's ``value(k, p, u)`` if it has one (an evaluation-only term), else the value
    of its ``value_and_grad``."""
    total, per_term = 0.0, {}
    for term in terms:
        value = term.value(k, p, u) if hasattr(term, 'value') else term.value_and_grad(k, p, u)[0]
        weighted = term.weight * float(value)
        total += weighted
        per_term[term.name] = per_term.get(term.name, 0.0) + weighted
    return total, per_term


def fv_residual(problem: DOCProblem, density: np.ndarray, velocity: np.ndarray) -> np.ndarray:
    """Σ|FV(℘_k, u_k) − ℘_{k+1}|·A per interval (K,): how far a plan's frames are from what its own
    control produces under the scheme (6.4) (0 up to round-off for a plan that is that propagation)."""
    substeps = problem.fv_substeps()
    out = np.empty(problem.n_intervals)
    for k in range(problem.n_intervals):
        out[k] = np.abs(problem.fv_interval(k, density[k], velocity[k], substeps) - density[k + 1]).sum()
    return out * problem.grid.cell_area


def total_cost(problem: DOCProblem, density: np.ndarray, velocity: np.ndarray):
    """J by the right-end rule (module docstring), its per-term split and L(t_k).

    ``density`` (K+1, ny, nx), ``velocity`` (K, 2, ny, nx) control. Returns
    (J, terms dict name -> weight·∫term dt, L (K+1,)).
    """
    n_frames = problem.times.size
    dts = np.diff(problem.times)
    lag = np.empty(n_frames)
    terms: dict = {}
    for k in range(n_frames):
        lag[k], per_term, _, _ = lagrangian(problem.terms, k, density[k], velocity[max(k - 1, 0)])
        if k > 0:
            for name, value in per_term.items():
                terms[name] = terms.get(name, 0.0) + dts[k - 1] * value
    return float(np.dot(dts, lag[1:])), terms, lag
