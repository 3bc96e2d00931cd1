"""Static current field ν(q) (7.2.2): a sum of analytic components, evaluated at points.

Components are :class:`doc_msgs_py.scenario.CurrentComponent`; the planner evaluates the field at
cell centres (an additive drift in the PDE), agents at their own position (additive velocity).
"""
from __future__ import annotations

import numpy as np


def current_velocity(points, components) -> np.ndarray:
    """ν at ``points`` (N, 2) → (N, 2), in the units of the components (SI from the loader)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    flow = np.zeros_like(pts)
    for c in components:
        if c.type == 'uniform':
            flow += c.velocity
        elif c.type == 'jet':
            # Gaussian cross-stream profile about the jet axis through `center` along `velocity`.
            axis = c.velocity / np.linalg.norm(c.velocity)
            offset = pts - c.center
            across = offset[:, 0] * -axis[1] + offset[:, 1] * axis[0]
            flow += np.exp(-0.5 * (across / c.width) ** 2)[:, None] * c.velocity
        elif c.type == 'vortex':
            # Lamb–Oseen swirl, counter-clockwise for speed > 0, peak speed near r = width.
            offset = pts - c.center
            r2 = np.maximum(np.einsum('ij,ij->i', offset, offset), 1e-300)
            profile = (1.0 - np.exp(-1.2564 * r2 / c.width ** 2)) / np.sqrt(r2) * c.width * 1.3982
            flow += (c.speed * profile / np.sqrt(r2))[:, None] * np.column_stack([-offset[:, 1], offset[:, 0]])
        else:
            raise ValueError(f'unknown current component type {c.type!r}')
    return flow
