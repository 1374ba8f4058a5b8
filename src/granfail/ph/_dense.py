"""The exact solver of known cost that the sparse fast path hands over to: POT's network simplex.

The problem is the one GUDHI gives POT (``gudhi.wasserstein``): an ``(n + 1) x (m + 1)`` transport
whose last row and column are the diagonal, with masses ``m`` and ``n`` there, every point mass 1,
so its cost is POT's own. No warm start: POT's ``potentials_init`` with the sparse solve's duals
was measured to stop 1e-9 (relative) above the optimum on real diagrams. Its basic solutions are integral (integer masses), so the plan is a matching.
"""

from __future__ import annotations

import numpy as np

#: Largest ``(n + 1) * (m + 1)`` handed to POT (dense float64 matrices of this size: 1.6 GB).
MAX_DENSE_ENTRIES = 200_000_000


def pot_available() -> bool:
    """Whether POT (the optional package ``pot``) can be imported."""
    try:
        import ot  # noqa: F401
    except ImportError:
        return False
    return True


def pot_matching(a: np.ndarray, b: np.ndarray, q: float) -> np.ndarray | None:
    """Optimal assignment by POT's exact solver, as the partner of each point of ``a``.

    Parameters
    ----------
    a, b : ndarray, shape (n, 2) and (m, 2)
    q : float

    Returns
    -------
    ndarray of int64, shape (n,), or None
        The partner in ``b`` of each point of ``a``, ``m + i`` for the diagonal; None when POT
        reports no optimal solution (iteration limit), so that the caller uses another solver.
    """
    import ot

    n, m = a.shape[0], b.shape[0]
    cost = np.empty((n + 1, m + 1))
    np.maximum(np.abs(a[:, None, 0] - b[None, :, 0]), np.abs(a[:, None, 1] - b[None, :, 1]), out=cost[:n, :m])
    cost[:n, :m] **= q
    cost[:n, m] = (0.5 * np.abs(a[:, 0] - a[:, 1])) ** q
    cost[n, :m] = (0.5 * np.abs(b[:, 0] - b[:, 1])) ** q
    cost[n, m] = 0.0
    wa = np.ones(n + 1)
    wa[n] = m
    wb = np.ones(m + 1)
    wb[m] = n
    plan, log = ot.emd(wa, wb, cost, numItermax=2_000_000, log=True)
    if log.get("result_code", 1) != 1:
        return None
    col_of_row = np.full(n, -1, np.int64)
    ri, cj = np.nonzero(plan[:n, :m] > 0.5)
    col_of_row[ri] = cj
    free = col_of_row < 0
    col_of_row[free] = m + np.flatnonzero(free)
    return col_of_row
