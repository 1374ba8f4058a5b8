"""Exact optimal matching of two diagrams for the Wasserstein distance (finite parts).

The problem is a maximum-gain matching (:mod:`granfail.ph._hungarian`): pair gains
``da^q + db^q - |a - b|^q``, only pairs with a positive gain ever needed. Two paths:

- small problems (``n * m <= ALL_PAIRS``): every positive-gain pair (:mod:`granfail.ph._pairs`),
  one solve; the graph is complete for the problem, so the solve is the proof. With few points on
  ``D = 0`` (beta_0) the whole of it is one compiled call (:mod:`granfail.ph._small`), else it is
  warm-started from the line alignment below.
- larger ones: a sparse candidate graph, a warm start, and column generation with a proof of
  optimality for the full problem. The candidates are the ``k`` nearest neighbours both ways and,
  for the points on ``D = 0`` (most beta_1 points of a contact network), the pairs within
  ``line_width`` ranks of the optimal alignment of their births (:mod:`granfail.ph._align`).
  Between snapshots that alignment is a shift by some ranks (the births drift with the force
  scale); the warm start takes it as the first matching, with duals that prove it optimal among
  the line points (:mod:`granfail.ph._line_duals`). After each solve the duals are checked against
  every positive-gain pair (:func:`granfail.ph._certify.gain_violations_bucketed`); violated pairs
  join the graph with their duals raised, and the solve goes on from where it was. A certified
  solve is optimal for the full problem (LP duality).

The fast path has a work bound (heap pops and pairs scanned, certificates included, in proportion
to the entries of the dense problem); past it, or after ``max_rounds`` certificates, POT's exact
network simplex solves the dense problem (:mod:`granfail.ph._dense`), so the cost is POT's plus
the bounded fast path. Without POT (or too large for a dense matrix), the fast path goes on
without a bound. The value is summed again from the original coordinates of the matching.
"""

from __future__ import annotations

import math

import numpy as np
from ._align import align_line
from ._certify import gain_violations_bucketed
from ._dense import MAX_DENSE_ENTRIES, pot_available, pot_matching
from ._hungarian import adjacency, solve
from ._knn import knn_linf, merge_knn_pairs
from ._line_duals import line_duals, make_feasible
from ._pairs import all_gain_pairs, pair_gains
from ._small import small_matching

#: Largest n * m solved on every positive-gain pair (no candidates, no certificate).
ALL_PAIRS = 40_000
#: The same with fewer than MIN_LINE points on D = 0 (beta_0): the one-call kernel of _small
#: beats the sparse path up to here (whole-bed beta_0, 360 points: 0.9 ms against 1.8 ms).
ALL_PAIRS_OFF_LINE = 150_000
#: Fast-path work bound (heap pops plus pairs scanned by the searches) per entry of the dense
#: (n + 1) x (m + 1) problem. One unit costs 30-40 ns on slab-sized diagrams (about 0.2 of what
#: POT spends per entry there) and about 60 ns on the whole bed (about 0.3: both grow with size),
#: measured interleaved on work-heavy real pairs, so a hand-over costs POT's time plus about 0.6
#: (slabs) to 0.9 (whole bed) of it. The real run's pairs certify within 0.03-2.3 units per entry
#: (far slab1 pairs the most, at 2.4-2.7x POT; the former bound of 0.8 handed those over at
#: 0.45-0.8x POT), except one whole-bed pair that needs 41 certificates (about 3 units).
POP_BUDGET = 3.0
#: What one certificate is charged against the bound, in work units per point (its scan costs
#: 0.4-0.6 us per point on the real-run diagrams, about 15 units).
CERT_POPS = 15
#: Largest alignment table (cells) of the points on D = 0 (one byte each).
MAX_ALIGN_CELLS = 50_000_000
#: Fewest points on D = 0 (each side) for the line warm start; below, its set-up costs more than it saves.
MIN_LINE = 32
#: Violated pairs added per row and certificate (the most violated).
PER_ROW = 16
_NO_BOUND = 1 << 62


def _unique_pairs(ia: np.ndarray, ib: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Distinct pairs, sorted by ``(ia, ib)`` (a plain sort of int64 keys: faster than np.unique)."""
    k = np.sort(ia * m + ib)
    if k.size:
        k = k[np.concatenate([[True], k[1:] != k[:-1]])]
    return k // m, k % m


def _knn_pairs(a, b, da, db, q, k):
    """The ``k`` nearest partners of each point in the other diagram (both ways), if they pass the gain test."""
    return merge_knn_pairs(a, b, da, db, float(q), knn_linf(a, b, k), knn_linf(b, a, k))


def _line_alignment(a, b, q, width):
    """Optimal alignment of the points on ``D = 0`` (``mate_r``, ``-1`` elsewhere), its rows, and
    the pairs within ``width`` ranks of it; None for too few such points or too large a table."""
    la, lb = np.flatnonzero(a[:, 1] == 0.0), np.flatnonzero(b[:, 1] == 0.0)
    if min(la.size, lb.size) < MIN_LINE or la.size * lb.size > MAX_ALIGN_CELLS:
        return None
    oa = la[np.argsort(a[la, 0], kind="stable")]
    ob = lb[np.argsort(b[lb, 0], kind="stable")]
    partner = align_line(a[oa, 0], b[ob, 0], float(q))
    has = partner >= 0
    rows, ranks = oa[has], partner[has]
    mate_r = np.full(a.shape[0], -1, np.int64)
    mate_r[rows] = ob[ranks]
    shifts = np.arange(-width, width + 1)
    ia = np.repeat(rows, shifts.size)
    ib = ob[np.clip((ranks[:, None] + shifts[None, :]).ravel(), 0, ob.size - 1)]
    return mate_r, rows, ia, ib


def _warm_start(a, b, da_q, db_q, q, ia, ib, g, line):
    """Feasible duals and matching to start from: the line alignment with its proving duals when
    they exist, else cold (``y = da^q``, ``z = db^q``: feasible for every pair, nothing matched)."""
    n, m = a.shape[0], b.shape[0]
    y, z = da_q.copy(), db_q.copy()
    mate_r, mate_c = np.full(n, -1, np.int64), np.full(m, -1, np.int64)
    if line is None:
        return y, z, mate_r, mate_c
    mr, rows = line[0].copy(), line[1]
    mgain = np.zeros(n)
    mgain[rows] = pair_gains(a, b, da_q, db_q, q, rows, mr[rows])
    # A pair without a positive gain is not in the graph: leave both points unmatched (no loss).
    drop = rows[mgain[rows] <= 0.0]
    mr[drop] = -1
    mgain[drop] = 0.0
    rows = rows[mr[rows] >= 0]
    mc = np.full(m, -1, np.int64)
    mc[mr[rows]] = rows
    on_line = (a[ia, 1] == 0.0) & (b[ib, 1] == 0.0)
    ly, lz, ok = line_duals(ia[on_line], ib[on_line], g[on_line], mr, mc, mgain, rows,
                            50 * int(on_line.sum()) + 1000)
    if not ok:
        return y, z, mate_r, mate_c
    # Points off the line start at dual 0, unmatched; make_feasible raises what the pairs need.
    return ly, lz, mr, mc


def exact_matching(a: np.ndarray, b: np.ndarray, q: float, k: int = 8, max_rounds: int = 64,
                   line_width: int = 4, use_pot: bool = True,
                   all_pairs: int | None = None, info: dict | None = None,
                   want_match: bool = True) -> tuple[float, np.ndarray | None]:
    """Optimal total cost ``sum cost^q`` and the matching (rows ``[ia, ib]``, -1 = diagonal).

    Parameters
    ----------
    a, b : ndarray, shape (n, 2) and (m, 2)
        Finite points ``(B, D)``.
    q : float
        Degree.
    k, line_width : int
        Candidates of the sparse path (module docstring).
    max_rounds : int
        Certificates tried before handing over to POT.
    use_pot : bool
        False never calls POT (tests of the solver itself).
    all_pairs : int, optional
        Largest ``n * m`` solved on every positive-gain pair (default ``ALL_PAIRS``, or
        ``ALL_PAIRS_OFF_LINE`` with few points on ``D = 0``).
    info : dict, optional
        Filled with how the result was proven: ``path`` (``"all_pairs"``, ``"certified"``,
        ``"pot"`` or ``"complete"``), ``rounds`` (certificates) and ``pops`` (work: heap pops
        and pairs scanned).
    want_match : bool
        False returns None for the matching (saves its assembly on small problems).

    Returns
    -------
    total : float
    match : ndarray of int64, shape (K, 2), or None
    """
    # Contiguous float64 arrays: one compiled specialisation of each kernel.
    a, b, q = np.ascontiguousarray(a, np.float64), np.ascontiguousarray(b, np.float64), float(q)
    n, m = a.shape[0], b.shape[0]
    if info is None:
        info = {}
    info.update(path="all_pairs", rounds=0, pops=0)
    few_line = min(np.count_nonzero(a[:, 1] == 0.0), np.count_nonzero(b[:, 1] == 0.0)) < MIN_LINE
    if all_pairs is None:
        all_pairs = ALL_PAIRS_OFF_LINE if few_line else ALL_PAIRS
    if n and m and n * m <= all_pairs and few_line:
        # No line warm start possible: the whole solve in one compiled call (its Python set-up
        # was most of the time at these sizes).
        total, mate_r = small_matching(a, b, q)
        return total, (_match(n, m, mate_r) if want_match else None)
    da = 0.5 * np.abs(a[:, 0] - a[:, 1])
    db = 0.5 * np.abs(b[:, 0] - b[:, 1])
    if n == 0 or m == 0:
        return _total(a, b, da, db, q, want_match, np.full(n, -1, np.int64))
    da_q, db_q = da**q, db**q
    if n * m <= all_pairs:
        ia, ib, g = all_gain_pairs(a, b, da_q, db_q, q)
        y, z, mate_r, mate_c = _warm_start(a, b, da_q, db_q, q, ia, ib, g, _line_alignment(a, b, q, 0))
        make_feasible(ia, ib, g, y, z, mate_r, mate_c)
        info["pops"] = _solve(n, m, ia, ib, g, y, z, mate_r, mate_c, _NO_BOUND)[0]
        return _total(a, b, da, db, q, want_match, mate_r)
    dense_ok = use_pot and (n + 1) * (m + 1) <= MAX_DENSE_ENTRIES and pot_available()
    budget = int(POP_BUDGET * (n + 1) * (m + 1)) + 10 * (n + m) if dense_ok else _NO_BOUND
    ia, ib = _knn_pairs(a, b, da, db, q, k)
    line = _line_alignment(a, b, q, line_width)
    if line is not None:
        ia, ib = _unique_pairs(np.concatenate([ia, line[2]]), np.concatenate([ib, line[3]]), m)
    g = pair_gains(a, b, da_q, db_q, q, ia, ib)
    keep = g > 0.0
    ia, ib, g = ia[keep], ib[keep], g[keep]
    y, z, mate_r, mate_c = _warm_start(a, b, da_q, db_q, q, ia, ib, g, line)
    make_feasible(ia, ib, g, y, z, mate_r, mate_c)
    tol = 1e-14 * max(float(da_q.max()), float(db_q.max()), 1e-300)
    for _ in range(max_rounds):
        pops, ok = _solve(n, m, ia, ib, g, y, z, mate_r, mate_c, budget)
        budget -= pops
        info["pops"] += pops
        if not ok:
            break
        vi, vj = gain_violations_bucketed(a, b, da_q, db_q, q, y, -z, tol, PER_ROW, 16)
        info["rounds"] += 1
        if vi.size == 0:
            info["path"] = "certified"
            return _total(a, b, da, db, q, want_match, mate_r)
        budget -= vi.size + CERT_POPS * (n + m)
        gv = pair_gains(a, b, da_q, db_q, q, vi, vj)
        make_feasible(vi, vj, gv, y, z, mate_r, mate_c)
        ia, ib, g = np.concatenate([ia, vi]), np.concatenate([ib, vj]), np.concatenate([g, gv])
    if dense_ok:
        col = pot_matching(a, b, q)
        if col is not None:
            info["path"] = "pot"
            return _total(a, b, da, db, q, want_match, np.where(col < m, col, -1))
    # No POT (or it gave up): every positive-gain pair, no bound (the graph is complete).
    info["path"] = "complete"
    ia, ib, g = all_gain_pairs(a, b, da_q, db_q, q)
    make_feasible(ia, ib, g, y, z, mate_r, mate_c)
    _solve(n, m, ia, ib, g, y, z, mate_r, mate_c, _NO_BOUND)
    return _total(a, b, da, db, q, want_match, mate_r)


def _solve(n, m, ia, ib, g, y, z, mate_r, mate_c, budget):
    """Solve on the pairs ``(ia, ib)`` from the feasible state given (updated in place)."""
    rptr, ridx, rg = adjacency(n, ia, ib, g)
    cptr, cidx, cg = adjacency(m, ib, ia, g)
    return solve(rptr, ridx, rg, cptr, cidx, cg, y, z, mate_r, mate_c, budget)


def _match(n, m, mate_r):
    """The matching of ``mate_r`` as rows ``[ia, ib]`` (-1 = diagonal)."""
    ra = np.arange(n)
    to_b = mate_r >= 0
    a_diag = ra[~to_b]
    free_b = np.ones(m, bool)
    free_b[mate_r[to_b]] = False
    b_diag = np.flatnonzero(free_b)
    return np.concatenate([np.stack([ra[to_b], mate_r[to_b]], 1),
                           np.stack([a_diag, np.full(a_diag.size, -1)], 1),
                           np.stack([np.full(b_diag.size, -1), b_diag], 1)]).astype(np.int64)


def _total(a, b, da, db, q, want_match, mate_r):
    """Cost ``sum cost^q`` (summed again from the coordinates) and the matching of ``mate_r``
    (None unless ``want_match``)."""
    n, m = a.shape[0], b.shape[0]
    to_b = mate_r >= 0
    rows, cols = np.flatnonzero(to_b), mate_r[to_b]
    pair_cost = np.max(np.abs(a[rows] - b[cols]), axis=1) ** q
    free_b = np.ones(m, bool)
    free_b[cols] = False
    total = math.fsum(np.concatenate([pair_cost, da[~to_b] ** q, db[free_b] ** q]))
    return total, (_match(n, m, mate_r) if want_match else None)
