"""A navigation scenario for N robots at a fixed density of neighbours (the workspace grows with N).

The ch7 navigation set-up without obstacles or currents (km, h; single integrator at 1.5 km/h,
radio 2 km, bandwidth 0.6 km, 3-min ticks of 60 control steps): W = 20s × 16s km with
s = √(N / 100), start and goal Gaussians of σ = 2.5s km at a quarter and three quarters of the
width, grid cells of about 1 km. Robots per km² — and so radio neighbours per robot — do not
depend on N; what a robot's work may still grow with is what it knows about the others.
"""
from __future__ import annotations

import math

BASE_N = 100


def scaled_scenario(n: int, horizon_h: float = 1.5, seed: int = 1, plan_iterations: int = 30) -> dict:
    """The scenario as a dict (``doc_msgs_py.scenario.parse_scenario`` / a YAML file)."""
    s = math.sqrt(n / BASE_N)
    width, height = 20.0 * s, 16.0 * s
    var = (2.5 * s) ** 2
    return {
        'name': f'scaled_{n}',
        'units': {'length': 'km', 'time': 'h'},
        'workspace': {'x': [0.0, width], 'y': [0.0, height]},
        'grid': {'nx': max(8, round(width)), 'ny': max(8, round(height))},
        'time': {'horizon': horizon_h, 'plan_dt': horizon_h / max(1, round(horizon_h / 0.5)),   # frames ≈ 0.5 h
                 'control_dt': 1.0 / 1200.0, 'tick': 0.05},
        'obstacles': [],
        'agents': {'count': n, 'model': 'single_integrator', 'speed': 1.5, 'max_turn_rate': 0.52,
                   'noise_sigma': 0.1, 'comm_radius': 2.0, 'kde_bandwidth': 0.6, 'lookahead': 0.05},
        'initial': {'gmm': [{'weight': 1.0, 'mean': [0.25 * width, 0.5 * height], 'cov': [[var, 0.0], [0.0, var]]}]},
        'goal': {'gmm': [{'weight': 1.0, 'mean': [0.75 * width, 0.5 * height], 'cov': [[var, 0.0], [0.0, var]]}]},
        'objective': {'type': 'navigation', 'weights': {'kl': 20.0, 'obstacle': 0.1, 'energy': 1.0},
                      'obstacle': {'eta': 1.0, 'rho0': 1.0}},
        'control': {'rho0': 1.0},
        'planner': {'method': 'indirect', 'components': 4, 'basis': 6, 'max_iter': plan_iterations},
        'sim': {'mode': 'lockstep', 'stale_timeout': 120.0},
        'seed': seed,
    }
