"""Cell-centred grid over the rectangular workspace W, with the obstacle cell mask.

Array convention everywhere in the project: fields are (ny, nx), row index = y, column = x,
matching the plan message dims (t, y, x).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .obstacles import obstacle_distance

EDGE_TOLERANCE = 1e-9     # of a cell: a centre this close to an obstacle's boundary is on it


@dataclass(frozen=True)
class Grid:
    """Uniform finite-volume grid: ``nx`` × ``ny`` cells over [x_min, x_max] × [y_min, y_max]."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    nx: int
    ny: int
    obstacles: tuple = field(default=(), compare=False)

    @property
    def dx(self) -> float:
        return (self.x_max - self.x_min) / self.nx

    @property
    def dy(self) -> float:
        return (self.y_max - self.y_min) / self.ny

    @property
    def cell_area(self) -> float:
        return self.dx * self.dy

    @property
    def shape(self) -> tuple:
        return (self.ny, self.nx)

    @property
    def x(self) -> np.ndarray:
        """Cell-centre x coordinates (nx,)."""
        return self.x_min + (np.arange(self.nx) + 0.5) * self.dx

    @property
    def y(self) -> np.ndarray:
        """Cell-centre y coordinates (ny,)."""
        return self.y_min + (np.arange(self.ny) + 0.5) * self.dy

    def centres(self) -> np.ndarray:
        """All cell centres as (ny*nx, 2) points, row-major (y outer, x inner)."""
        xx, yy = np.meshgrid(self.x, self.y)
        return np.column_stack([xx.ravel(), yy.ravel()])

    def obstacle_distance(self) -> np.ndarray:
        """Signed distance ρ (5.4) from every cell centre to the obstacle set, (ny, nx)."""
        rho, _ = obstacle_distance(self.centres(), self.obstacles)
        return rho.reshape(self.shape)

    def obstacle_mask(self) -> np.ndarray:
        """True for cells whose centre lies inside an obstacle or on its boundary, (ny, nx).

        "On" within round-off (1e-9 of a cell): a centre on an edge computed 1.8e-15 outside once
        counted as free with U_rep (5.3) at its floor, and any robot kernel passing it cost
        thousands in J (ch7_currents, cell (14.0, 9.43) km)."""
        return self.obstacle_distance() <= EDGE_TOLERANCE * min(self.dx, self.dy)

    def integrate(self, field_values: np.ndarray) -> np.ndarray:
        """∫ f dx over W by the midpoint rule; the last two axes are (ny, nx)."""
        return np.asarray(field_values).sum(axis=(-2, -1)) * self.cell_area

    def cell_index(self, points) -> tuple:
        """(iy, ix) of the cells containing ``points`` (N, 2), clipped into the grid."""
        pts = np.atleast_2d(points)
        ix = np.clip(((pts[:, 0] - self.x_min) / self.dx).astype(int), 0, self.nx - 1)
        iy = np.clip(((pts[:, 1] - self.y_min) / self.dy).astype(int), 0, self.ny - 1)
        return iy, ix
