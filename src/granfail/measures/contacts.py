"""Contact-force statistics of one snapshot, and the fraction of contacts that broke.

The averages run over the body-body contacts (bead-bead and bead-intruder), as SPEC section 5
asks; body-wall contacts are excluded.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from ..snapshot import Snapshot


@dataclass(frozen=True)
class ContactStats:
    """Averages over the body-body contacts of one snapshot (forces in N).

    Attributes
    ----------
    n_contacts : int
    normal_mean : float
        ``F_n,a``, mean normal force magnitude (NaN without contacts).
    tangential_mean : float
        ``F_t,a``, mean tangential force magnitude.
    ratio_mean : float
        Mean of the per-contact ratio ``F_t / F_n`` (contacts with ``F_n > 0`` only).
    sliding_fraction : float
        ``N_s``, fraction of contacts at the Coulomb limit.
    """

    n_contacts: int
    normal_mean: float
    tangential_mean: float
    ratio_mean: float
    sliding_fraction: float


def contact_stats(snap: Snapshot) -> ContactStats:
    """``F_n,a``, ``F_t,a``, mean ``F_t/F_n`` and ``N_s`` of a snapshot's body-body contacts."""
    c = snap.contacts
    m = len(c)
    if m == 0:
        nan = float("nan")
        return ContactStats(0, nan, nan, nan, nan)
    fn = c.normal_magnitude
    ft = c.tangential_magnitude
    pos = fn > 0.0
    # A contact with zero normal force (just touching) has no defined ratio; it is left out
    # rather than counted as infinite.
    ratio = float(np.mean(ft[pos] / fn[pos])) if pos.any() else float("nan")
    return ContactStats(m, float(fn.mean()), float(ft.mean()), ratio, float(np.mean(c.sliding)))


def contact_pairs(snap: Snapshot) -> np.ndarray:
    """Body-body contacts as sorted int64 keys ``i * N + j`` (``i < j``), for set comparisons.

    Keys are only comparable between snapshots with the same bodies (no insertion or removal
    in between), which holds during relax and pull.
    """
    c = snap.contacts
    lo = np.minimum(c.i, c.j).astype(np.int64)
    hi = np.maximum(c.i, c.j).astype(np.int64)
    return np.unique(lo * np.int64(snap.n_bodies) + hi)


def broken_fraction(start: np.ndarray, later: list[np.ndarray]) -> float:
    """Fraction of the contacts in ``start`` missing from at least one of the ``later`` sets.

    Parameters
    ----------
    start : ndarray of int64
        Contact keys (see :func:`contact_pairs`) at the start of a window.
    later : list of ndarray
        Contact keys at the later samples of the window, in order.

    Returns
    -------
    float
        ``N_b`` of the window; NaN when ``start`` is empty.
    """
    if start.size == 0:
        return float("nan")
    broken = np.zeros(start.size, bool)
    for keys in later:
        broken |= ~np.isin(start, keys, assume_unique=True)
    return float(broken.mean())


class BrokenContactWindow:
    """Accumulates ``N_b`` over consecutive windows of fixed duration while a run goes.

    Feed it the contact keys of every sample with :meth:`feed`; when a window closes it
    returns that window's broken fraction, and the current contacts open the next window.
    Its state is plain arrays and floats (:meth:`state`, :meth:`from_state`), so a run's
    checkpoint can carry it.

    Parameters
    ----------
    window : float
        Window duration in s.
    """

    def __init__(self, window: float) -> None:
        if not window > 0:
            raise ValueError(f"window = {window!r} must be > 0")
        self.window = float(window)
        self.start_time = float("nan")
        self.start_keys = np.zeros(0, np.int64)
        self.broken = np.zeros(0, bool)
        self.last = float("nan")

    def feed(self, time: float, keys: np.ndarray) -> float | None:
        """Add a sample; returns ``N_b`` of the window it closed, or None."""
        if not np.isfinite(self.start_time):
            self._open(time, keys)
            return None
        if self.start_keys.size:
            self.broken |= ~np.isin(self.start_keys, keys, assume_unique=True)
        if time - self.start_time >= self.window * (1.0 - 1e-9):
            value = float(self.broken.mean()) if self.start_keys.size else float("nan")
            self.last = value
            self._open(time, keys)
            return value
        return None

    def _open(self, time: float, keys: np.ndarray) -> None:
        self.start_time = float(time)
        self.start_keys = np.asarray(keys, np.int64).copy()
        self.broken = np.zeros(self.start_keys.size, bool)

    def state(self) -> dict[str, np.ndarray | float]:
        return {"window": self.window, "start_time": self.start_time, "start_keys": self.start_keys,
                "broken": self.broken, "last": self.last}

    @classmethod
    def from_state(cls, state: Mapping[str, np.ndarray | float]) -> "BrokenContactWindow":
        obj = cls(float(state["window"]))
        obj.start_time = float(state["start_time"])
        obj.start_keys = np.asarray(state["start_keys"], np.int64)
        obj.broken = np.asarray(state["broken"], bool)
        obj.last = float(state["last"])
        return obj
