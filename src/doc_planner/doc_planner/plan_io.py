"""plan.npz / plan.json (DESIGN §7) and their conversion to the on-wire DensityPlan (SI)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from doc_msgs_py.codecs import DensityPlan, PlanVelocity

PLAN_ARRAYS = ('t', 'x', 'y', 'density', 'velocity', 'obstacle_mask')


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
