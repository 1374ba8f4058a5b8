"""Force networks of snapshots (SPEC section 6).

- :class:`ContactNetwork`: built with :meth:`ContactNetwork.from_snapshot` or
  :meth:`ContactNetwork.from_arrays`; networkx graph (:attr:`ContactNetwork.graph`) plus array
  view (``i``, ``j``, ``weights``); regions with :meth:`ContactNetwork.subset` and
  :meth:`ContactNetwork.slabs`.
- :mod:`granfail.network.synthetic`: random packings with realistic force distributions, for tests
  and benchmarks.
"""

from .contact_network import KIND_WALL, NODE_KIND_NAMES, ContactNetwork
from .rattlers import rattler_mask
from .regions import SPEC_SLAB_EDGES, slab_masks
from .weights import WEIGHTS

__all__ = ["ContactNetwork", "KIND_WALL", "NODE_KIND_NAMES", "SPEC_SLAB_EDGES", "WEIGHTS",
           "rattler_mask", "slab_masks"]
