"""Measurements of SPEC section 5 from snapshots (backend-independent).

- :mod:`.contacts`: contact-force averages, sliding and broken fractions;
- :mod:`.packing`: bed height, packing fraction and the stress state of a packing;
- :mod:`.series`: one time-series sample per snapshot and the windowed averages over a run;
- :mod:`.maps`: angle-averaged (r, z) maps of the inter-particle forces.

All functions take SI snapshots and return SI values; reduced units are applied by
:class:`granfail.units.Scales` at the edges.
"""

from .contacts import BrokenContactWindow, ContactStats, broken_fraction, contact_pairs, contact_stats
from .maps import ForceMaps, force_maps
from .packing import PackingReport, bed_height, packing_report, slab_volume, stress_state
from .series import SAMPLE_FIELDS, running_average, sample_snapshot, windowed_series

__all__ = ["BrokenContactWindow", "ContactStats", "ForceMaps", "PackingReport", "SAMPLE_FIELDS", "bed_height", "broken_fraction",
           "contact_pairs", "contact_stats", "force_maps", "packing_report", "running_average",
           "sample_snapshot", "slab_volume", "stress_state", "windowed_series"]
