"""Exact Wasserstein and bottleneck distances between persistence diagrams.

Conventions (SPEC section 6): the ground metric is L-infinity, ``|p - q| = max(|B - B'|, |D - D'|)``;
a point can instead be matched to the diagonal at cost ``|B - D| / 2`` (its L-infinity distance to
the diagonal); ``d_Wq = (min over matchings of sum cost^q)^(1/q)``.

Essential points (``essential="finite"``, the default) are the points ``(B, 0)`` of the filtration
truncated at weight 0, where it ends (all forces are >= 0), and are matched like every other point.
With ``essential="separate"`` they are points at infinite death: they can only be matched to each
other, by birth (sorted order, optimal on a line), and the distance is infinite when the two
diagrams have different numbers of them.

The exact algorithm (:func:`_exact_matching`) is an optimal assignment on a sparse candidate
graph, proven optimal for the full problem by its duals, within a work bound past which POT's
exact solver takes over (its cost is then POT's plus the bounded fast path). The candidates rest
on one fact about optimal matchings: a pair ``(a, b)`` with ``|a - b|^q > delta_a^q + delta_b^q``
is never needed (sending both to the diagonal is cheaper); the fast path starts from the nearest
neighbours and, for the points on ``D = 0`` (most beta_1 points of a contact network), from the
optimal alignment of their births (:mod:`granfail.ph._align`). The reported value is summed
again from the original coordinates of the optimal matching.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import maximum_bipartite_matching
from scipy.spatial import cKDTree

from ..errors import ConfigError
from .diagram import PersistenceDiagram

ESSENTIAL_MODES: tuple[str, ...] = ("finite", "separate")
METHODS: tuple[str, ...] = ("exact", "hera")
#: Largest alignment table (cells) of the points on D = 0 (one byte each).
MAX_ALIGN_CELLS = 50_000_000
#: Fast-path work bound, heap pops per entry of the dense (n + 1) x (m + 1) problem.
POP_BUDGET = 0.1
#: Largest n * m solved on the complete pruned graph directly (the fast path's set-up costs more).
SMALL_DENSE = 10_000
#: Largest n * m handed to POT at once when it is installed (see _exact_matching).
DIRECT_POT = 250_000



def _unique_keys(keys: np.ndarray) -> np.ndarray:
    """Sorted distinct int64 keys (a plain sort: faster here than NumPy's hash-based unique)."""
    k = np.sort(keys)
    if k.size:
        k = k[np.concatenate([[True], k[1:] != k[:-1]])]
    return k


def _split(diagram, essential: str) -> tuple[np.ndarray, np.ndarray]:
    """Finite points (P, 2) and essential births (Q,) of a diagram or a (P, 2) array."""
    if essential not in ESSENTIAL_MODES:
        raise ConfigError(f"essential = {essential!r}; allowed: {', '.join(map(repr, ESSENTIAL_MODES))}")
    if isinstance(diagram, PersistenceDiagram):
        b, d, ess = diagram.births, diagram.deaths, diagram.essential
    else:
        p = np.asarray(diagram, dtype=np.float64)
        if p.size == 0:
            p = p.reshape(0, 2)
        if p.ndim != 2 or p.shape[1] != 2:
            raise ConfigError(f"a diagram array must have shape (P, 2); got {p.shape}")
        b, d = p[:, 0], p[:, 1]
        ess = np.isposinf(d)
        if np.any(np.isnan(p)) or np.any(~np.isfinite(b)) or np.any(np.isneginf(d)):
            raise ConfigError("diagram points must be finite, except deaths of +inf for essential classes")
        d = np.where(ess, 0.0, d)
    if essential == "finite":
        return np.stack([b, d], axis=1), np.zeros(0)
    return np.stack([b[~ess], d[~ess]], axis=1), np.sort(b[ess])


def _check_order(order: float) -> float:
    q = float(order)
    if not (q >= 1.0 and math.isfinite(q)):
        raise ConfigError(f"order = {order!r}; the Wasserstein degree must be finite and >= 1 "
                          "(use bottleneck() for the infinite degree)")
    return q


def _candidates(a: np.ndarray, b: np.ndarray, da: np.ndarray, db: np.ndarray, q: float | None):
    """Candidate pairs (ia, ib, dist) that can appear in an optimal matching.

    For degree ``q``: ``dist^q <= da^q + db^q``; for the bottleneck (``q=None``):
    ``dist <= max(da, db)``.
    """
    if a.shape[0] == 0 or b.shape[0] == 0:
        e = np.zeros(0, np.int64)
        return e, e.copy(), np.zeros(0)
    dbmax = float(db.max())
    # A ball that holds every partner passing the test, then the exact test per pair.
    radius = (da**q + dbmax**q) ** (1.0 / q) if q is not None else np.maximum(da, dbmax)
    tree = cKDTree(b)
    lists = tree.query_ball_point(a, radius * (1.0 + 1e-12), p=np.inf, return_sorted=False)
    counts = np.fromiter((len(x) for x in lists), dtype=np.int64, count=len(lists))
    ia = np.repeat(np.arange(a.shape[0]), counts)
    ib = np.fromiter((k for x in lists for k in x), dtype=np.int64, count=int(counts.sum()))
    dist = np.max(np.abs(a[ia] - b[ib]), axis=1)
    keep = dist**q <= da[ia]**q + db[ib]**q if q is not None else dist <= np.maximum(da[ia], db[ib])
    return ia[keep], ib[keep], dist[keep]


def _essential_part(ea: np.ndarray, eb: np.ndarray, q: float | None) -> float:
    """Cost (sum of ``|B - B'|^q``, or the max for the bottleneck) of matching sorted essential births."""
    if ea.size != eb.size:
        return math.inf
    diff = np.abs(ea - eb)
    if q is None:
        return float(diff.max()) if diff.size else 0.0
    return math.fsum(diff**q)


def _knn_candidates(a: np.ndarray, b: np.ndarray, da: np.ndarray, db: np.ndarray, q: float, k: int):
    """The ``k`` nearest partners of each point in the other diagram (both ways), kept if they pass the test."""
    from ._knn import merge_knn_pairs

    idx = []
    for x, y in ((a, b), (b, a)):
        kk = min(k, y.shape[0])
        _, ix = cKDTree(y).query(x, k=kk, p=np.inf)
        idx.append(np.ascontiguousarray(ix.reshape(x.shape[0], kk), dtype=np.int64))
    return merge_knn_pairs(a, b, da, db, float(q), idx[0], idx[1])


def _line_candidates(a: np.ndarray, b: np.ndarray, q: float, width: int):
    """Pairs within ``width`` ranks of the optimal alignment of the points on ``D = 0``
    (:mod:`granfail.ph._align`), when the alignment's table fits ``MAX_ALIGN_CELLS``."""
    from ._align import align_line

    la, lb = np.flatnonzero(a[:, 1] == 0.0), np.flatnonzero(b[:, 1] == 0.0)
    empty = np.zeros(0, np.int64)
    if la.size == 0 or lb.size == 0 or la.size * lb.size > MAX_ALIGN_CELLS:
        return empty, empty
    oa = la[np.argsort(a[la, 0], kind="stable")]
    ob = lb[np.argsort(b[lb, 0], kind="stable")]
    partner = align_line(a[oa, 0], b[ob, 0], float(q))
    has = partner >= 0
    rows, ranks = oa[has], partner[has]
    shifts = np.arange(-width, width + 1)
    ia = np.repeat(rows, shifts.size)
    ib = ob[np.clip((ranks[:, None] + shifts[None, :]).ravel(), 0, ob.size - 1)]
    return ia, ib


def _solve_rect(a, b, da_q, db_q, q, ia, ib, max_pops):
    """Assignment of the rectangular problem of :mod:`granfail.ph._lap` on the pairs ``(ia, ib)``."""
    from ._lap import diagram_rows, rect_lap

    n, m = a.shape[0], b.shape[0]
    pair = np.max(np.abs(a[ia] - b[ib]), axis=1) ** q - db_q[ib]
    indptr, indices, cost = diagram_rows(n, m, ia, ib, pair, da_q)
    # Potentials 0: free columns must keep v = 0 (complementary slackness of the rectangular LP).
    return rect_lap(indptr, indices, cost, np.zeros(n + m), max_pops)


def _exact_matching(a: np.ndarray, b: np.ndarray, q: float, k: int = 8, max_rounds: int = 4,
                    line_width: int = 2, use_pot: bool = True) -> tuple[float, np.ndarray]:
    """Optimal total cost ``sum cost^q`` and the matching (rows ``[ia, ib]``, -1 = diagonal).

    Fast path: solve on a sparse candidate graph (``k`` nearest neighbours both ways, and the
    pairs near the optimal alignment of the points on ``D = 0``), then prove optimality on the
    full problem with the duals (every pair with a positive gain is checked, see
    :func:`granfail.ph._certify.gain_violations_bucketed`); the violated pairs are added and the
    problem solved again, at most ``max_rounds`` times and within a bounded number of heap
    operations. Past that bound the problem goes to POT's exact solver (:mod:`granfail.ph._dense`), so the extra cost over POT is bounded; without POT
    (or for diagrams too large for a dense matrix), to the sparse solve on the provably
    sufficient pruned graph. ``use_pot=False`` never calls POT (tests of the solver itself).
    """
    from ._certify import gain_violations_bucketed
    from ._dense import MAX_DENSE_ENTRIES, pot_available, pot_matching

    n, m = a.shape[0], b.shape[0]
    da = 0.5 * np.abs(a[:, 0] - a[:, 1])
    db = 0.5 * np.abs(b[:, 0] - b[:, 1])
    if n == 0 or m == 0:
        match = np.concatenate([np.stack([np.arange(n), np.full(n, -1)], 1),
                                np.stack([np.full(m, -1), np.arange(m)], 1)]).astype(np.int64)
        return math.fsum(np.concatenate([da, db]) ** q), match
    da_q, db_q = da**q, db**q
    tol = 1e-14 * max(float(da_q.max()), float(db_q.max()), 1e-300)
    dense_ok = use_pot and (n + 1) * (m + 1) <= MAX_DENSE_ENTRIES and pot_available()
    if dense_ok and n * m <= DIRECT_POT:
        # Measured: below this size the fast path's fixed set-up (trees, alignment, kernels) costs
        # more than POT itself, so the bound "never much slower than POT" needs POT here.
        col_of_row = pot_matching(a, b, q)
        if col_of_row is not None:
            return _total(a, b, da, db, q, col_of_row)
    if n * m <= SMALL_DENSE:
        # Small diagrams: every pair with a positive gain, one solve, no certificate needed.
        d = np.maximum(np.abs(a[:, None, 0] - b[None, :, 0]), np.abs(a[:, None, 1] - b[None, :, 1])) ** q
        ia, ib = np.nonzero(d <= da_q[:, None] + db_q[None, :])
        col_of_row = _solve_rect(a, b, da_q, db_q, q, ia, ib, 1 << 62)[0]
        return _total(a, b, da, db, q, col_of_row)
    # Work bound of the fast path, in heap pops: POT's network simplex costs at least a few
    # operations per entry of the (n + 1) x (m + 1) matrix; this keeps the fast path a small
    # fraction of that (measured in benchmarks/ph.py).
    budget = int(POP_BUDGET * (n + 1) * (m + 1)) + 10 * (n + m) if dense_ok else 1 << 62
    ia, ib = _knn_candidates(a, b, da, db, q, k)
    if max_rounds > 0:
        la, lb = _line_candidates(a, b, q, line_width)
        ia, ib = np.concatenate([ia, la]), np.concatenate([ib, lb])
    col_of_row = None
    for _ in range(max_rounds):
        key = _unique_keys(ia * m + ib)
        ia, ib = key // m, key % m
        col, u, v, pops, ok = _solve_rect(a, b, da_q, db_q, q, ia, ib, budget)
        budget -= pops
        if not ok:
            break
        # Reduced cost of a pair: d^q - db_j^q - u_i - v_j; in the kernel's terms alpha = u, beta = db^q + v.
        vi, vj = gain_violations_bucketed(a, b, da_q, db_q, q, da_q - u, v[:m], tol, 16, 16)
        if vi.size == 0:
            col_of_row = col
            break
        budget -= vi.size
        ia, ib = np.concatenate([ia, vi]), np.concatenate([ib, vj])
    if col_of_row is None and dense_ok:
        col_of_row = pot_matching(a, b, q)
    if col_of_row is None:
        ia, ib, _ = _candidates(a, b, da, db, q)
        col_of_row, _, _, _, ok = _solve_rect(a, b, da_q, db_q, q, ia, ib, 1 << 62)
        if not ok:  # cannot happen: every row has its own diagonal column
            raise RuntimeError("internal error: the diagram assignment found no complete matching")
    return _total(a, b, da, db, q, col_of_row)


def _total(a, b, da, db, q, c):
    """Cost ``sum cost^q`` (summed again from the coordinates) and matching of an assignment."""
    n, m = a.shape[0], b.shape[0]
    ra = np.arange(n)
    to_b = c < m
    matched = np.stack([ra[to_b], c[to_b]], axis=1)
    pair_cost = np.max(np.abs(a[matched[:, 0]] - b[matched[:, 1]]), axis=1) ** q
    a_diag = ra[~to_b]
    b_diag = np.setdiff1d(np.arange(m), matched[:, 1])
    total = math.fsum(np.concatenate([pair_cost, da[a_diag] ** q, db[b_diag] ** q]))
    match = np.concatenate([matched, np.stack([a_diag, np.full(a_diag.size, -1)], 1),
                            np.stack([np.full(b_diag.size, -1), b_diag], 1)]).astype(np.int64)
    return total, match


def wasserstein(a, b, order: float = 2.0, *, essential: str = "finite", method: str = "exact",
                delta: float = 0.01, matching: bool = False):
    """Wasserstein distance of degree ``order`` between two diagrams (L-infinity ground metric).

    Parameters
    ----------
    a, b : PersistenceDiagram or array of shape (P, 2)
        Arrays hold ``(B, D)`` rows; a death of ``+inf`` marks an essential class (with
        ``essential="finite"`` it is read as death 0, as in a PersistenceDiagram).
    order : float
        Degree ``q >= 1`` (SPEC: 2).
    essential : {"finite", "separate"}
        How essential classes are matched (module docstring).
    method : {"exact", "hera"}
        ``"exact"``: optimal assignment (default). ``"hera"``: GUDHI's hera, approximate with
        relative error at most ``delta`` (needs the optional package ``gudhi``).
    delta : float
        Relative error bound passed to hera.
    matching : bool
        Also return the optimal matching of the finite parts (exact method only), an ``(K, 2)``
        array of index pairs into the finite points of ``a`` and ``b``, ``-1`` for the diagonal.

    Returns
    -------
    float, or (float, ndarray) with ``matching=True``
    """
    q = _check_order(order)
    if method not in METHODS:
        raise ConfigError(f"method = {method!r}; allowed: {', '.join(map(repr, METHODS))}")
    fa, ea = _split(a, essential)
    fb, eb = _split(b, essential)
    ess = _essential_part(ea, eb, q)
    if method == "hera":
        if matching:
            raise ConfigError("matching=True needs method='exact'")
        if not (delta > 0 and math.isfinite(delta)):
            raise ConfigError(f"delta = {delta!r}; hera's relative error bound must be positive")
        try:
            from gudhi.hera import wasserstein_distance as hera_wasserstein
        except ImportError:
            raise ConfigError("method='hera' needs the optional package gudhi (pip install gudhi)") from None
        if math.isinf(ess):
            return math.inf
        w = float(hera_wasserstein(fa, fb, order=q, internal_p=np.inf, delta=delta))
        return (w**q + ess) ** (1.0 / q)
    total, match = _exact_matching(fa, fb, q)
    value = math.inf if math.isinf(ess) else (total + ess) ** (1.0 / q)
    return (value, match) if matching else value


def bottleneck(a, b, *, essential: str = "finite") -> float:
    """Exact bottleneck distance (L-infinity ground metric, diagonal allowed).

    Binary search over the candidate values (pair distances passing ``|a - b| <= max(delta_a,
    delta_b)`` and distances to the diagonal) with a perfect-matching test (Hopcroft-Karp) on the
    sparse graph of the module docstring.

    Parameters
    ----------
    a, b : PersistenceDiagram or array of shape (P, 2)
    essential : {"finite", "separate"}

    Returns
    -------
    float
    """
    fa, ea = _split(a, essential)
    fb, eb = _split(b, essential)
    ess = _essential_part(ea, eb, None)
    if math.isinf(ess):
        return math.inf
    n, m = fa.shape[0], fb.shape[0]
    da = 0.5 * np.abs(fa[:, 0] - fa[:, 1])
    db = 0.5 * np.abs(fb[:, 0] - fb[:, 1])
    if n == 0 or m == 0:
        return max(float(np.concatenate([da, db, [0.0]]).max()), ess)
    ia, ib, dist = _candidates(fa, fb, da, db, None)
    values = np.unique(np.concatenate([dist, da, db]))
    rows = np.concatenate([ia, np.arange(n), n + np.arange(m), n + ib])
    cols = np.concatenate([ib, m + np.arange(n), np.arange(m), m + ia])
    edge_value = np.concatenate([dist, da, db, dist])

    def feasible(t: float) -> bool:
        keep = edge_value <= t
        g = coo_matrix((np.ones(int(keep.sum()), np.int8), (rows[keep], cols[keep])),
                       shape=(n + m, n + m)).tocsr()
        return bool(np.all(maximum_bipartite_matching(g, perm_type="column") >= 0))

    lo, hi = 0, values.size - 1  # all points to the diagonal is feasible at values.max()
    while lo < hi:
        mid = (lo + hi) // 2
        if feasible(values[mid]):
            hi = mid
        else:
            lo = mid + 1
    return max(float(values[lo]), ess)
