"""Persistent homology of force networks (SPEC section 6).

- :func:`diagrams` (and :func:`diagrams_from_arrays`): superlevel flag-complex filtration with
  ripser, returning one :class:`PersistenceDiagram` per dimension;
- :class:`PersistenceDiagram`: ``betti``, ``lifespans``, ``total_persistence``, ``count``,
  ``structure_size`` (``S_c``), ``plot``;
- :func:`wasserstein` (exact degree-2 by default, L-infinity ground metric) and :func:`bottleneck`;
- :func:`analyse_run`: the time-series table of a run, :func:`write_table` into an HDF5 group.
"""

from .diagram import PersistenceDiagram
from .distances import bottleneck, wasserstein
from .filtration import diagrams, diagrams_from_arrays, flag_diagrams
from .ranges import BIRTH_RANGES, BirthRange
from .timeseries import Table, analyse_run, write_table

__all__ = ["BIRTH_RANGES", "BirthRange", "PersistenceDiagram", "Table", "analyse_run", "bottleneck",
           "diagrams", "diagrams_from_arrays", "flag_diagrams", "wasserstein", "write_table"]
