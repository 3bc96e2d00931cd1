"""PNGs of a run: ℘* with the agents at four instants (Figs 7.2/8.5) and L(t) (Figs 7.18/8.6)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from doc_planner.plan_io import load_plan_arrays


def _obstacle_patches(ax, scenario, L):
    from matplotlib.patches import Circle, Polygon
    for o in scenario.obstacles:
        if hasattr(o, 'radius'):
            ax.add_patch(Circle(o.center / L, o.radius / L, color='black'))
        else:
            ax.add_patch(Polygon(o.points / L, closed=True, color='black'))


def render_run_plots(out_dir) -> list:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from doc_msgs_py.scenario import load_scenario
    out = Path(out_dir)
    scenario = load_scenario(out / 'scenario.yaml')
    L, T = scenario.units.length, scenario.units.time
    lu, tu = scenario.units.length_name, scenario.units.time_name
    traj = np.load(out / 'trajectory.npz')
    t, xy = traj['t'], traj['positions']
    plan = load_plan_arrays(out / 'plan.npz') if (out / 'plan.npz').exists() else None
    x_min, x_max, y_min, y_max = (v / L for v in scenario.workspace)
    written = []

    fig, axes = plt.subplots(1, 4, figsize=(16, 4.4), constrained_layout=True)
    for ax, frac in zip(axes, (0.25, 0.5, 0.75, 1.0)):
        i = int(np.argmin(np.abs(t - frac * t[-1])))
        if plan is not None:
            k = int(np.argmin(np.abs(plan['t'] - t[i])))
            ax.imshow(plan['density'][k] * L ** 2, origin='lower', extent=(x_min, x_max, y_min, y_max),
                      cmap='viridis', aspect='equal')
        _obstacle_patches(ax, scenario, L)
        pts = xy[i][np.isfinite(xy[i]).all(axis=1)] / L
        ax.scatter(pts[:, 0], pts[:, 1], s=12, c='yellow', edgecolors='black', linewidths=0.4)
        ax.set(xlim=(x_min, x_max), ylim=(y_min, y_max), xlabel=f'x [{lu}]', ylabel=f'y [{lu}]',
               title=f't = {t[i] / T:.3g} {tu}')
    fig.suptitle(f'{scenario.name}: ' + ('optimal density ℘* and agents' if plan is not None
                                         else f'agents ({scenario.policy})'))
    path = out / 'snapshots.png'
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    report = json.loads((out / 'report.json').read_text())
    if report.get('lagrangian'):
        fig, ax = plt.subplots(figsize=(6.5, 4), constrained_layout=True)
        times = np.array([float(k) for k in report['lagrangian']])
        ax.plot(times, list(report['lagrangian'].values()), 'o-', label='agents (monitor)')
        plan_json = out / 'plan.json'
        if plan_json.exists():
            planned = json.loads(plan_json.read_text()).get('lagrangian')
            if planned:
                ax.plot(np.linspace(0, scenario.time.horizon / T, len(planned)), planned, 's--', label='plan ℘*')
        ax.set(xlabel=f't [{tu}]', ylabel='Lagrangian L(t)', title=f'{scenario.name}: L(t)')
        ax.grid(alpha=0.3)
        ax.legend()
        path = out / 'lagrangian.png'
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written
