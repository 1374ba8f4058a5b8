"""granfail: DEM pull-out of a buried intruder and the persistent homology of its force network.

Main entry points
-----------------
- :class:`Scene` and :mod:`granfail.scenes` (what exists),
- :class:`Simulator` (``Simulator.create("numba", scene, dt=...)``) and :class:`SimulatorOptions`,
- :class:`Snapshot` (backend-independent state),
- :mod:`granfail.network` and :mod:`granfail.ph` (force networks and persistent homology).
"""

from .errors import (BackendNotAvailableError, ConfigError, GranfailError, NumericalBlowUpError,
                     StabilityError)
from .scene import (Bodies, CylinderWall, ExternalForce, Material, PairProperties, PlaneWall, Scene,
                    Sphere)
from .simulator import (Simulator, SimulatorOptions, StabilityReport, available_backends,
                        get_backend, register_backend, stability_report)
from .snapshot import KIND_BEAD, KIND_INTRUDER, KIND_NAMES, ContactSet, Snapshot

__version__ = "0.1.0"

__all__ = [
    "BackendNotAvailableError", "Bodies", "ConfigError", "ContactSet", "CylinderWall", "ExternalForce",
    "GranfailError", "KIND_BEAD", "KIND_INTRUDER", "KIND_NAMES", "Material", "NumericalBlowUpError",
    "PairProperties", "PlaneWall", "Scene", "Simulator", "SimulatorOptions", "Snapshot", "Sphere",
    "StabilityError", "StabilityReport", "available_backends", "get_backend", "register_backend",
    "stability_report",
]
