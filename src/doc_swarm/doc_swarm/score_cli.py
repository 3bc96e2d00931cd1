"""`doc-swarm score SCENARIO --positions FILE.npy [--out FILE.json]` — score given agent positions.
`doc-swarm score SCENARIO --trajectory RUN/trajectory.npz` — recount a recorded run's track detections.

Positions are metres: (N, 2) for a static deployment (held over the whole horizon), or (T, N, 2)
sampled evenly over [0, horizon]; velocities of a (T, N, 2) series come from finite differences.
Scored with the monitor's own scorer, so numbers match `doc-swarm run` reports.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from doc_msgs_py.scenario_files import load_named_scenario


def score_positions(scenario, positions: np.ndarray, seed: int | None = None) -> dict:
    from .scoring import SwarmScorer
    pos = np.asarray(positions, float)
    if pos.ndim == 2:
        times = np.linspace(0.0, scenario.time.horizon, scenario.time.frames)
        series = np.broadcast_to(pos, (times.size,) + pos.shape)
        velocity = np.zeros_like(series)
    elif pos.ndim == 3:
        times = np.linspace(0.0, scenario.time.horizon, pos.shape[0])
        series = pos
        velocity = np.gradient(pos, times, axis=0) if pos.shape[0] > 1 else np.zeros_like(pos)
    else:
        raise ValueError(f'positions must be (N, 2) or (T, N, 2), got shape {pos.shape}')
    if series.shape[-1] != 2 or not np.isfinite(series).all():
        raise ValueError('positions must be finite (…, N, 2) arrays in metres')
    scorer = SwarmScorer(scenario)
    per_tick = []
    for t, xy, v in zip(times, series, velocity):
        per_tick.append(scorer.tick(t, xy, v))
    detected, total = scorer.track_detections(np.random.default_rng(scenario.seed if seed is None else seed))
    J, terms = scorer.running_cost()
    coverage = [r['coverage'] for r in per_tick if 'coverage' in r]
    return {'scenario': scenario.name, 'agents': int(series.shape[1]),
            'kl_goal': per_tick[-1].get('kl_goal'), 'coverage': float(np.mean(coverage)) if coverage else None,
            'track_detections': int(detected), 'track_targets': int(total), 'cost_J': J, 'cost_terms': terms,
            'obstacle_violations': int(scorer.violations)}


def recount_detections(scenario, trajectory_path, seed: int | None = None) -> dict:
    """Track detections of a run's ``trajectory.npz`` (``t`` s, ``positions`` (T, N, 2) m, NaN where a
    robot was not heard) with the monitor's Monte Carlo and seed — e.g. to recount an old run."""
    from .scoring import SwarmScorer
    with np.load(trajectory_path) as data:
        if 't' not in data.files or 'positions' not in data.files:
            raise ValueError(f'{trajectory_path}: not a trajectory file (needs arrays t and positions)')
        times, positions = np.asarray(data['t'], float), np.asarray(data['positions'], float)
    if positions.ndim != 3 or positions.shape[0] != times.size:
        raise ValueError(f'{trajectory_path}: positions {positions.shape} do not match t {times.shape}')
    scorer = SwarmScorer(scenario)
    scorer.history_t, scorer.history_xy = list(times), list(positions)
    detected, total = scorer.track_detections(np.random.default_rng(scenario.seed if seed is None else seed))
    return {'scenario': scenario.name, 'agents': int(positions.shape[1]), 'track_detections': int(detected),
            'track_targets': int(total), 'samples_missing': int(np.isnan(positions[..., 0]).sum())}


def cmd_score(args) -> int:
    scenario = load_named_scenario(args.scenario)
    if (args.positions is None) == (args.trajectory is None):
        print('doc-swarm score: give exactly one of --positions and --trajectory', file=sys.stderr)
        return 2
    try:
        if args.trajectory:
            result = recount_detections(scenario, args.trajectory, args.seed)
        else:
            result = score_positions(scenario, np.load(args.positions), args.seed)
    except (OSError, ValueError) as exc:
        print(f'doc-swarm score: {exc}', file=sys.stderr)
        return 1
    text = json.dumps(result, indent=2, sort_keys=True, default=float)
    if args.out:
        Path(args.out).write_text(text + '\n')
    print(text)
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser('score', help='score given agent positions (N,2) or (T,N,2), metres')
    p.add_argument('scenario')
    p.add_argument('--positions', help='.npy file, metres')
    p.add_argument('--trajectory', help="a run's trajectory.npz: recount its track detections")
    p.add_argument('--out', help='write the scores to this JSON file')
    p.add_argument('--seed', type=int, help='track Monte Carlo seed (default: the scenario seed)')
    p.set_defaults(func=cmd_score)
