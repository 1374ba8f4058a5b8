"""Exact Wasserstein and bottleneck distances between persistence diagrams.

Conventions (SPEC section 6): the ground metric is L-infinity, ``|p - q| = max(|B - B'|, |D - D'|)``;
a point can instead be matched to the diagonal at cost ``|B - D| / 2`` (its L-infinity distance to
the diagonal); ``d_Wq = (min over matchings of sum cost^q)^(1/q)``.

Essential points (``essential="finite"``, the default) are the points ``(B, 0)`` of the filtration
truncated at weight 0, where it ends (all forces are >= 0), and are matched like every other point.
With ``essential="separate"`` they are points at infinite death: they can only be matched to each
other, by birth (sorted order, optimal on a line), and the distance is infinite when the two
diagrams have different numbers of them.

The exact Wasserstein algorithm (:mod:`granfail.ph._exact`) is a maximum-gain matching on a
sparse candidate graph, warm-started from the optimal alignment of the points on ``D = 0`` and
proven optimal for the full problem by its duals, within a work bound past which POT's exact
solver takes over (its cost is then POT's plus the bounded fast path). It rests on one fact about
optimal matchings: a pair ``(a, b)`` with ``|a - b|^q > delta_a^q + delta_b^q`` is never needed
(sending both to the diagonal is no dearer). The reported value is summed again from the
original coordinates of the optimal matching.
"""

from __future__ import annotations

import math

import numpy as np
from ..errors import ConfigError
from ._bottleneck import bottleneck_finite
from ._exact import exact_matching as _exact_matching
from .diagram import PersistenceDiagram

ESSENTIAL_MODES: tuple[str, ...] = ("finite", "separate")
METHODS: tuple[str, ...] = ("exact", "hera")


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
        if essential == "finite" and np.isfinite(p).all():
            return p, np.zeros(0)  # the common case, without the per-column checks below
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


def _essential_part(ea: np.ndarray, eb: np.ndarray, q: float | None) -> float:
    """Cost (sum of ``|B - B'|^q``, or the max for the bottleneck) of matching sorted essential births."""
    if ea.size == 0 and eb.size == 0:
        return 0.0  # the common case (essential="finite"), without NumPy calls
    if ea.size != eb.size:
        return math.inf
    diff = np.abs(ea - eb)
    if q is None:
        return float(diff.max()) if diff.size else 0.0
    return math.fsum(diff**q)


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
    total, match = _exact_matching(fa, fb, q, want_match=matching)
    value = math.inf if math.isinf(ess) else (total + ess) ** (1.0 / q)
    return (value, match) if matching else value


def bottleneck(a, b, *, essential: str = "finite") -> float:
    """Exact bottleneck distance (L-infinity ground metric, diagonal allowed).

    The least ``t`` at which the points farther than ``t`` from the diagonal can all be matched
    within ``t``: a lower bound from nearest neighbours, doubling, then a binary search over the
    pair and diagonal distances in between, each step two maximum matchings on the pairs within
    ``t`` (:mod:`granfail.ph._bottleneck`).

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
    return max(float(bottleneck_finite(np.ascontiguousarray(fa), np.ascontiguousarray(fb))), ess)
