"""Edge weights of a force network: which force, and how it is normalised.

SPEC section 6: the weight of a contact is its normal force magnitude (tangential magnitude as
an alternative), divided by the snapshot's mean normal force ``F_n,a`` unless the caller asks
for raw forces. ``F_n,a`` is the mean over body-body contacts (particle-particle and
particle-intruder, SPEC section 5), whatever weight is chosen and whatever region is analysed,
so that slabs and weight choices share one force scale.
"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError

#: Allowed weight choices.
WEIGHTS: tuple[str, ...] = ("normal", "tangential", "total")


def check_weight(weight: str) -> str:
    """Validate a weight name (``"normal"``, ``"tangential"`` or ``"total"``)."""
    if weight not in WEIGHTS:
        raise ConfigError(f"weight = {weight!r}; allowed: {', '.join(map(repr, WEIGHTS))}")
    return weight


def contact_magnitudes(normal_force: np.ndarray, tangential_force: np.ndarray, weight: str) -> np.ndarray:
    """Force magnitude per contact for one weight choice.

    Parameters
    ----------
    normal_force, tangential_force : ndarray, shape (M, 3)
    weight : {"normal", "tangential", "total"}
        ``"total"`` is the magnitude of the vector sum ``F_n + F_t``.

    Returns
    -------
    ndarray of float64, shape (M,)
    """
    check_weight(weight)
    fn = np.asarray(normal_force, dtype=np.float64).reshape(-1, 3)
    ft = np.asarray(tangential_force, dtype=np.float64).reshape(-1, 3)
    if weight == "normal":
        return np.linalg.norm(fn, axis=1)
    if weight == "tangential":
        return np.linalg.norm(ft, axis=1)
    return np.linalg.norm(fn + ft, axis=1)


def check_magnitudes(values: np.ndarray, what: str = "force") -> np.ndarray:
    """Reject NaN, infinite or negative force magnitudes, naming the first offender."""
    v = np.asarray(values, dtype=np.float64)
    bad = ~np.isfinite(v)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise ConfigError(f"{what} of contact {k} is {float(v[k])!r}; forces must be finite "
                          f"({int(bad.sum())} non-finite value(s) in all)")
    neg = v < 0
    if np.any(neg):
        k = int(np.flatnonzero(neg)[0])
        raise ConfigError(f"{what} of contact {k} is {float(v[k])!r}; force magnitudes must be >= 0 "
                          f"({int(neg.sum())} negative value(s) in all)")
    return v


def normalisation_scale(normalise: str | float, reference: np.ndarray, *, mean_name: str) -> float:
    """The divisor applied to raw magnitudes.

    Parameters
    ----------
    normalise : str or float
        ``mean_name`` (divide by the mean of ``reference``), ``"raw"`` (divide by 1), or a
        positive number used as the force scale (e.g. ``F_0`` of SPEC section 4).
    reference : ndarray
        Magnitudes whose mean is the scale (the body-body normal forces of a snapshot).
    mean_name : str
        The name under which the mean is accepted (``"mean_normal"`` or ``"mean"``).

    Returns
    -------
    float
        The scale; 1.0 for an empty reference (nothing to normalise).
    """
    if isinstance(normalise, str):
        if normalise == "raw":
            return 1.0
        if normalise != mean_name:
            raise ConfigError(f"normalise = {normalise!r}; allowed: {mean_name!r}, 'raw' or a positive number")
        ref = np.asarray(reference, dtype=np.float64)
        if ref.size == 0:
            return 1.0
        mean = float(ref.mean())
        if not mean > 0:
            raise ConfigError(f"cannot normalise by the mean force: it is {mean!r} (all contacts carry "
                              "zero force); use normalise='raw' or give a positive scale")
        return mean
    try:
        s = float(normalise)
    except (TypeError, ValueError):
        raise ConfigError(f"normalise = {normalise!r}; allowed: {mean_name!r}, 'raw' or a positive number") from None
    if not (np.isfinite(s) and s > 0):
        raise ConfigError(f"normalise = {normalise!r}; a force scale must be positive and finite")
    return s
