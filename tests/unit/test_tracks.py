"""Monte Carlo track-detection count (tables 8.1/8.2) against a brute-force loop and against P_s (8.14)."""
import numpy as np
import pytest

from doc_planner.coverage import Sensing, TargetTracks, TrackCoverage
from doc_planner.grid import Grid
from doc_swarm.tracks import count_track_detections, sample_target_tracks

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
    tracks = TargetTracks(TARGET, HEADINGS, 0.3, 0.0, 10.0)
    detected, total, counts = count_track_detections(positions, times, tracks, Sensing(0.8, 2), 40,
                                                     np.random.default_rng(7), return_counts=True)
    origins, headings = sample_target_tracks(40, tracks, np.random.default_rng(7))
    brute = _brute_force_counts(origins, headings, positions, times, 0.3, 0.8, 0.0, 10.0)
    np.testing.assert_array_equal(counts, brute)
    assert total == 40 and detected == int((brute >= 2).sum())
    assert 0 < detected < 40                   # a case that discriminates


def test_static_sensors_and_single_sample_are_the_same_case():
    rng = np.random.default_rng(1)
    sensors = rng.uniform(0, 8, size=(30, 2))
    tracks, sensing = TargetTracks(TARGET, HEADINGS, 0.2, 0.0, 15.0), Sensing(0.55, 2)
    a = count_track_detections(sensors, None, tracks, sensing, 300, np.random.default_rng(3), return_counts=True)
    b = count_track_detections(sensors[None], np.array([0.0]), tracks, sensing, 300, np.random.default_rng(3),
                               return_counts=True)
    np.testing.assert_array_equal(a[2], b[2])
    origins, headings = sample_target_tracks(300, tracks, np.random.default_rng(3))
    end = origins + 3.0 * np.column_stack([np.cos(headings), np.sin(headings)])
    # Static case: closest point of each 3 km segment to each sensor, computed directly.
    seg = end - origins
    t = np.clip(np.einsum('tnk,tk->tn', sensors[None] - origins[:, None], seg) / (seg ** 2).sum(1)[:, None], 0, 1)
    dist = np.linalg.norm(sensors[None] - (origins[:, None] + t[..., None] * seg[:, None]), axis=2)
    np.testing.assert_array_equal(a[2], (dist <= 0.55).sum(1))


def test_lost_sensor_samples_are_ignored():
    positions = np.array([[[1.0, 1.0], [np.nan, np.nan]], [[1.0, 1.0], [np.nan, np.nan]]])
    _, _, counts = count_track_detections(positions, np.array([0.0, 15.0]), TargetTracks(TARGET, HEADINGS, 0.2, 0.0, 15.0),
                                          Sensing(50.0, 1), 50, np.random.default_rng(0), return_counts=True)
    assert np.all(counts == 1)                 # only the live sensor, which (r = 50) sees everything


def test_workspace_conditioning_keeps_origins_inside():
    origins, _ = sample_target_tracks(2000, TargetTracks(TARGET, HEADINGS, 0.2), np.random.default_rng(2),
                                      workspace=(0, 16, 0, 16))
    assert origins.min() >= 0.0 and origins.max() <= 16.0


@pytest.mark.parametrize('r', [0.34, 0.55, 0.8])
def test_detected_fraction_of_uniform_sensors_is_the_ps_coverage_predicts(r):
    """Table 8.1's uniform row: 100 uniform sensors, k = 2, 3 km tracks. The mean detected fraction
    over 1000 sensor draws (50 tracks each; one draw's fraction has a standard deviation of ~0.17, the
    swing the README reports for single runs) is the expectation P_s (8.14) of coverage.py, a
    different computation (grid convolution vs exact segment distances), within 4 standard errors
    (~0.022) — at three ranges whose P_s (0.24, 0.50, 0.74) are ~45 standard errors apart, so a count
    that ignored r or k, or a P_s that did, fails."""
    rng = np.random.default_rng(8)
    tracks, sensing = TargetTracks(TARGET, HEADINGS, 0.2, 0.0, 15.0), Sensing(r, 2, 100)
    fractions = []
    for _ in range(1000):                     # the sensor draw dominates the variance: average draws
        sensors = rng.uniform(0.0, 16.0, size=(100, 2))
        detected, total = count_track_detections(sensors, None, tracks, sensing, 50, rng, workspace=(0, 16, 0, 16))
        fractions.append(detected / total)
    grid = Grid(0.0, 16.0, 0.0, 16.0, 30, 30)
    ps = TrackCoverage(grid, np.arange(16.0), tracks, sensing).probability(
        0, np.full(grid.shape, 1 / 256.0))
    se = np.std(fractions, ddof=1) / np.sqrt(len(fractions))
    assert se < 0.007
    assert np.mean(fractions) == pytest.approx(ps, abs=4 * se), (np.mean(fractions), ps, se)
