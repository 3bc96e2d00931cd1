"""plan.npz / plan.json (README, `doc-swarm plan`) and their conversion to the on-wire DensityPlan (SI)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from doc_msgs_py.codecs import DensityPlan, PlanVelocity

PLAN_ARRAYS = ('t', 'x', 'y', 'density', 'velocity', 'obstacle_mask')
FEASIBILITY_L1 = 0.02        # per-interval L1 (unit mass) a plan's frames may differ from FV(previous frame, control)
SPEED_RTOL = 1e-9            # |u| ≤ (1 + SPEED_RTOL)·v_max: only rounding above the bound


def plan_diagnostics(problem, result, max_iter: int) -> dict:
    """The plan.json fields saying whether the published plan is one: feasibility and how the solve ended.

    ``fv_residual``: Σ|FV(℘_k, u_k) − ℘_{k+1}|·A per interval of the published frames under their own
    control (problem.fv_residual, the scheme (6.4)); ``feasible``: every interval ≤ FEASIBILITY_L1 and
    |u| ≤ v_max. ``fv_mismatch``: per interval, the L1 between the optimiser's own frame and the
    published one (direct: its GMM frame vs the FV-propagated frame published; indirect: 0, its
    frames are the propagation). ``stopped_at_iteration_limit``: iterations ≥ max_iter. ``warnings``: one line each.
    """
    from .problem import fv_residual
    residual = fv_residual(problem, result.density, result.velocity)
    speed = float(np.sqrt((np.asarray(result.velocity) ** 2).sum(axis=1)).max())
    mismatch = np.asarray(result.extra.get('fv_mismatch', np.zeros(problem.n_intervals)), float)
    out = {
        'fv_mismatch': mismatch.tolist(), 'fv_mismatch_max': float(mismatch.max()),
        'fv_residual': residual.tolist(), 'fv_residual_max': float(residual.max()),
        'max_speed': speed, 'speed_bound': float(problem.max_speed),
        'feasible': bool(residual.max() <= FEASIBILITY_L1 and speed <= (1 + SPEED_RTOL) * problem.max_speed),
        'stopped_at_iteration_limit': bool(result.nit >= max_iter),
    }
    for key in ('J_gmm', 'terms_gmm', 'fv_mismatch_gmm', 'optimizer_feasible'):
        if key in result.extra:
            out[key] = result.extra[key]
    if 'fv_mismatch_gmm' in out:
        out['fv_mismatch_gmm_max'] = float(max(out['fv_mismatch_gmm']))
    warnings = []
    if not out['feasible']:
        warnings.append(f'infeasible: frames differ from the FV propagation of the control by up to '
                        f'{residual.max():.3g} (L1, tolerance {FEASIBILITY_L1}), max |u| {speed:.4g} '
                        f'(bound {problem.max_speed:.4g})')
    if out['stopped_at_iteration_limit']:
        warnings.append(f'stopped at the iteration limit ({max_iter})')
    if out.get('optimizer_feasible') is False:
        warnings.append('no optimiser iterate met the speed constraints; the published control is saturated')
    out['warnings'] = warnings
    return out


def save_plan(out_dir, arrays: dict, summary: dict) -> tuple:
    """Write ``plan.npz`` (arrays in SI, keys PLAN_ARRAYS) and ``plan.json`` (summary); return paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    missing = [k for k in PLAN_ARRAYS if k not in arrays]
    if missing:
        raise ValueError(f'plan arrays missing {missing}')
    npz_path, json_path = out / 'plan.npz', out / 'plan.json'
    np.savez_compressed(npz_path, **{k: np.asarray(arrays[k]) for k in PLAN_ARRAYS})
    json_path.write_text(json.dumps(summary, indent=2, sort_keys=True, default=float) + '\n')
    return npz_path, json_path


def load_plan_arrays(path) -> dict:
    with np.load(Path(path)) as data:
        missing = [k for k in PLAN_ARRAYS if k not in data.files]
        if missing:
            raise ValueError(f'{path}: not a plan file, missing arrays {missing}')
        return {k: data[k] for k in PLAN_ARRAYS}


def arrays_to_density_plan(arrays: dict, version: int = 0) -> DensityPlan:
    """DensityPlan from plan.npz arrays; grid bounds recovered from the (uniform) cell centres."""
    x, y = np.asarray(arrays['x'], float), np.asarray(arrays['y'], float)
    dx = (x[-1] - x[0]) / (len(x) - 1)
    dy = (y[-1] - y[0]) / (len(y) - 1)
    return DensityPlan(times=np.asarray(arrays['t'], float), x_min=float(x[0] - dx / 2),
                       x_max=float(x[-1] + dx / 2), y_min=float(y[0] - dy / 2), y_max=float(y[-1] + dy / 2),
                       density=np.asarray(arrays['density'], float), version=version)


def arrays_to_plan_velocity(arrays: dict, version: int = 0) -> PlanVelocity:
    """PlanVelocity (the control u*, m/s) from plan.npz arrays, on the grid of :func:`arrays_to_density_plan`."""
    plan = arrays_to_density_plan(arrays, version)
    return PlanVelocity(times=plan.times, x_min=plan.x_min, x_max=plan.x_max, y_min=plan.y_min,
                        y_max=plan.y_max, velocity=np.asarray(arrays['velocity'], float), version=version)
