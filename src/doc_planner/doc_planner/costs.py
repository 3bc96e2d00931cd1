"""Running-cost terms of the navigation Lagrangian (7.2), (7.3), (7.7).

Each term implements :class:`doc_planner.problem.CostTerm`: ``value_and_grad(k, p, u)`` with p a
density (ny, nx) on the grid and u the control (2, ny, nx). Integrals over W are midpoint sums
Σ f · cell_area (what ``Grid.integrate`` does); gradients are w.r.t. the cell values, so they carry
the cell_area factor.

Choices:
* KL floor: D = ∫ ℘ log₂((℘ + ε)/(g + ε)). The same ε is added to both, so D(g‖g) = 0 exactly,
  0·log 0 = 0 comes for free, and the integrand is smooth for ℘ ≥ 0 (finite gradient at ℘ = 0),
  which the adjoint and the optimiser need. The shift changes D by at most ~ε·|W|·|log ratio|.
  ``KLTerm`` defaults ε to 1e-20·max(g): small enough that log g keeps its slope (the pull toward
  the goal) more than 9σ from a Gaussian goal, where a larger floor would leave the cost flat.
* Energy weighted by ℘: ∫ ℘ uᵀRu is the agents' kinetic energy (u only costs where agents are);
  the seed's (7.3) integrand w_e uᵀRu without ℘ would charge control in empty space and make J
  depend on the workspace size (README, the choices table).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .obstacles import repulsive_potential

_LN2 = math.log(2.0)


def kl_divergence(p: np.ndarray, g: np.ndarray, cell_area: float, floor: float) -> np.ndarray:
    """D(℘‖g) (7.2) in bits: Σ cells ℘ log₂((℘ + ε)/(g + ε)) · cell_area, ε = ``floor`` > 0.

    ``p``, ``g``: densities (..., ny, nx) (1/length²); leading axes are kept (one D per frame).
    """
    if not floor > 0:
        raise ValueError(f'floor must be positive, got {floor}')
    p = np.asarray(p, float)
    g = np.asarray(g, float)
    return (p * np.log2((p + floor) / (g + floor))).sum(axis=(-2, -1)) * cell_area


def kinetic_energy(p: np.ndarray, u: np.ndarray, r_diag, cell_area: float) -> float:
    """Energy term of (7.3) weighted by ℘: ∫ ℘ uᵀRu dx with R = diag(r_diag), u (2, ny, nx)."""
    r = np.asarray(r_diag, float).reshape(2, 1, 1)
    return float((p * (r * u ** 2).sum(axis=0)).sum() * cell_area)


def obstacle_cost(p: np.ndarray, u_rep: np.ndarray, cell_area: float) -> float:
    """Obstacle term of (7.3): ∫ ℘ U_rep dx (U_rep from (5.3) on the grid)."""
    return float((p * u_rep).sum() * cell_area)


@dataclass
class KLTerm:
    """w_d · D(℘‖g) (7.2); ``floor`` ε (1/length²) defaults to 1e-20·max(g)."""

    g: np.ndarray
    cell_area: float
    floor: float | None = None
    weight: float = 1.0
    name: str = 'kl'

    def __post_init__(self):
        self.g = np.asarray(self.g, float)
        if self.floor is None:
            self.floor = 1e-20 * float(self.g.max())

    def value_and_grad(self, k, p, u):
        value = float(kl_divergence(p, self.g, self.cell_area, self.floor))
        shifted = p + self.floor
        # d/dp [p log2((p+ε)/(g+ε))] = log2((p+ε)/(g+ε)) + p/((p+ε) ln 2)
        grad_p = (np.log2(shifted / (self.g + self.floor)) + p / (shifted * _LN2)) * self.cell_area
        return value, grad_p, np.zeros_like(u)


@dataclass
class ObstacleTerm:
    """w_r · ∫ ℘ U_rep (7.3); ``u_rep_field`` (ny, nx) is U_rep at the cell centres."""

    u_rep_field: np.ndarray
    cell_area: float
    weight: float = 1.0
    name: str = 'obstacle'

    @classmethod
    def from_grid(cls, grid, eta: float, rho0: float, weight: float = 1.0) -> 'ObstacleTerm':
        """U_rep = repulsive_potential(ρ, η, ρ₀) on the grid's signed obstacle distance ρ (5.3)–(5.4)."""
        return cls(repulsive_potential(grid.obstacle_distance(), eta, rho0), grid.cell_area, weight)

    def value_and_grad(self, k, p, u):
        return obstacle_cost(p, self.u_rep_field, self.cell_area), self.u_rep_field * self.cell_area, np.zeros_like(u)


@dataclass
class EnergyTerm:
    """w_e · ∫ ℘ uᵀRu (7.3), R = diag(``r_diag``): kinetic energy of the agents (module docstring)."""

    cell_area: float
    r_diag: tuple = (1.0, 1.0)
    weight: float = 1.0
    name: str = 'energy'
    _r: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self._r = np.asarray(self.r_diag, float).reshape(2, 1, 1)
        if np.any(self._r <= 0):
            raise ValueError(f'R must be positive definite, got diag {self.r_diag}')

    def value_and_grad(self, k, p, u):
        value = kinetic_energy(p, u, self.r_diag, self.cell_area)
        grad_p = (self._r * u ** 2).sum(axis=0) * self.cell_area
        grad_u = 2.0 * self._r * u * p * self.cell_area
        return value, grad_p, grad_u


def navigation_terms(grid, goal_density: np.ndarray, w_kl: float, w_obstacle: float, w_energy: float,
                     eta: float = 1.0, rho0: float = 1.0, r_diag=(1.0, 1.0), floor: float | None = None) -> list:
    """The three terms of the navigation cost (7.3) with weights w_d, w_r, w_e (zero weights dropped)."""
    terms = []
    if w_kl:
        terms.append(KLTerm(goal_density, grid.cell_area, floor, w_kl))
    if w_obstacle and grid.obstacles:
        terms.append(ObstacleTerm.from_grid(grid, eta, rho0, w_obstacle))
    if w_energy:
        terms.append(EnergyTerm(grid.cell_area, tuple(r_diag), w_energy))
    return terms
