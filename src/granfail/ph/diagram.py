"""Persistence diagrams of the superlevel force filtration, and the SPEC section 6 measures.

Superlevel convention: a class is born at the weight ``B`` at which it appears and dies at the
weight ``D < B`` at which it disappears; its lifespan is ``L = B - D``. Classes that never die
(one per connected component in dimension 0, loops never filled by triangles in dimension 1) get
``D = 0``, the end of the filtration, and are flagged in :attr:`PersistenceDiagram.essential`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .ranges import RangeLike, resolve_range


@dataclass(frozen=True, eq=False)
class PersistenceDiagram:
    """Points ``(B, D)`` of one homology dimension, in force units of the network's weights.

    Attributes
    ----------
    dim : int
        Homology dimension (0: clusters, 1: loops).
    births, deaths : ndarray of float64, shape (P,)
        ``births >= deaths``; essential points have death 0.
    essential : ndarray of bool, shape (P,)
        Classes that never die.
    edge_weights : ndarray, optional
        Weights of the network's edges, for the structure size :meth:`structure_size`.
    """

    dim: int
    births: np.ndarray
    deaths: np.ndarray
    essential: np.ndarray
    edge_weights: np.ndarray | None = None

    @classmethod
    def from_pairs(cls, dim: int, pairs: np.ndarray, edge_weights: np.ndarray | None = None) -> "PersistenceDiagram":
        """A diagram from ``(P, 2)`` birth-death pairs; a death of ``inf`` or ``nan`` marks an essential class.

        Parameters
        ----------
        dim : int
        pairs : array, shape (P, 2)
        edge_weights : array, optional

        Returns
        -------
        PersistenceDiagram
        """
        p = np.asarray(pairs, dtype=np.float64).reshape(-1, 2)
        ess = ~np.isfinite(p[:, 1])
        if np.any(~np.isfinite(p[:, 0])):
            raise ConfigError("births must be finite")
        deaths = np.where(ess, 0.0, p[:, 1])
        if np.any(deaths > p[:, 0]):
            k = int(np.flatnonzero(deaths > p[:, 0])[0])
            raise ConfigError(f"point {k} = {p[k].tolist()} dies above its birth; a superlevel diagram "
                              "needs death <= birth")
        return cls(int(dim), p[:, 0].copy(), deaths, ess, edge_weights)

    def __len__(self) -> int:
        return int(self.births.shape[0])

    @property
    def lifespans(self) -> np.ndarray:
        """``L = B - D`` of every point (essential points: ``B - 0``)."""
        return self.births - self.deaths

    def as_array(self, essential_death: float = 0.0) -> np.ndarray:
        """The points as a ``(P, 2)`` array, essential deaths set to ``essential_death`` (0 or inf)."""
        d = np.where(self.essential, essential_death, self.deaths)
        return np.stack([self.births, d], axis=1)

    def _theta(self, theta: float | np.ndarray) -> np.ndarray:
        t = np.asarray(theta, dtype=np.float64)
        if np.any(np.isnan(t)):
            raise ConfigError(f"theta = {theta!r} holds NaN")
        return t

    def betti(self, theta: float | np.ndarray) -> int | np.ndarray:
        """Betti number at threshold ``theta``: points born at or above it and not yet dead.

        A class is alive on the complex of the edges of weight ``>= theta`` when
        ``B >= theta > D``, or ``B >= theta`` for an essential class (it never dies).

        Parameters
        ----------
        theta : float or array

        Returns
        -------
        int or ndarray of int
        """
        t = self._theta(theta)
        alive = (self.births[None, :] >= t.reshape(-1, 1)) & (
            self.essential[None, :] | (self.deaths[None, :] < t.reshape(-1, 1)))
        out = alive.sum(axis=1)
        return int(out[0]) if t.ndim == 0 else out.reshape(t.shape)

    def structure_size(self, theta: float | np.ndarray) -> float | np.ndarray:
        """Mean structure size ``S_c(theta)``: contacts with weight ``>= theta`` per class alive at ``theta``.

        NaN where no class is alive (the ratio is undefined there).

        Parameters
        ----------
        theta : float or array

        Returns
        -------
        float or ndarray
        """
        if self.edge_weights is None:
            raise ConfigError("this diagram carries no edge weights; build it with granfail.ph.diagrams")
        t = self._theta(theta)
        w = np.sort(self.edge_weights)
        n_edges = w.size - np.searchsorted(w, t.reshape(-1), side="left")
        b = np.asarray(self.betti(t.reshape(-1)), dtype=np.float64)
        with np.errstate(invalid="ignore", divide="ignore"):
            s = np.where(b > 0, n_edges / np.where(b > 0, b, 1.0), np.nan)
        return float(s[0]) if t.ndim == 0 else s.reshape(t.shape)

    def _in_range(self, birth_range: RangeLike) -> np.ndarray:
        return resolve_range(birth_range).contains(self.births)

    def count(self, birth_range: RangeLike = None) -> int:
        """Number of generators with birth in a range (name, ``(lo, hi)`` = ``[lo, hi)``, or all)."""
        return int(self._in_range(birth_range).sum())

    def total_persistence(self, birth_range: RangeLike = None) -> float:
        """Total persistence ``TP = sum L`` over the points with birth in a range (essential included)."""
        return float(self.lifespans[self._in_range(birth_range)].sum())

    def plot(self, ax=None, **kwargs):
        """Plot the diagram with persim: death on x, birth on y; essential points (at death 0) ringed.

        Parameters
        ----------
        ax : matplotlib Axes, optional
        **kwargs
            Passed to :func:`persim.plot_diagrams`.

        Returns
        -------
        matplotlib Axes
        """
        import matplotlib.pyplot as plt
        from persim import plot_diagrams

        ax = ax if ax is not None else plt.gca()
        # persim draws sublevel diagrams (birth < death); swap axes to read (death, birth).
        pts = np.stack([self.deaths, self.births], axis=1)
        kwargs.setdefault("labels", [f"$H_{self.dim}$"])
        plot_diagrams([pts], ax=ax, **kwargs)
        if self.essential.any():
            ax.scatter(pts[self.essential, 0], pts[self.essential, 1], s=60, facecolors="none",
                       edgecolors="k", label="essential")
        ax.set_xlabel("death D")
        ax.set_ylabel("birth B")
        return ax
