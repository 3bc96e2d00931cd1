"""The planner's optimal density ℘*(x, t_k) as a continuous field for agents and the monitor.

Interpolation: bilinear in space between cell centres, linear in time between plan frames. Outside
[t_0, t_K] the time is clamped (before the plan starts, the first frame; after the horizon, the goal
frame holds). Outside the rectangle of cell centres the position is clamped per axis, so the value is
held constant and the gradient component along a clamped axis is zero. The gradient is the exact
gradient of this piecewise-bilinear interpolant (discontinuous across cell edges, like any bilinear
field).

The optional ``velocity`` is the planner's control u*(x, t) (currents excluded) per plan interval
[t_k, t_{k+1}): piecewise constant in time, as the planner integrates it, and bilinear in space like
the density (:meth:`PlanField.control`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import distance_transform_edt, gaussian_filter


def _bracket(axis: np.ndarray, values: np.ndarray, step: float | None = None):
    """Lower index i, fraction f in [0, 1], inside-mask and cell width for ``values`` on ``axis``.

    ``step``: the spacing of a uniform axis (index by arithmetic), None for a general sorted axis.
    """
    if step is not None:
        pos = (values - axis[0]) / step
        i = np.minimum(np.maximum(np.floor(pos), 0), axis.size - 2).astype(np.intp)
        f = pos - i
        width = step
    else:
        i = np.clip(np.searchsorted(axis, values, side='right') - 1, 0, axis.size - 2)
        width = axis[i + 1] - axis[i]
        f = (values - axis[i]) / width
    inside = (f >= 0.0) & (f <= 1.0)
    return i, np.minimum(np.maximum(f, 0.0), 1.0), inside, width


def _uniform_step(axis: np.ndarray):
    steps = np.diff(axis)
    return float(steps.mean()) if np.allclose(steps, steps.mean(), rtol=1e-9, atol=0) else None


@dataclass(frozen=True)
class PlanField:
    """℘* frames ``density`` (K+1, ny, nx) at ``times`` (K+1,) on cell centres ``x`` (nx,), ``y`` (ny,).

    Units are the caller's (density in 1/L², velocity in L/T). ``version`` identifies the plan
    (replanning: agents switch to a newer version as a whole). ``velocity`` (K, 2, ny, nx) or None.
    """
    times: np.ndarray
    x: np.ndarray
    y: np.ndarray
    density: np.ndarray
    version: int = 0
    velocity: np.ndarray | None = None
    max_density: float = field(init=False)
    _steps: tuple = field(init=False, repr=False, compare=False)
    _derived: dict = field(init=False, repr=False, compare=False)   # memo of smoothed/support fields

    def __post_init__(self):
        set_ = object.__setattr__
        for name in ('times', 'x', 'y', 'density'):
            set_(self, name, np.asarray(getattr(self, name), dtype=float))
        k, ny, nx = self.density.shape
        if self.times.shape != (k,) or self.x.shape != (nx,) or self.y.shape != (ny,):
            raise ValueError(f'plan shapes disagree: times {self.times.shape}, x {self.x.shape}, '
                             f'y {self.y.shape}, density {self.density.shape}')
        if nx < 2 or ny < 2:
            raise ValueError('a plan needs at least 2 cells along x and y')
        for name in ('times', 'x', 'y'):
            if np.any(np.diff(getattr(self, name)) <= 0):
                raise ValueError(f'plan {name} must be strictly increasing')
        if not np.isfinite(self.density).all():
            raise ValueError('plan density must be finite')
        if self.velocity is not None:
            set_(self, 'velocity', np.asarray(self.velocity, dtype=float))
            if k < 2 or self.velocity.shape != (k - 1, 2, ny, nx) or not np.isfinite(self.velocity).all():
                raise ValueError(f'plan velocity must be finite with shape {(k - 1, 2, ny, nx)} '
                                 f'(one field per interval), got {self.velocity.shape}')
        set_(self, 'max_density', float(self.density.max()))
        set_(self, '_steps', (_uniform_step(self.x), _uniform_step(self.y)))
        set_(self, '_derived', {})

    def smoothed(self, bandwidth: float) -> 'PlanField':
        """℘* ∗ K_H per frame (H = bandwidth²·I, zero outside the grid), same times and version.

        Used by the ``functional`` attraction of :mod:`doc_agents.core`. Needs a uniform grid; the
        Gaussian filter works in cells (σ = bandwidth/dx, bandwidth/dy) and truncates at 4σ.
        """
        if None in self._steps:
            raise ValueError('smoothing needs a uniformly spaced plan grid')
        key = ('smoothed', float(bandwidth))      # agents of one host share the plan: filter once
        if key not in self._derived:
            sigma = (0.0, bandwidth / self._steps[1], bandwidth / self._steps[0])
            self._derived[key] = PlanField(self.times, self.x, self.y,
                                           gaussian_filter(self.density, sigma, mode='constant'),
                                           version=self.version)
        return self._derived[key]

    def support_distance(self, fraction: float = 0.01) -> 'PlanField':
        """Per frame, the distance from each cell centre to the plan's support (cells holding at least
        ``fraction`` of the frame's peak), as a PlanField (0 inside the support, same times/version).

        Far from the support ℘* and its gradient underflow to 0 and carry no direction; the gradient
        of this field is the unit direction away from the nearest support cell
        (scipy.ndimage.distance_transform_edt with the grid spacing).
        """
        if None in self._steps:
            raise ValueError('the support distance needs a uniformly spaced plan grid')
        key = ('support', float(fraction))
        if key in self._derived:
            return self._derived[key]
        peak = self.density.max(axis=(1, 2), keepdims=True)
        outside = self.density < fraction * peak
        dist = np.stack([distance_transform_edt(frame, sampling=(self._steps[1], self._steps[0]))
                         for frame in outside])
        self._derived[key] = PlanField(self.times, self.x, self.y, dist, version=self.version)
        return self._derived[key]

    def _time_weights(self, t):
        """Frame index k and weight a of frame k + 1 for time(s) ``t`` (clamped to the plan)."""
        tc = np.clip(np.asarray(t, dtype=float), self.times[0], self.times[-1])
        if self.times.size == 1:
            return np.zeros(np.shape(tc), int), np.zeros(np.shape(tc))
        k, a, _, _ = _bracket(self.times, tc)
        return k, a

    def value_and_gradient(self, points, t):
        """℘*(points, t) (N,) and ∇℘* (N, 2); ``points`` (N, 2), ``t`` scalar or (N,)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        ix, fx, in_x, wx = _bracket(self.x, pts[:, 0], self._steps[0])
        iy, fy, in_y, wy = _bracket(self.y, pts[:, 1], self._steps[1])
        if np.ndim(t) == 0:
            d = self.frame(t)                                    # one frame, then bilinear in it
            v00, v10, v01, v11 = d[iy, ix], d[iy, ix + 1], d[iy + 1, ix], d[iy + 1, ix + 1]
        else:
            k, a = self._time_weights(t)
            k1 = np.minimum(k + 1, self.times.size - 1)
            d = self.density
            v00, v10, v01, v11 = ((1.0 - a) * d[k, r, c] + a * d[k1, r, c]
                                  for r, c in ((iy, ix), (iy, ix + 1), (iy + 1, ix), (iy + 1, ix + 1)))
        value = (1 - fy) * ((1 - fx) * v00 + fx * v10) + fy * ((1 - fx) * v01 + fx * v11)
        dx = ((1 - fy) * (v10 - v00) + fy * (v11 - v01)) / wx
        dy = ((1 - fx) * (v01 - v00) + fx * (v11 - v10)) / wy
        grad = np.column_stack([np.where(in_x, dx, 0.0), np.where(in_y, dy, 0.0)])
        return value, grad

    def control(self, points, t: float):
        """u*(points, t) (N, 2): the planner's control on the interval [t_k, t_{k+1}) holding scalar
        ``t``, bilinear in space with positions clamped to the rectangle of cell centres. Zero outside
        [t_0, t_K): the plan holds its first frame before and its goal frame after. Needs ``velocity``."""
        if self.velocity is None:
            raise ValueError('this plan carries no velocity field')
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        if not self.times[0] <= float(t) < self.times[-1]:
            return np.zeros_like(pts)
        k = min(int(np.searchsorted(self.times, float(t), side='right')) - 1, self.velocity.shape[0] - 1)
        ix, fx, _, _ = _bracket(self.x, pts[:, 0], self._steps[0])
        iy, fy, _, _ = _bracket(self.y, pts[:, 1], self._steps[1])
        u = self.velocity[k]                                     # (2, ny, nx)
        return ((1 - fy) * ((1 - fx) * u[:, iy, ix] + fx * u[:, iy, ix + 1])
                + fy * ((1 - fx) * u[:, iy + 1, ix] + fx * u[:, iy + 1, ix + 1])).T

    def value(self, points, t):
        """℘*(points, t) (N,)."""
        return self.value_and_gradient(points, t)[0]

    def frame(self, t) -> np.ndarray:
        """The (ny, nx) field at scalar time ``t`` (linear in time, clamped)."""
        tc = min(max(float(t), self.times[0]), self.times[-1])
        k = min(max(int(np.searchsorted(self.times, tc, side='right')) - 1, 0), max(self.times.size - 2, 0))
        if self.times.size == 1:
            return self.density[0]
        a = (tc - self.times[k]) / (self.times[k + 1] - self.times[k])
        return (1.0 - a) * self.density[k] + a * self.density[k + 1]
