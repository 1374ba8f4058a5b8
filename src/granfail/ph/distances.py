"""Exact Wasserstein and bottleneck distances between persistence diagrams.

Conventions (SPEC section 6): the ground metric is L-infinity, ``|p - q| = max(|B - B'|, |D - D'|)``;
a point can instead be matched to the diagonal at cost ``|B - D| / 2`` (its L-infinity distance to
the diagonal); ``d_Wq = (min over matchings of sum cost^q)^(1/q)``.

Essential points (``essential="finite"``, the default) are the points ``(B, 0)`` of the filtration
truncated at weight 0, where it ends (all forces are >= 0), and are matched like every other point.
With ``essential="separate"`` they are points at infinite death: they can only be matched to each
other, by birth (sorted order, optimal on a line), and the distance is infinite when the two
diagrams have different numbers of them.

The exact algorithm is an optimal assignment on a sparse graph (LAPJVsp, through SciPy). It is
exact because of two facts about optimal matchings:

1. A pair ``(a, b)`` with ``|a - b|^q > delta_a^q + delta_b^q`` is never needed: sending both to the
   diagonal is cheaper. Only the pairs passing this test are candidate edges (found with a k-d tree
   in the L-infinity metric), which for nearby diagrams (consecutive snapshots) is a few per point.
2. In the usual square formulation (each diagram plus a diagonal copy of the other), the zero-cost
   block joining the diagonal copies is dense, but an optimal solution that matches the pairs ``S``
   can always complete the diagonal block with the transposes of ``S``; so that block needs only
   the transposes of the candidate edges.

The sparse problem therefore has the same optimum as the full one. The reported value is summed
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


def _solve_sparse(a, b, da, db, q, ia, ib, diag_i, diag_j, warm=None):
    """Optimal assignment of the square sparse formulation.

    Rows: points of ``a``, then diagonal copies of the points of ``b``; columns: points of ``b``,
    then diagonal copies of the points of ``a``. Returns the column of each row and the duals
    ``(u, v)``.
    """
    from ._lap import diagram_csr, row_duals, sparse_lap

    n, m = a.shape[0], b.shape[0]
    if ia.size > 1 and not np.all(ia[1:] * m + ib[1:] > ia[:-1] * m + ib[:-1]):
        key = _unique_keys(ia * m + ib)
        ia, ib = key // m, key % m
    if diag_i.size:
        dkey = _unique_keys(np.concatenate([ia, diag_i]) * m + np.concatenate([ib, diag_j]))
        dpi, dpj = dkey // m, dkey % m
    else:
        dpi, dpj = ia, ib
    dist = np.max(np.abs(a[ia] - b[ib]), axis=1)
    indptr, indices, cost = diagram_csr(n, m, ia.astype(np.int64), ib.astype(np.int64), dist**q,
                                        da**q, db**q, dpi.astype(np.int64), dpj.astype(np.int64))
    if warm is None:
        z = np.zeros(n + m, np.int64)
        col_of_row, v, ok = sparse_lap(indptr, indices, cost, n + m, False, z, z.astype(float))
    else:
        col_of_row, v, ok = sparse_lap(indptr, indices, cost, n + m, True, warm[0], warm[1])
    if not ok:  # cannot happen: all points to the diagonal is always a perfect matching
        raise RuntimeError("internal error: the sparse diagram-matching graph has no perfect matching")
    # Implied row duals: the matched edges are tight.
    u = row_duals(indptr, indices, cost, col_of_row, v)
    return col_of_row, u, v


def _residual_graph(n, m, ia, ib, gain, matched_a, matched_b, pair_matched):
    """CSR arcs of the residual graph of :mod:`granfail.ph._certify` (node 0 is the hub)."""
    A = 1 + np.arange(n)
    B = 1 + n + np.arange(m)
    free_a, free_b = matched_a < 0, matched_b < 0
    hub_a = np.where(free_a, 0, A), np.where(free_a, A, 0)
    hub_b = np.where(free_b, B, 0), np.where(free_b, 0, B)
    src = np.concatenate([hub_a[0], hub_b[0], np.where(pair_matched, 1 + n + ib, 1 + ia)])
    dst = np.concatenate([hub_a[1], hub_b[1], np.where(pair_matched, 1 + ia, 1 + n + ib)])
    cost = np.concatenate([np.zeros(n + m), np.where(pair_matched, gain, -gain)])
    order = np.argsort(src, kind="stable")
    indptr = np.zeros(n + m + 2, np.int64)
    np.cumsum(np.bincount(src, minlength=n + m + 1), out=indptr[1:])
    return indptr, dst[order].astype(np.int64), cost[order]


def _warm_potentials(n, m, col_of_row, u, v, da_q, db_q):
    """Residual-graph potentials ``(hub, a, b)`` derived from the assignment duals.

    In max-gain form the duals are ``y_i = da_i^q - u_i + U`` and ``z_j = db_j^q - v_j - U``
    (potentials ``y`` for the points of ``a``, ``-z`` for those of ``b``, 0 for the hub), with the
    constant ``U`` that the sparse diagonal block leaves free; they are only a warm start, the
    search of :func:`granfail.ph._certify.potentials` repairs what they miss.
    """
    ma = col_of_row[:n] < m
    mb = np.zeros(m, bool)
    mb[col_of_row[:n][ma]] = True
    ua, vb = u[:n], v[:m]
    lo = max(np.max(db_q[~mb] - vb[~mb], initial=-np.inf), np.max(ua[ma] - da_q[ma], initial=-np.inf))
    hi = min(np.min(ua[~ma] - da_q[~ma], initial=np.inf), np.min(db_q[mb] - vb[mb], initial=np.inf))
    U = 0.5 * (lo + hi) if np.isfinite(lo) and np.isfinite(hi) else (lo if np.isfinite(lo) else hi)
    U = 0.0 if not np.isfinite(U) else U
    return np.concatenate([[0.0], da_q - ua + U, -(db_q - vb - U)])


def _exact_matching(a: np.ndarray, b: np.ndarray, q: float, k: int = 24,
                    max_rounds: int = 12) -> tuple[float, np.ndarray]:
    """Optimal total cost ``sum cost^q`` and the matching (rows ``[ia, ib]``, -1 = diagonal).

    Solves on the k-nearest-neighbour candidate graph, then proves optimality on the full
    problem with the certificate of :mod:`granfail.ph._certify`; the pairs that violate it are
    added to the candidates and the assignment is solved again. If no proof is reached in
    ``max_rounds``, it solves on the provably sufficient pruned graph instead.
    """
    from ._certify import gain_violations_bucketed, potentials

    n, m = a.shape[0], b.shape[0]
    da = 0.5 * np.abs(a[:, 0] - a[:, 1])
    db = 0.5 * np.abs(b[:, 0] - b[:, 1])
    if n == 0 or m == 0:
        match = np.concatenate([np.stack([np.arange(n), np.full(n, -1)], 1),
                                np.stack([np.full(m, -1), np.arange(m)], 1)]).astype(np.int64)
        return math.fsum(np.concatenate([da, db]) ** q), match
    da_q, db_q = da**q, db**q
    tol = 1e-12 * max(float(da_q.max()), float(db_q.max()), 1e-300)
    ia, ib = _knn_candidates(a, b, da, db, q, k)
    empty = np.zeros(0, np.int64)
    certified = False
    warm = None
    for _ in range(max_rounds):
        key = _unique_keys(ia * m + ib)
        ia, ib = key // m, key % m
        col_of_row, u, v = _solve_sparse(a, b, da, db, q, ia, ib, empty, empty, warm)
        warm = (col_of_row, v)
        matched_a = np.where(col_of_row[:n] < m, col_of_row[:n], -1)
        matched_b = np.full(m, -1, np.int64)
        matched_b[matched_a[matched_a >= 0]] = np.flatnonzero(matched_a >= 0)
        gain = da_q[ia] + db_q[ib] - np.max(np.abs(a[ia] - b[ib]), axis=1) ** q
        indptr, indices, cost = _residual_graph(n, m, ia, ib, gain, matched_a, matched_b,
                                                matched_a[ia] == ib)
        start = _warm_potentials(n, m, col_of_row, u, v, da_q, db_q)
        pi, ok = potentials(indptr, indices, cost, n + m + 1, start, 1000)
        if not ok:  # cannot happen for an optimal assignment; take the safe path
            break
        vi, vj = gain_violations_bucketed(a, b, da_q, db_q, q, pi[1:1 + n], pi[1 + n:], tol, 32, 16)
        if vi.size == 0:
            certified = True
            break
        ia, ib = np.concatenate([ia, vi]), np.concatenate([ib, vj])
    if not certified:
        ia, ib, _ = _candidates(a, b, da, db, q)
        col_of_row = _solve_sparse(a, b, da, db, q, ia, ib, empty, empty)[0]
    c = col_of_row
    # Rows 0..n-1 are the points of a: matched to b (col < m) or to the diagonal.
    ra, ca = np.arange(n), c[:n]
    to_b = ca < m
    matched = np.stack([ra[to_b], ca[to_b]], axis=1)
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
