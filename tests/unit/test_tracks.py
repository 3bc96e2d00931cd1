"""Monte Carlo track-detection count (tables 8.1/8.2) against a brute-force loop and the DESIGN §8 anchor."""
import numpy as np
import pytest

from doc_planner.coverage import TrackCoverage
from doc_planner.grid import Grid
from doc_planner.tracks import count_track_detections, sample_target_tracks

TARGET = ([0.5, 0.5], [[2.0, 2.0], [3.0, 4.0]], [np.eye(2), np.eye(2)])
HEADINGS = [[0.0, 0.52]]


def _brute_force_counts(origins, headings, positions, times, speed, r, t0, tf, substeps=20000):
    """Distinct sensors within r of each target, by dense time sampling and plain loops."""
    ts = np.linspace(t0, tf, substeps)
    counts = []
    for o, th in zip(origins, headings):
        target = o[None] + speed * (ts - t0)[:, None] * np.array([np.cos(th), np.sin(th)])[None]
        n = 0
        for i in range(positions.shape[1]):
            xs = np.interp(ts, times, positions[:, i, 0])
            ys = np.interp(ts, times, positions[:, i, 1])
            if np.any((xs - target[:, 0]) ** 2 + (ys - target[:, 1]) ** 2 <= r * r):
                n += 1
        counts.append(n)
    return np.array(counts)


def test_moving_sensors_match_brute_force_loop():
    rng = np.random.default_rng(0)
    times = np.array([0.0, 2.0, 5.0, 6.5, 10.0])
    start = rng.uniform(0.0, 6.0, size=(7, 2))
    heading = rng.uniform(0, 2 * np.pi, size=7)
    wander = np.cumsum(rng.normal(scale=0.6, size=(5, 7, 2)), axis=0)
    positions = start[None] + 0.4 * times[:, None, None] * np.stack([np.cos(heading), np.sin(heading)], -1)[None] + wander
    detected, total, counts = count_track_detections(positions, times, 40, TARGET, HEADINGS, 0.3, 0.8, 2, 0.0, 10.0,
                                                     np.random.default_rng(7), return_counts=True)
    origins, headings = sample_target_tracks(40, TARGET, HEADINGS, np.random.default_rng(7))
    brute = _brute_force_counts(origins, headings, positions, times, 0.3, 0.8, 0.0, 10.0)
    np.testing.assert_array_equal(counts, brute)
    assert total == 40 and detected == int((brute >= 2).sum())
    assert 0 < detected < 40                   # a case that discriminates


def test_static_sensors_and_single_sample_are_the_same_case():
    rng = np.random.default_rng(1)
    sensors = rng.uniform(0, 8, size=(30, 2))
    a = count_track_detections(sensors, None, 300, TARGET, HEADINGS, 0.2, 0.55, 2, 0.0, 15.0,
                               np.random.default_rng(3), return_counts=True)
    b = count_track_detections(sensors[None], np.array([0.0]), 300, TARGET, HEADINGS, 0.2, 0.55, 2, 0.0, 15.0,
                               np.random.default_rng(3), return_counts=True)
    np.testing.assert_array_equal(a[2], b[2])
    origins, headings = sample_target_tracks(300, TARGET, HEADINGS, np.random.default_rng(3))
    end = origins + 3.0 * np.column_stack([np.cos(headings), np.sin(headings)])
    # Static case: closest point of each 3 km segment to each sensor, computed directly.
    seg = end - origins
    t = np.clip(np.einsum('tnk,tk->tn', sensors[None] - origins[:, None], seg) / (seg ** 2).sum(1)[:, None], 0, 1)
    dist = np.linalg.norm(sensors[None] - (origins[:, None] + t[..., None] * seg[:, None]), axis=2)
    np.testing.assert_array_equal(a[2], (dist <= 0.55).sum(1))


def test_lost_sensor_samples_are_ignored():
    positions = np.array([[[1.0, 1.0], [np.nan, np.nan]], [[1.0, 1.0], [np.nan, np.nan]]])
    _, _, counts = count_track_detections(positions, np.array([0.0, 15.0]), 50, TARGET, HEADINGS, 0.2, 50.0, 1,
                                          0.0, 15.0, np.random.default_rng(0), return_counts=True)
    assert np.all(counts == 1)                 # only the live sensor, which (r = 50) sees everything


def test_workspace_conditioning_keeps_origins_inside():
    origins, _ = sample_target_tracks(2000, TARGET, HEADINGS, np.random.default_rng(2), workspace=(0, 16, 0, 16))
    assert origins.min() >= 0.0 and origins.max() <= 16.0


def test_uniform_hundred_sensors_detect_about_half_the_tracks():
    """DESIGN §8 anchor: 100 uniform sensors, r = 0.55 km, k = 2, 3 km tracks -> ~49 % (table 8.1: 488)."""
    rng = np.random.default_rng(8)
    fractions = []
    for _ in range(40):                       # the sensor draw dominates the variance: average draws
        sensors = rng.uniform(0.0, 16.0, size=(100, 2))
        detected, total = count_track_detections(sensors, None, 500, TARGET, HEADINGS, 0.2, 0.55, 2, 0.0, 15.0, rng,
                                                 workspace=(0, 16, 0, 16))
        fractions.append(detected / total)
    assert np.mean(fractions) == pytest.approx(0.49, abs=0.06)
    # ... and it is the expectation P_s predicts for that deployment.
    grid = Grid(0.0, 16.0, 0.0, 16.0, 30, 30)
    ps = TrackCoverage(grid, np.arange(16.0), TARGET, HEADINGS, 0.2, 0.55, 100, 2).probability(
        0, np.full(grid.shape, 1 / 256.0))
    assert np.mean(fractions) == pytest.approx(ps, abs=4 * np.std(fractions) / np.sqrt(len(fractions)))
