"""Monte Carlo count of detected target tracks (tables 8.1/8.2), for the monitor on the ACTUAL agents.

A target track starts at x_T0 ~ f_xT0 (optionally conditioned on the workspace, as P_s in
:mod:`doc_planner.coverage` is), heads θ ~ uniform over the heading intervals and moves straight at
v_T over [t0, tf]. Sensor i detects it when, at some instant t ∈ [t0, tf], ‖x_i(t) − x_T(t)‖ ≤ r;
the track is detected when ≥ k DISTINCT sensors did (8.2), (8.12).

Between consecutive breakpoints (t0, tf and the sensor sample times inside) sensors are taken to
move linearly (linear interpolation of their samples; held constant before the first and after the
last sample) and targets move linearly, so the relative position is linear in time and the closest
approach on each piece is an exact point-to-segment distance — no encounter between samples is
missed. Candidate (target, sensor) pairs per piece come from a cKDTree query with radius
r + the largest displacement on that piece. A NaN sensor sample (agent lost/unknown) removes that
sensor from the pieces it bounds.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from doc_planner.coverage import Sensing, TargetTracks, heading_intervals_array
from doc_planner.gmm import as_gmm, sample_gmm


def sample_target_tracks(n: int, tracks: TargetTracks, rng: np.random.Generator, workspace=None):
    """Track origins (n, 2) from f_xT0 = ``tracks.origin`` (rejection-sampled inside ``workspace`` =
    (x_min, x_max, y_min, y_max) when given) and headings (n,) uniform over the union of the intervals."""
    g = as_gmm(tracks.origin)
    iv = heading_intervals_array(tracks.heading_intervals)
    chunks, have = [], 0
    for _ in range(10000):
        pts = sample_gmm(g, max(2 * (n - have), 64), rng)
        if workspace is not None:
            x_min, x_max, y_min, y_max = workspace
            pts = pts[(pts[:, 0] >= x_min) & (pts[:, 0] <= x_max) & (pts[:, 1] >= y_min) & (pts[:, 1] <= y_max)]
        chunks.append(pts)
        have += len(pts)
        if have >= n:
            break
    else:
        raise ValueError('the target start density has (almost) no mass inside the workspace')
    origins = np.concatenate(chunks)[:n]
    lengths = iv[:, 1] - iv[:, 0]
    which = rng.choice(iv.shape[0], size=n, p=lengths / lengths.sum())
    headings = iv[which, 0] + rng.random(n) * lengths[which]
    return origins, headings


def _positions_at(sensor_positions: np.ndarray, sensor_times: np.ndarray, times: np.ndarray) -> np.ndarray:
    """Sensor positions (len(times), N, 2) by linear interpolation in time (held outside the samples)."""
    if sensor_positions.shape[0] == 1:
        return np.repeat(sensor_positions, times.size, axis=0)
    idx = np.clip(np.searchsorted(sensor_times, times, side='right') - 1, 0, sensor_times.size - 2)
    span = sensor_times[idx + 1] - sensor_times[idx]
    frac = np.clip((times - sensor_times[idx]) / span, 0.0, 1.0)[:, None, None]
    return (1.0 - frac) * sensor_positions[idx] + frac * sensor_positions[idx + 1]


def count_track_detections(sensor_positions, sensor_times, tracks: TargetTracks, sensing: Sensing, n_targets: int,
                           rng: np.random.Generator, workspace=None, return_counts: bool = False):
    """(detected, total) target tracks out of ``n_targets`` sampled ones (module docstring).

    ``sensor_positions`` (T, N, 2) sampled at ``sensor_times`` (T,) increasing, or (N, 2) static
    (then ``sensor_times`` is ignored). ``tracks`` the target model with its span [t0, tf] set
    (:class:`doc_planner.coverage.TargetTracks`), ``sensing`` r and k (its N is not used: the sensors
    are the positions' columns). ``workspace`` (x_min, x_max, y_min, y_max) conditions the origins on
    the ROI. With ``return_counts`` also returns the number of distinct detecting sensors per track
    (n_targets,).
    """
    if tracks.t0 is None or tracks.tf is None:
        raise ValueError('count_track_detections needs the tracks\' span: TargetTracks(..., t0=, tf=)')
    t0, tf, target_speed = float(tracks.t0), float(tracks.tf), float(tracks.speed)
    sensor_range, k = float(sensing.sensor_range), int(sensing.k)
    pos = np.asarray(sensor_positions, float)
    if pos.ndim == 2:
        pos = pos[None]
        s_times = np.array([t0])
    else:
        s_times = np.asarray(sensor_times, float).ravel()
        if s_times.size != pos.shape[0] or np.any(np.diff(s_times) <= 0):
            raise ValueError('sensor_times must be increasing with one entry per position sample')
    n_sensors = pos.shape[1]
    origins, headings = sample_target_tracks(int(n_targets), tracks, rng, workspace)
    velocity = target_speed * np.column_stack([np.cos(headings), np.sin(headings)])     # (M, 2)
    inner = s_times[(s_times > t0) & (s_times < tf)]
    breaks = np.concatenate([[t0], inner, [tf]])
    sensors = _positions_at(pos, s_times, breaks)                                      # (B, N, 2)
    pairs = []
    for j in range(breaks.size - 1):      # loop over time pieces; every piece is vectorised
        a, b = sensors[j], sensors[j + 1]
        valid = np.flatnonzero(np.isfinite(a).all(1) & np.isfinite(b).all(1))
        if valid.size == 0:
            continue
        ta = origins + velocity * (breaks[j] - t0)
        tb = origins + velocity * (breaks[j + 1] - t0)
        reach = (sensor_range + np.linalg.norm(b[valid] - a[valid], axis=1).max()
                 + target_speed * (breaks[j + 1] - breaks[j]))
        near = cKDTree(ta).sparse_distance_matrix(cKDTree(a[valid]), reach, output_type='ndarray')
        if near.size == 0:
            continue
        ti, si = near['i'], valid[near['j']]
        d0 = a[si] - ta[ti]                                   # relative position at the piece's start
        d1 = b[si] - tb[ti]                                   # ... and at its end
        step = d1 - d0
        s = np.clip(-(d0 * step).sum(1) / np.maximum((step ** 2).sum(1), 1e-300), 0.0, 1.0)
        closest = np.linalg.norm(d0 + s[:, None] * step, axis=1)
        hit = closest <= sensor_range
        pairs.append(ti[hit].astype(np.int64) * n_sensors + si[hit])
    unique = np.unique(np.concatenate(pairs)) if pairs else np.zeros(0, np.int64)
    counts = np.bincount(unique // n_sensors, minlength=int(n_targets))
    detected = int((counts >= k).sum())
    return (detected, int(n_targets), counts) if return_counts else (detected, int(n_targets))
