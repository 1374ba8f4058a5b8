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
to the entries of the dense problem, per entry growing slowly with size as POT's cost per entry
does; :func:`work_bound`); past it, or after ``max_rounds`` certificates, POT's exact
network simplex solves the dense problem (:mod:`granfail.ph._dense`), so the cost is POT's plus
the bounded fast path. Without POT (or too large for a dense matrix), the fast path goes on
without a bound. The value is summed again from the original coordinates of the matching.
"""

from __future__ import annotations

import numpy as np
from ._align import line_alignment
from ._certify import gain_violations_bucketed
from ._dense import MAX_DENSE_ENTRIES, pot_available, pot_matching
from ._hungarian import solve_pairs
from ._knn import candidate_pairs
from ._line_duals import make_feasible, warm_start
from ._pairs import all_gain_pairs, matching_cost
from ._small import small_matching

#: Largest n * m solved on every positive-gain pair (no candidates, no certificate).
ALL_PAIRS = 40_000
#: The same with fewer than MIN_LINE points on D = 0 (beta_0): the one-call kernel of _small
#: beats the sparse path up to here (whole-bed beta_0, 360 points: 0.9 ms against 1.8 ms).
ALL_PAIRS_OFF_LINE = 150_000
#: Fast-path work bound (heap pops plus pairs scanned by the searches, plus the certificates'
#: charge) per entry of the dense (n + 1) x (m + 1) problem at up to BOUND_REF points (n + m);
#: above, it grows as ((n + m) / BOUND_REF)^BOUND_GROWTH, as POT's cost per entry grows faster
#: with size than ours per unit. Measured interleaved on the work-heavy real pairs (AMD EPYC,
#: loaded): one unit costs 30-35 ns on slabs (about 860 points) and 36-60 ns on the whole bed
#: (about 5,000), POT 120-190 ns per entry on slabs and 270-350 ns on the whole bed (N^0.4-0.5
#: per entry, ours N^0-0.3 per unit). So the bound is about 0.6-0.8 of POT's time on slabs and
#: 0.7-0.9 on the whole bed (5.1 units per entry there), and a forced hand-over costs at most
#: POT plus about 0.9 of POT. The real run's pairs need 0.2-0.35 units per entry in the median,
#: at most 2.2 on slabs (far slab1 pairs) and 3.7 on the whole bed (28 -> 29, 41 certificates:
#: it handed over at 0.7x POT under the former flat 3.0 and certifies at about 2x now).
POP_BUDGET = 3.0
BOUND_REF = 860
BOUND_GROWTH = 0.3
#: What one certificate is charged against the bound: CERT_POPS units per point plus one per
#: CERT_WORK_SHARE pairs tested (a pair test costs about a third of a unit: 11-30 ns against
#: 30-36 ns). Its scan tests 10-25 pairs per point on slabs (0.33-0.5 us per point, 10-15 units),
#: about 100 on the whole bed (1.1 us, about 31 units).
CERT_POPS = 4
CERT_WORK_SHARE = 3
#: Largest alignment table (cells) of the points on D = 0 (one byte each).
MAX_ALIGN_CELLS = 50_000_000
#: Fewest points on D = 0 (each side) for the line warm start; below, its set-up costs more than it saves.
MIN_LINE = 32
#: Violated pairs added per row and certificate (the most violated).
PER_ROW = 16
#: Largest n + m whose searches go by birth across both sides (:func:`_search_keys`).
BY_BIRTH_MAX = 2_000
_NO_BOUND = 1 << 62
_NO_KEYS = np.empty(0)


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
        ``"pot"`` or ``"complete"``), ``rounds`` (certificates), ``pops`` (the searches' work:
        heap pops and pairs scanned) and ``work`` (what was charged against the bound: ``pops``
        plus the certificates).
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
    info.update(path="all_pairs", rounds=0, pops=0, work=0)
    if n and m and n * m <= (ALL_PAIRS_OFF_LINE if all_pairs is None else all_pairs):
        # With fewer than MIN_LINE points on D = 0 (no line warm start possible) the whole
        # solve is one compiled call, which counts the line points itself (the Python set-up,
        # NumPy calls included, was most of the time at these sizes).
        total, mate_r, few_line = small_matching(a, b, q, MIN_LINE)
        if few_line:
            return total, (_match(n, m, mate_r) if want_match else None)
    # Past here the problem has MIN_LINE points on D = 0 each side, or n * m is above
    # ALL_PAIRS_OFF_LINE (so above ALL_PAIRS): the default is ALL_PAIRS either way.
    if all_pairs is None:
        all_pairs = ALL_PAIRS
    da_q = (0.5 * np.abs(a[:, 0] - a[:, 1])) ** q
    db_q = (0.5 * np.abs(b[:, 0] - b[:, 1])) ** q
    if n == 0 or m == 0:
        return _total(a, b, da_q, db_q, q, want_match, np.full(n, -1, np.int64))
    if n * m <= all_pairs:
        ia, ib, g = all_gain_pairs(a, b, da_q, db_q, q)
        line_mate, rows, _, _ = line_alignment(a, b, q, 0, MIN_LINE, MAX_ALIGN_CELLS)
        y, z, mate_r, mate_c = warm_start(a, b, da_q, db_q, q, ia, ib, g, line_mate, rows)
        key_r, key_c = _search_keys(a, b)
        info["pops"] = solve_pairs(n, m, ia, ib, g, y, z, mate_r, mate_c, _NO_BOUND, key_r, key_c)[0]
        return _total(a, b, da_q, db_q, q, want_match, mate_r)
    dense_ok = use_pot and (n + 1) * (m + 1) <= MAX_DENSE_ENTRIES and pot_available()
    budget = work_bound(n, m) if dense_ok else _NO_BOUND
    line_mate, rows, band_i, band_j = line_alignment(a, b, q, line_width, MIN_LINE, MAX_ALIGN_CELLS)
    ia, ib, g = candidate_pairs(a, b, da_q, db_q, q, k, band_i, band_j)
    y, z, mate_r, mate_c = warm_start(a, b, da_q, db_q, q, ia, ib, g, line_mate, rows)
    tol = 1e-14 * max(float(da_q.max()), float(db_q.max()), 1e-300)
    key_r, key_c = _search_keys(a, b)
    for _ in range(max_rounds):
        pops, ok = solve_pairs(n, m, ia, ib, g, y, z, mate_r, mate_c, budget, key_r, key_c)
        budget -= pops
        info["pops"] += pops
        info["work"] += pops
        if not ok:
            break
        vi, vj, gv, work = gain_violations_bucketed(a, b, da_q, db_q, q, y, -z, tol, PER_ROW, 16)
        info["rounds"] += 1
        if vi.size == 0:
            info["path"] = "certified"
            return _total(a, b, da_q, db_q, q, want_match, mate_r)
        charge = work // CERT_WORK_SHARE + CERT_POPS * (n + m)
        budget -= charge
        info["work"] += charge
        make_feasible(vi, vj, gv, y, z, mate_r, mate_c)
        ia, ib, g = np.concatenate([ia, vi]), np.concatenate([ib, vj]), np.concatenate([g, gv])
    if dense_ok:
        col = pot_matching(a, b, q)
        if col is not None:
            info["path"] = "pot"
            return _total(a, b, da_q, db_q, q, want_match, np.where(col < m, col, -1))
    # No POT (or it gave up): every positive-gain pair, no bound (the graph is complete).
    info["path"] = "complete"
    ia, ib, g = all_gain_pairs(a, b, da_q, db_q, q)
    make_feasible(ia, ib, g, y, z, mate_r, mate_c)
    solve_pairs(n, m, ia, ib, g, y, z, mate_r, mate_c, _NO_BOUND, key_r, key_c)
    return _total(a, b, da_q, db_q, q, want_match, mate_r)


def work_bound(n: int, m: int) -> int:
    """The fast path's work bound (heap pops, pairs scanned, certificates' charge) for ``n x m``
    points: ``POP_BUDGET`` units per dense entry, grown with size above ``BOUND_REF`` points."""
    grow = max(1.0, ((n + m) / BOUND_REF) ** BOUND_GROWTH)
    return int(POP_BUDGET * grow * (n + 1) * (m + 1)) + 10 * (n + m)


def _search_keys(a, b):
    """Order of the searches after a line warm start (:func:`granfail.ph._hungarian.solve`):
    up to ``BY_BIRTH_MAX`` points, the deficient points off ``D = 0`` of both sides together by
    birth, then those on the line, rows before columns; above, none (rows, then columns).

    Searched one side after the other, the off-line points of one side shift hundreds of line
    points' partners one way and those of the other side shift them back; taken together by
    birth, one of a nearby pair often finds the gap the other left. Measured on the real run's
    consecutive pairs (work units with certificates), against rows then columns: slabs 1-4 need
    49-60 % less in the median (slab0 31 %), the worst pair of a slab about as much or less
    (slab3 1.4x more); the far slab pairs (10 F_0 apart) up to 3x more, inside the bound. Taking the line points by
    birth across both sides too (off-line first) was as good in the median but up to 4x worse
    on the worst pair. On the whole bed (about 75 off-line points a side, against 13 on a slab)
    the late pairs need up to 1.5x more (28 -> 29: 29M units, its bound 30M), hence the limit.
    """
    if a.shape[0] + b.shape[0] > BY_BIRTH_MAX:
        return _NO_KEYS, _NO_KEYS
    span = 1.0 + 2.0 * max(float(np.abs(a[:, 0]).max()), float(np.abs(b[:, 0]).max()))
    return a[:, 0] + span * (a[:, 1] == 0.0), b[:, 0] + 2.0 * span * (b[:, 1] == 0.0)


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


def _total(a, b, da_q, db_q, q, want_match, mate_r):
    """Cost ``sum cost^q`` (summed again from the coordinates) and the matching of ``mate_r``
    (None unless ``want_match``)."""
    total = matching_cost(a, b, da_q, db_q, q, mate_r)
    return total, (_match(a.shape[0], b.shape[0], mate_r) if want_match else None)
