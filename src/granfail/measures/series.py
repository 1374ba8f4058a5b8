"""Time-series samples of SPEC section 5 and their windowed averages.

A run records one *raw sample* per sampling interval (:func:`sample_snapshot`): instantaneous
values taken from a snapshot. :func:`windowed_series` then turns the raw columns into the
reported series: trailing running averages over windows set in time units (``sqrt(D_i/g)``),
``F_w`` over about 0.13 time units and the other averages over a window of the caller's choice.
``N_b`` needs the contact sets of every sample, so it is accumulated while the run goes
(:class:`BrokenContactWindow`) and recorded with the raw samples.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from ..snapshot import Snapshot
from .contacts import contact_stats

#: Raw sample columns, in the order they are stored (SI units).
SAMPLE_FIELDS: tuple[str, ...] = (
    "time",            # simulated time (s)
    "step",            # step count
    "F_p",             # pull force excluding the intruder's weight (N)
    "z_intruder",      # intruder centre height (m)
    "vz_intruder",     # intruder vertical velocity (m/s)
    "F_w",             # z-force of the bodies on the side wall (N; negative = pushed down)
    "F_floor",         # z-force of the bodies on the floor (N)
    "F_n_a",           # mean normal force of body-body contacts (N)
    "F_t_a",           # mean tangential force (N)
    "Ft_over_Fn",      # mean per-contact F_t / F_n
    "N_s",             # fraction of sliding contacts
    "N_b",             # fraction of contacts broken in the last completed N_b window (NaN before)
    "E_k",             # translational kinetic energy of the beads (J)
    "E_p",             # potential energy of the beads above the floor (J)
    "Ek_over_Ep",
    "n_contacts",
)


def sample_snapshot(snap: Snapshot, pull_force: float, *, side: str = "side", floor: str = "floor",
                    intruder: str = "intruder", broken: float = float("nan")) -> dict[str, float]:
    """One raw sample (the :data:`SAMPLE_FIELDS`) of a snapshot.

    Parameters
    ----------
    snap : Snapshot
    pull_force : float
        ``F_p`` at the snapshot's time (N), as set by the protocol.
    broken : float
        ``N_b`` of the last completed window, supplied by the caller's accumulator.
    """
    ii = snap.index_of(intruder)
    stats = contact_stats(snap)
    beads = snap.kind_mask("bead")
    ek = snap.translational_kinetic_energy(beads)
    ep = snap.potential_energy(beads, z_ref=0.0)
    return {
        "time": float(snap.time), "step": float(snap.step), "F_p": float(pull_force),
        "z_intruder": float(snap.positions[ii, 2]), "vz_intruder": float(snap.velocities[ii, 2]),
        "F_w": float(snap.wall_forces[snap.wall_index(side), 2]),
        "F_floor": float(snap.wall_forces[snap.wall_index(floor), 2]),
        "F_n_a": stats.normal_mean, "F_t_a": stats.tangential_mean, "Ft_over_Fn": stats.ratio_mean,
        "N_s": stats.sliding_fraction, "N_b": float(broken), "E_k": ek, "E_p": ep,
        "Ek_over_Ep": ek / ep if ep > 0 else float("nan"), "n_contacts": float(stats.n_contacts),
    }


def running_average(t: np.ndarray, y: np.ndarray, window: float) -> np.ndarray:
    """Trailing average of ``y`` over the samples with time in ``(t_k - window, t_k]``.

    NaN samples are skipped; a window holding only NaN gives NaN. ``t`` must be non-decreasing.
    """
    t = np.asarray(t, float)
    y = np.asarray(y, float)
    if window <= 0:
        raise ValueError(f"window = {window!r} must be > 0")
    ok = np.isfinite(y)
    csum = np.concatenate([[0.0], np.cumsum(np.where(ok, y, 0.0))])
    ccount = np.concatenate([[0], np.cumsum(ok)])
    start = np.searchsorted(t, t - window, side="right")
    end = np.arange(1, t.size + 1)
    n = ccount[end] - ccount[start]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, (csum[end] - csum[start]) / np.maximum(n, 1), np.nan)


def windowed_series(raw: Mapping[str, np.ndarray], time_unit: float, *, fw_window: float = 0.13,
                    average_window: float = 0.13) -> dict[str, np.ndarray]:
    """Reported series from raw samples (SI values, windows in time units).

    Parameters
    ----------
    raw : mapping
        Columns of raw samples (at least ``time`` and the averaged fields).
    time_unit : float
        ``sqrt(D_i / g)`` in s.
    fw_window : float
        Window of the ``F_w`` average, in time units (SPEC: about 0.13).
    average_window : float
        Window of the running averages of the contact and energy series, in time units.

    Returns
    -------
    dict
        ``time``, ``F_p``, ``z_intruder`` as sampled; ``F_w`` averaged over ``fw_window``;
        ``F_n_a``, ``F_t_a``, ``Ft_over_Fn``, ``N_s``, ``Ek_over_Ep`` averaged over
        ``average_window``; ``N_b`` as accumulated per window.
    """
    t = np.asarray(raw["time"], float)
    out = {k: np.asarray(raw[k], float) for k in ("time", "F_p", "z_intruder", "N_b") if k in raw}
    out["F_w"] = running_average(t, raw["F_w"], fw_window * time_unit)
    for key in ("F_n_a", "F_t_a", "Ft_over_Fn", "N_s", "Ek_over_Ep"):
        if key in raw:
            out[key] = running_average(t, raw[key], average_window * time_unit)
    return out
