"""Minimum-cost perfect assignment of a square cost matrix: the Hungarian method (Kuhn 1955; Munkres 1957), in
the O(n^3) shortest-augmenting-path form with row and column potentials.

Divide assigns parts to drones with it; the matrices are drones x parts of one task, so n is small and a
dependency-free solver keeps scipy.optimize (about 0.4 s to import) off every ``flyaq`` start-up.

Example::

    >>> import numpy as np
    >>> rows, cols = min_cost_assignment(np.array([[4.0, 1.0, 3.0], [2.0, 0.0, 5.0], [3.0, 2.0, 2.0]]))
    >>> cols.tolist(), float(np.array([[4, 1, 3], [2, 0, 5], [3, 2, 2]])[rows, cols].sum())
    ([1, 0, 2], 5.0)
"""

from __future__ import annotations

import numpy as np

__all__ = ["min_cost_assignment"]


def min_cost_assignment(cost) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` with ``rows = 0..n-1`` and ``cols[i]`` the column of row ``i``, minimising the total cost."""
    c = np.asarray(cost, dtype=float)
    if c.ndim != 2 or c.shape[0] != c.shape[1]:
        raise ValueError(f"a square cost matrix is needed, got shape {c.shape}")
    n = c.shape[0]
    if n == 0:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    inf = np.inf
    u = np.zeros(n + 1)  # row potentials (1-based; 0 is the virtual row)
    v = np.zeros(n + 1)  # column potentials
    match = np.zeros(n + 1, dtype=int)  # match[j] = row assigned to column j (0 = free)
    way = np.zeros(n + 1, dtype=int)
    for i in range(1, n + 1):
        match[0] = i
        j0 = 0
        minv = np.full(n + 1, inf)
        used = np.zeros(n + 1, dtype=bool)
        while True:
            # grow the alternating tree by the column with the smallest reduced cost
            used[j0] = True
            i0 = match[j0]
            free = ~used[1:]
            reduced = c[i0 - 1] - u[i0] - v[1:]
            better = free & (reduced < minv[1:])
            minv[1:][better] = reduced[better]
            way[1:][better] = j0
            cand = np.where(free, minv[1:], inf)
            j1 = int(np.argmin(cand)) + 1
            delta = cand[j1 - 1]
            u[match[used]] += delta
            v[used] -= delta
            minv[1:][free] -= delta
            j0 = j1
            if match[j0] == 0:
                break
        while j0:  # augment along the path back to the virtual column
            j1 = way[j0]
            match[j0] = match[j1]
            j0 = j1
    cols = np.empty(n, dtype=int)
    for j in range(1, n + 1):
        cols[match[j] - 1] = j - 1
    return np.arange(n), cols
