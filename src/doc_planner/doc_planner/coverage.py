"""Probabilistic track coverage P_s (8.9)–(8.14) of a sensor density ℘ on the grid.

Reading of the seed (documented choices)
----------------------------------------
* A target starts at x_T0 ~ f_xT0 (a GMM, conditioned on x_T0 ∈ W: origins outside the ROI are not
  targets "in W"), heads θ ~ f_θ (uniform over a union of disjoint intervals, density 1/total
  length — (8.21)'s printed 1.43 rad⁻¹ does not normalise over its 1.08 rad) and moves straight at
  v_T, so by t_f its track is the segment x_T0 + s e_θ, s ∈ [0, v_T (t_f − t_0)] (8.5); the
  the "3 km tracks" of Table 8.1's analysis (README) is this segment for v_T = 0.2 km/h over 15 h.
* A sensor at x detects a track iff the track meets its disc C(x, r) (8.2). For a track of length ℓ
  from o the headings that do so form the coverage cone (8.9): all headings if ‖x − o‖ ≤ r,
  else γ ± α with γ = atan2(y − y_o, x − x_o) (8.10, with atan2 for the quadrant) and
  α = asin(r/ρ) (8.11) when the tangent point lies on the track (ρ² − r² ≤ ℓ²); beyond it
  (finite track, the extension the 3 km tracks need) α = acos((ρ² + ℓ² − r²)/(2ρℓ)), the headings
  whose END point is inside the disc, and no heading when ρ > ℓ + r.
* Coverage factor (8.13) conditioned on the whole track: q(x_T0, θ) = ∫_W ℘(x) 1[θ ∈ cone] dx,
  the ℘-mass of the track's detection region. Sensors are i.i.d. from ℘, so GIVEN the track the
  number of detecting sensors is Binomial(N, q) and P(≥ k) is (8.12); (8.14) is its Poisson limit
  (``model='poisson'``). The seed integrates θ inside φ_s, which would treat sensors as
  independent given x_T0 alone; they share the target's heading, so θ is integrated outside:
      P_s = ∫∫ f_xT0(x_T0 | W) f_θ(θ) P(Bin(N, q(x_T0, θ)) ≥ k) dθ dx_T0.
  This is what a Monte Carlo of tracks and sensors measures (tests/unit/test_coverage.py).
* Time: ``window='remaining'`` (default) gives P_s(t) = probability that the REST of the track,
  from the target's position at t, x_T(t) = x_T0 + v_T (t − t_0) e_θ (its density is Fig. 8.4,
  :func:`target_density`), to x_T(t_f), is detected by ≥ k sensors drawn from ℘(·, t) — sensors
  can only still catch the part of the track ahead of the target. P_s(t_0) is the full-track
  coverage. ``window='full'`` scores the whole track against ℘(·, t) at every t. For the ch. 8
  example with 100 uniform static sensors (r = 0.55 km) P_s(t_0) = 0.496 (README, "The paper's tables": ≈ 49 %), and
  the time mean of P_s(t_1..t_15) is 0.256 ('remaining', J_s = −3.8) or 0.496 ('full', −7.4);
  table 8.1's uniform J = −5.03 lies between the two. 'remaining' stays the default: with it the
  direct DOC plan of ch8_coverage has J = −13.82 against the seed's −13.80, and it is the reading
  under which a sensor placed on the part of a track already travelled earns nothing.

Discretisation
--------------
℘ is piecewise constant on the grid cells (the FV reading). Each cell is split into s × s
sub-cells (s = ``subcells``, default so that the sub-cell side is ≤ r/4); track origins sit at
the sub-cell centres (midpoint quadrature of f_xT0 | W), headings at Gauss–Legendre nodes per
interval. For one heading the detection region is the same stencil for every origin, so q over
all origins is a cross-correlation of the sub-cell ℘ with the stencil (FFT, scipy.fft); the
stencil value is the fraction of a sub-cell inside the region (5 × 5 supersampling of the cone
test). dP_s/d℘ is the adjoint convolution, summed back to the cells. Origins whose weight is below
1e-12 of the largest are skipped and the FFTs run only on the region within ℓ + r of the rest.
Halving the sub-cell size or quadrupling the heading nodes changes P_s by < 2e-4 on the ch. 8 grid.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy import fft as sfft
from scipy.special import bdtrc, gammaln, pdtrc, xlogy

from .gmm import as_gmm, gmm_density

_STENCIL_SUPERSAMPLE = 5


# ---------------------------------------------------------------- target model

def heading_intervals_array(intervals) -> np.ndarray:
    """(m, 2) array of [low, high] heading intervals (rad), checked to be non-empty and disjoint."""
    iv = np.atleast_2d(np.asarray(intervals, float))
    if iv.shape[1] != 2 or np.any(iv[:, 1] <= iv[:, 0]):
        raise ValueError(f'heading intervals must be [low, high] with low < high, got {intervals!r}')
    order = np.argsort(iv[:, 0])
    if np.any(iv[order][1:, 0] < iv[order][:-1, 1]):
        raise ValueError(f'heading intervals must not overlap, got {intervals!r}')
    return iv


@dataclass(frozen=True)
class TargetTracks:
    """The targets of 8.2 (module docstring): origins x_T0 ~ ``origin`` f_xT0 (GMM-like), headings
    uniform over ``heading_intervals`` (m, 2) rad, straight at ``speed`` v_T over [``t0``, ``tf``]
    (scenario units; None: the frame times' first / last)."""
    origin: object
    heading_intervals: np.ndarray
    speed: float
    t0: float | None = None
    tf: float | None = None

    @classmethod
    def from_spec(cls, spec, L: float, T: float, t0: float | None = None, tf: float | None = None) -> 'TargetTracks':
        """From a scenario's ``objective.coverage`` (SI, :class:`doc_msgs_py.scenario.CoverageSpec`) in
        units of length L and time T."""
        origin = (spec.target.weights, spec.target.means / L, spec.target.covs / L ** 2)
        return cls(origin, spec.heading_intervals, spec.target_speed * T / L, t0, tf)

    def spanning(self, times) -> 'TargetTracks':
        """The same tracks with t0 / tf filled in from ``times`` where they are None."""
        return replace(self, t0=float(times[0] if self.t0 is None else self.t0),
                       tf=float(times[-1] if self.tf is None else self.tf))


@dataclass(frozen=True)
class Sensing:
    """How tracks are detected (8.2): a sensor within ``sensor_range`` r of the target, ``k`` distinct
    sensors needed; ``n_sensors`` N drawn from ℘ (P_s only; a Monte Carlo counts its sensors)."""
    sensor_range: float
    k: int
    n_sensors: int | None = None

    @classmethod
    def from_spec(cls, spec, n_sensors: int | None, L: float) -> 'Sensing':
        return cls(spec.sensor_range / L, int(spec.k), n_sensors)


@dataclass(frozen=True)
class CoverageOptions:
    """How P_s is evaluated: ``window`` 'remaining' | 'full', ``model`` 'binomial' (8.12) | 'poisson'
    (8.14), quadrature ``subcells`` s and ``nodes_per_interval`` (None: the defaults of
    :class:`TrackCoverage`)."""
    window: str = 'remaining'
    model: str = 'binomial'
    subcells: int | None = None
    nodes_per_interval: object = None

    def __post_init__(self):
        if self.window not in ('remaining', 'full'):
            raise ValueError(f"window must be 'remaining' or 'full', got {self.window!r}")
        if self.model not in ('binomial', 'poisson'):
            raise ValueError(f"model must be 'binomial' or 'poisson', got {self.model!r}")


def heading_density(theta, intervals) -> np.ndarray:
    """f_θ (8.19)/(8.21): 1/(total interval length) on the union of the intervals, 0 elsewhere.

    Angles are compared modulo 2π with the intervals, so an interval such as [5.9, 6.5] wraps.
    """
    iv = heading_intervals_array(intervals)
    th = np.asarray(theta, float)[..., None]
    inside = ((th - iv[:, 0]) % (2.0 * np.pi)) <= (iv[:, 1] - iv[:, 0])
    return inside.any(-1) / float((iv[:, 1] - iv[:, 0]).sum())


def heading_quadrature(intervals, nodes_per_interval) -> tuple:
    """Gauss–Legendre nodes (n,) and weights (n,) for ∫ f_θ(θ) h(θ) dθ; weights sum to 1."""
    iv = heading_intervals_array(intervals)
    counts = np.broadcast_to(np.asarray(nodes_per_interval, int), (iv.shape[0],))
    total = float((iv[:, 1] - iv[:, 0]).sum())
    thetas, weights = [], []
    for (lo, hi), n in zip(iv, counts):     # a handful of intervals, not a hot path
        x, w = np.polynomial.legendre.leggauss(int(n))
        thetas.append(0.5 * (hi - lo) * x + 0.5 * (hi + lo))
        weights.append(0.5 * (hi - lo) * w / total)
    return np.concatenate(thetas), np.concatenate(weights)


def target_density(points, t, target_gmm, heading_intervals, target_speed, t0, workspace=None,
                   nodes_per_interval: int = 48) -> np.ndarray:
    """Density of the target position x_T(t) = x_T0 + v_T (t − t0) e_θ (Fig. 8.4), at ``points`` (N, 2).

    f(x, t) = ∫ f_θ(θ) f_xT0(x − v_T (t − t0) e_θ | W) dθ, θ by Gauss–Legendre. With ``workspace``
    = (x_min, x_max, y_min, y_max) the origins are conditioned on W (as in :class:`TrackCoverage`);
    the conditioning mass is estimated on a 400 × 400 midpoint lattice.
    """
    g = as_gmm(target_gmm)
    pts = np.atleast_2d(np.asarray(points, float))
    theta, w = heading_quadrature(heading_intervals, nodes_per_interval)
    shift = target_speed * (t - t0) * np.column_stack([np.cos(theta), np.sin(theta)])   # (n, 2)
    origins = pts[None, :, :] - shift[:, None, :]                                      # (n, N, 2)
    f0 = gmm_density(origins.reshape(-1, 2), g.weights, g.means, g.covs).reshape(origins.shape[:2])
    if workspace is not None:
        x_min, x_max, y_min, y_max = workspace
        inside = ((origins[..., 0] >= x_min) & (origins[..., 0] <= x_max)
                  & (origins[..., 1] >= y_min) & (origins[..., 1] <= y_max))
        xs = x_min + (np.arange(400) + 0.5) * (x_max - x_min) / 400
        ys = y_min + (np.arange(400) + 0.5) * (y_max - y_min) / 400
        lattice = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
        cell = (x_max - x_min) * (y_max - y_min) / 400 ** 2
        mass_in_w = gmm_density(lattice, g.weights, g.means, g.covs).sum() * cell
        f0 = np.where(inside, f0, 0.0) / mass_in_w
    return w @ f0


# ---------------------------------------------------------------- coverage cone and detections

def cone_axis(offsets) -> np.ndarray:
    """γ (8.10): direction from the track origin to the sensor, atan2(y − y_T, x − x_T); offsets (..., 2)."""
    d = np.asarray(offsets, float)
    return np.arctan2(d[..., 1], d[..., 0])


def cone_half_angle(distance, sensor_range: float, track_length: float) -> np.ndarray:
    """Half-width of the coverage cone of a disc of radius r at ``distance`` ρ from the track origin.

    (8.9)/(8.11) for a track of length ℓ: π if ρ ≤ r (every heading), asin(r/ρ) if the tangent point
    is on the track (ρ² − r² ≤ ℓ²), acos((ρ² + ℓ² − r²)/(2ρℓ)) if only the track's end can reach the
    disc (ρ ≤ ℓ + r), and −1 (no heading) beyond. ``track_length=np.inf`` gives the seed's rays.
    """
    rho = np.asarray(distance, float)
    r, ell = float(sensor_range), float(track_length)
    with np.errstate(divide='ignore', invalid='ignore'):
        tangent = np.arcsin(np.clip(r / rho, -1.0, 1.0))
        if ell > 0 and np.isfinite(ell):
            end_cap = np.arccos(np.clip((rho ** 2 + ell ** 2 - r ** 2) / (2.0 * rho * ell), -1.0, 1.0))
        else:
            end_cap = np.full_like(rho, -1.0)
    alpha = np.where(rho ** 2 - r ** 2 <= ell ** 2, tangent, np.where(rho <= ell + r, end_cap, -1.0))
    return np.where(rho <= r, np.pi, alpha)


def track_meets_disc(offsets, heading, sensor_range: float, track_length: float) -> np.ndarray:
    """True where the track (origin 0, ``heading``, length ℓ) meets the disc C(offset, r) (8.2), (8.9)."""
    rho = np.hypot(offsets[..., 0], offsets[..., 1])
    delta = np.abs((heading - cone_axis(offsets) + np.pi) % (2.0 * np.pi) - np.pi)
    return delta <= cone_half_angle(rho, sensor_range, track_length)


def detection_probability_binomial(q, n_sensors: int, k: int):
    """(8.12): P(Bin(N, q) ≥ k) = 1 − Σ_{m<k} C(N, m) q^m (1 − q)^{N−m}, and its derivative
    N·C(N−1, k−1) q^{k−1} (1 − q)^{N−k} w.r.t. q.

    The finite sum is evaluated in the log domain (exact at q = 0 and q = 1) for
    k ≤ 20, where it is several times faster than the incomplete beta; larger k use
    scipy.special.bdtrc.
    """
    q = np.clip(np.asarray(q, float), 0.0, 1.0)
    n = int(n_sensors)
    # log q and log(1 − q) once for all k + 1 terms; m·log q is taken as 0 at m = 0 (and likewise
    # (n − m)·log(1 − q)), as xlogy / xlog1py define it, so q = 0 and q = 1 stay exact
    with np.errstate(divide='ignore'):
        log_q, log_1mq = np.log(q), np.log1p(-q)

    def log_power(m, log_base):
        return m * log_base if m else 0.0

    log_choose = gammaln(n) - gammaln(k) - gammaln(n - k + 1)
    slope = n * np.exp(log_choose + log_power(k - 1, log_q) + log_power(n - k, log_1mq))
    if k > 20:
        return bdtrc(k - 1, n, q), slope
    miss = np.zeros_like(q)
    for m in range(k):                    # k terms (k ~ 2..3), not a loop over sensors
        miss += np.exp(gammaln(n + 1) - gammaln(m + 1) - gammaln(n - m + 1)
                       + log_power(m, log_q) + log_power(n - m, log_1mq))
    return np.clip(1.0 - miss, 0.0, 1.0), slope


def detection_probability_poisson(q, n_sensors: int, k: int):
    """(8.14) integrand: 1 − e^{−Nq} Σ_{m<k} (Nq)^m/m! and its derivative N·Pois(Nq).pmf(k−1)."""
    lam = n_sensors * np.maximum(np.asarray(q, float), 0.0)
    return pdtrc(k - 1, lam), n_sensors * np.exp(xlogy(k - 1, lam) - lam - gammaln(k))


class TrackCoverage:
    """P_s(t_k) (module docstring) of cell densities ℘ on ``grid`` at the frame times ``times``.

    ``tracks`` the target model (:class:`TargetTracks`, scenario units; its span defaults to
    times[0], times[-1]), ``sensing`` r, k and N (:class:`Sensing`), ``options`` the window, model and
    quadrature (:class:`CoverageOptions`: ``subcells`` s and ``nodes_per_interval``, default ≥ 3 and
    ≥ 2ℓΔθ/r, i.e. node spacing ≤ r/2 at the track's end). Stencil spectra are cached per frame.
    """

    def __init__(self, grid, times, tracks: TargetTracks, sensing: Sensing,
                 options: CoverageOptions = CoverageOptions()):
        if sensing.n_sensors is None or not (1 <= int(sensing.k) <= int(sensing.n_sensors)):
            raise ValueError(f'need 1 <= k <= N, got k={sensing.k}, N={sensing.n_sensors}')
        self.grid = grid
        self.times = np.asarray(times, float)
        tracks = tracks.spanning(self.times)
        self.t0, self.tf = tracks.t0, tracks.tf
        self.r, self.n_sensors, self.k = float(sensing.sensor_range), int(sensing.n_sensors), int(sensing.k)
        self.window, self.model = options.window, options.model
        self.track_length = float(tracks.speed) * (self.tf - self.t0)
        self.speed = float(tracks.speed)
        self.intervals = heading_intervals_array(tracks.heading_intervals)
        nodes_per_interval = options.nodes_per_interval
        if nodes_per_interval is None:
            widths = self.intervals[:, 1] - self.intervals[:, 0]
            nodes_per_interval = np.maximum(3, np.ceil(2.0 * self.track_length * widths / self.r)).astype(int)
        self.theta, self.theta_weights = heading_quadrature(self.intervals, nodes_per_interval)
        cell = max(grid.dx, grid.dy)
        self.s = int(options.subcells) if options.subcells else max(2, math.ceil(cell / (self.r / 4.0)))
        self.hx, self.hy = grid.dx / self.s, grid.dy / self.s
        self.fine_shape = (grid.ny * self.s, grid.nx * self.s)
        xs = grid.x_min + (np.arange(self.fine_shape[1]) + 0.5) * self.hx
        ys = grid.y_min + (np.arange(self.fine_shape[0]) + 0.5) * self.hy
        lattice = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
        g = as_gmm(tracks.origin)
        origin_mass = gmm_density(lattice, g.weights, g.means, g.covs).reshape(self.fine_shape)
        if not origin_mass.sum() > 0:
            raise ValueError('the target start density has no mass inside the workspace')
        self.origin_weights = origin_mass / origin_mass.sum()      # f_xT0 | W on the sub-cell centres
        # Origins carrying < 1e-12 of the largest weight change P_s by < 1e-12·(number of sub-cells):
        # skip them when evaluating the detection probabilities.
        active = self.origin_weights > 1e-12 * self.origin_weights.max()
        # Only sensors within reach = ℓ + r of an active origin matter: the FFTs run on that region
        # (the origins' bounding box grown by the reach), not on the whole lattice.
        reach = self.track_length + self.r
        margin = (math.ceil(reach / self.hy) + 3, math.ceil(reach / self.hx) + 3)
        rows, cols = np.nonzero(active)
        box = [(int(idx.min()), int(idx.max()) + 1) for idx in (rows, cols)]
        region = [(max(0, lo - m), min(n, hi + m)) for (lo, hi), m, n in zip(box, margin, self.fine_shape)]
        self._region = tuple(slice(lo, hi) for lo, hi in region)
        self._box = tuple(slice(lo - r0, hi - r0) for (lo, hi), (r0, _) in zip(box, region))
        box_full = tuple(slice(lo, hi) for lo, hi in box)
        self._active = active[box_full]                                  # within the box
        self._active_weights = self.origin_weights[box_full][self._active]
        size = [hi - lo for lo, hi in region]
        self._pad = tuple(sfft.next_fast_len(n + 2 * m + 6, real=True) for n, m in zip(size, margin))
        self._spectra: dict = {}

    # -- stencils ------------------------------------------------------------------------------
    def segment_start(self, k: int) -> float:
        """Distance s0 along the track at which the scored part starts for frame k."""
        if self.window == 'full':
            return 0.0
        return float(np.clip(self.speed * (self.times[k] - self.t0), 0.0, self.track_length))

    def stencil(self, theta: float, s0: float) -> tuple:
        """Fraction of each sub-cell inside the detection region of the part s ∈ [s0, ℓ] of a track
        with heading θ from offset 0: (array (my, mx), jy_min, jx_min) with offsets in sub-cells."""
        e = np.array([math.cos(theta), math.sin(theta)])
        ends = np.array([s0 * e, self.track_length * e])
        lo = np.minimum(ends.min(0) - self.r, 0.0)                 # offset 0 always inside the box
        hi = np.maximum(ends.max(0) + self.r, 0.0)
        jx = np.arange(math.floor(lo[0] / self.hx) - 1, math.ceil(hi[0] / self.hx) + 2)
        jy = np.arange(math.floor(lo[1] / self.hy) - 1, math.ceil(hi[1] / self.hy) + 2)
        sub = (np.arange(_STENCIL_SUPERSAMPLE) + 0.5) / _STENCIL_SUPERSAMPLE - 0.5
        px = (jx[:, None] + sub[None, :]).ravel() * self.hx
        py = (jy[:, None] + sub[None, :]).ravel() * self.hy
        offsets = np.stack(np.meshgrid(px, py), -1) - s0 * e        # relative to the scored part's start
        hit = track_meets_disc(offsets, theta, self.r, self.track_length - s0)
        m = _STENCIL_SUPERSAMPLE
        frac = hit.reshape(jy.size, m, jx.size, m).mean(axis=(1, 3))
        return frac, int(jy[0]), int(jx[0])

    def _stencil_spectra(self, k: int) -> np.ndarray:
        s0 = self.segment_start(k)
        if s0 not in self._spectra:
            spectra = []
            for theta in self.theta:                               # a few headings, once per frame
                frac, jy0, jx0 = self.stencil(theta, s0)
                circ = np.zeros(self._pad)
                iy = (jy0 + np.arange(frac.shape[0])) % self._pad[0]
                ix = (jx0 + np.arange(frac.shape[1])) % self._pad[1]
                circ[np.ix_(iy, ix)] = frac * (self.hx * self.hy)
                spectra.append(sfft.rfft2(circ))
            self._spectra[s0] = np.stack(spectra)
        return self._spectra[s0]

    # -- P_s ---------------------------------------------------------------------------------
    def coverage_factors(self, k: int, p: np.ndarray) -> np.ndarray:
        """q(x_T0, θ) for the heading nodes and the origin sub-cells of the bounding box of the origins
        that carry weight: (n_θ, box_y, box_x)."""
        fine = np.repeat(np.repeat(np.asarray(p, float), self.s, axis=0), self.s, axis=1)[self._region]
        spectrum = sfft.rfft2(fine, s=self._pad)
        corr = sfft.irfft2(spectrum[None] * np.conj(self._stencil_spectra(k)), s=self._pad)
        return corr[(slice(None),) + self._box]

    def _detection(self, q):
        if self.model == 'binomial':
            return detection_probability_binomial(q, self.n_sensors, self.k)
        return detection_probability_poisson(q, self.n_sensors, self.k)

    def probability(self, k: int, p: np.ndarray) -> float:
        """P_s(t_k) for the cell density ``p`` (ny, nx)."""
        prob, _ = self._detection(self.coverage_factors(k, p)[:, self._active])
        return float(self.theta_weights @ prob @ self._active_weights)

    def probability_and_grad(self, k: int, p: np.ndarray) -> tuple:
        """(P_s(t_k), dP_s/dp (ny, nx) w.r.t. the cell values)."""
        prob, slope = self._detection(self.coverage_factors(k, p)[:, self._active])
        value = float(self.theta_weights @ prob @ self._active_weights)
        region_shape = tuple(sl.stop - sl.start for sl in self._region)
        cot = np.zeros((self.theta.size,) + region_shape)
        box_view = cot[(slice(None),) + self._box]
        box_view[:, self._active] = self.theta_weights[:, None] * slope * self._active_weights[None]
        spectrum = (sfft.rfft2(cot, s=self._pad) * self._stencil_spectra(k)).sum(0)
        fine_grad = np.zeros(self.fine_shape)
        fine_grad[self._region] = sfft.irfft2(spectrum, s=self._pad)[:region_shape[0], :region_shape[1]]
        grad = fine_grad.reshape(self.grid.ny, self.s, self.grid.nx, self.s).sum(axis=(1, 3))
        return value, grad

    def probability_series(self, densities) -> np.ndarray:
        """P_s(t_k) for every frame of ``densities`` (K+1, ny, nx) (or one static (ny, nx) field)."""
        d = np.asarray(densities, float)
        frames = [d] * self.times.size if d.ndim == 2 else list(d)
        return np.array([self.probability(k, frame) for k, frame in enumerate(frames)])


class CoverageTerm:
    """CostTerm for the sensing part of (8.15): value −P_s(t_k), so weight w_s > 0 rewards coverage.

    The seed's (8.15) prints +w_s P_s; tables 8.1/8.2 have negative J, so the term enters as
    −w_s P_s (README, the choices table). ``tracks``, ``sensing``, ``options``: as :class:`TrackCoverage`.
    """

    name = 'coverage'

    def __init__(self, grid, times, tracks: TargetTracks, sensing: Sensing, weight: float = 1.0,
                 options: CoverageOptions = CoverageOptions()):
        self.weight = float(weight)
        self.coverage = TrackCoverage(grid, times, tracks, sensing, options)

    def value_and_grad(self, k, p, u):
        value, grad = self.coverage.probability_and_grad(k, p)
        return -value, -grad, np.zeros_like(u)
