"""Geodesic (shortest-path-through-free-space) distance on a cell grid — pure numpy/scipy.

The distance is the length of the shortest path through free cell centres on a 16-neighbour
grid graph (steps (±1, 0), (±1, ±1), (±1, ±2) and their transposes, lengths in the caller's units),
solved by Dijkstra (:func:`scipy.sparse.csgraph.dijkstra`, several sources at once with
``min_only``). An edge exists only when every cell its segment passes through is free, so no path
cuts an obstacle corner between cell centres.

Metric error in open space: a 16-neighbour path between two centres is the straight segment's
length times at most 1/cos(α/2), α the largest angle between neighbouring stencil directions
(atan(1/2) = 26.6° for square cells), i.e. it overestimates the Euclidean distance by at most
**2.75 %** (0 along the 16 stencil directions; measured 2.75 % worst case, 1.3 % mean over every
cell of an 81 × 81 open square from its centre, tests/unit/test_geodesic.py). An 8-neighbour graph
errs by up to 8.2 %. Elongated cells widen the gaps between directions (:func:`metric_error`).
Diagonal and knight steps may not touch a blocked cell, so a path keeps about half a cell from
blocked cells at corners (rounding one blocked cell costs 4 unit steps, not 2√2).
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix
from scipy.sparse.csgraph import dijkstra

# Half of the 16-neighbour stencil (the graph is undirected): (di, dj) in (row = y, column = x).
STENCIL = ((0, 1), (1, 0), (1, 1), (1, -1), (1, 2), (2, 1), (1, -2), (2, -1))



def metric_error(dx: float = 1.0, dy: float = 1.0) -> float:
    """Worst-case relative overestimate of the Euclidean distance in open space: 1/cos(α/2) − 1, α
    the widest angle between neighbouring stencil directions for cells dx × dy (square: 2.75 %)."""
    steps = np.array(STENCIL, float)
    angles = np.sort(np.arctan2(steps[:, 0] * dy, steps[:, 1] * dx) % np.pi)   # the half-stencil spans [0, π)
    gaps = np.diff(np.concatenate([angles, [angles[0] + np.pi]]))
    return float(1.0 / np.cos(0.5 * gaps.max()) - 1.0)


METRIC_ERROR = metric_error()       # square cells


def _crossed_cells(di: int, dj: int) -> tuple:
    """Offsets of the cells (besides both ends) that the segment between the centres of cells
    (0, 0) and (di, dj) passes through or touches; all must be free for the edge to exist."""
    if abs(di) + abs(dj) == 1:
        return ()
    if abs(di) == 1 and abs(dj) == 1:
        return ((di, 0), (0, dj))                     # no squeezing diagonally between two blocked cells
    if abs(dj) == 2:                                  # (±1, ±2): crosses the row boundary at column dj/2
        return ((0, dj // 2), (di, dj // 2))
    return ((di // 2, 0), (di // 2, dj))              # (±2, ±1), the transpose


def grid_graph(free: np.ndarray, dx: float, dy: float):
    """Sparse (n, n) symmetric matrix of the 16-neighbour graph over the cells of ``free`` (ny, nx),
    row-major node numbering; an edge joins two free cells whose segment crosses free cells only."""
    free = np.asarray(free, bool)
    ny, nx = free.shape
    idx = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, weights = [], [], []
    for di, dj in STENCIL:
        # source cells (i, j) with (i + di, j + dj) inside the grid
        i0, i1 = 0, ny - di
        j0, j1 = max(0, -dj), min(nx, nx - dj)
        if i1 <= i0 or j1 <= j0:
            continue
        ok = free[i0:i1, j0:j1] & free[i0 + di:i1 + di, j0 + dj:j1 + dj]
        for ci, cj in _crossed_cells(di, dj):
            ok &= free[i0 + ci:i1 + ci, j0 + cj:j1 + cj]
        src = idx[i0:i1, j0:j1][ok]
        rows += [src, src + di * nx + dj]
        cols += [src + di * nx + dj, src]
        weights += [np.full(src.size, np.hypot(di * dy, dj * dx))] * 2
    n = ny * nx
    if not rows:
        return csr_matrix((n, n))
    return coo_matrix((np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))),
                      shape=(n, n)).tocsr()


def _with_super_sources(graph, targets: list, offsets: list, c: float):
    """``graph`` plus one node per entry of ``targets`` (arrays of cell indices), joined to those
    cells by one-way edges of ``offsets`` + c (csgraph drops zero-weight edges; c is subtracted again
    afterwards). One-way, so no path passes through a super-source."""
    n = graph.shape[0]
    g = graph.tocoo()
    extra_rows = np.concatenate([np.full(t.size, n + k) for k, t in enumerate(targets)])
    extra_cols = np.concatenate(targets)
    extra_w = np.concatenate(offsets) + c
    m = n + len(targets)
    return coo_matrix((np.concatenate([g.data, extra_w]), (np.concatenate([g.row, extra_rows]),
                                                           np.concatenate([g.col, extra_cols]))),
                      shape=(m, m)).tocsr()


def geodesic_distance(free: np.ndarray, dx: float, dy: float, sources: np.ndarray,
                      source_offset: np.ndarray | None = None, graph=None) -> np.ndarray:
    """Shortest-path distance (ny, nx) through ``free`` cells to the nearest ``sources`` cell.

    ``free``, ``sources``: (ny, nx) bool (sources outside ``free`` are ignored); ``dx``, ``dy``: cell
    sizes. Cell-centre to cell-centre, np.inf where no free path exists (and on blocked cells).
    ``source_offset`` (ny, nx), optional: a distance each source cell starts with instead of 0 — e.g.
    the exact distance from its centre to a goal point, which makes the field accurate within a
    cell of that point. ``graph``: :func:`grid_graph` of ``free``, to reuse across calls.
    """
    free = np.asarray(free, bool)
    src = np.flatnonzero(np.asarray(sources, bool) & free)
    out = np.full(free.shape, np.inf)
    if src.size == 0:
        return out
    graph = grid_graph(free, dx, dy) if graph is None else graph
    if source_offset is None:
        dist = dijkstra(graph, directed=True, indices=src, min_only=True)
    else:
        n, c = graph.shape[0], float(min(dx, dy))
        offset = np.asarray(source_offset, float).ravel()[src]
        dist = dijkstra(_with_super_sources(graph, [src], [offset], c), directed=True, indices=n)[:n] - c
    out.ravel()[:] = dist
    out[~free] = np.inf
    return out


def point_distance_fields(free: np.ndarray, x: np.ndarray, y: np.ndarray, points, graph=None,
                          near: float = 1.5, chunk: int = 64) -> np.ndarray:
    """Geodesic distance (K, ny, nx) from each of ``points`` (K, 2) to every cell centre.

    ``x`` (nx,), ``y`` (ny,): the cell centres (uniform). The free cells within ``near`` cell sizes
    of a point start with their exact Euclidean distance to it (a super-source per point, see
    :func:`geodesic_distance`'s ``source_offset``), or the nearest free cell if none is that close;
    obstacles thinner than that radius would be jumped. Dijkstra runs ``chunk`` points at a time.
    """
    free = np.asarray(free, bool)
    x, y = np.asarray(x, float), np.asarray(y, float)
    dx, dy = x[1] - x[0], y[1] - y[0]
    pts = np.atleast_2d(np.asarray(points, float))
    graph = grid_graph(free, dx, dy) if graph is None else graph
    cells = np.flatnonzero(free)
    cx, cy = x[cells % x.size], y[cells // x.size]
    out = np.full((pts.shape[0],) + free.shape, np.inf)
    if cells.size == 0:
        return out
    n, c = graph.shape[0], float(min(dx, dy))
    for lo in range(0, pts.shape[0], chunk):
        targets, offsets = [], []
        for px, py in pts[lo:lo + chunk]:
            e = np.hypot(cx - px, cy - py)
            close = e <= near * max(dx, dy)
            if not close.any():
                close = e == e.min()
            targets.append(cells[close])
            offsets.append(e[close])
        k = len(targets)
        dist = dijkstra(_with_super_sources(graph, targets, offsets, c), directed=True,
                        indices=np.arange(n, n + k))
        out[lo:lo + k].reshape(k, -1)[:] = dist[:, :n] - c
    out[:, ~free] = np.inf
    return out
