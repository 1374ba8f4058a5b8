"""The reporting scales of SPEC section 4, in one helper.

Everything inside granfail is SI; results are reported with length in units of the intruder
diameter ``D_i``, force in units of ``F_0`` (the weight of a cylinder of diameter and height
``D_i`` filled with the granular material at the bed's measured packing fraction) and time in
units of ``sqrt(D_i / g)``. :class:`Scales` converts in both directions.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .errors import ConfigError
from .scene import check_real


@dataclass(frozen=True)
class Scales:
    """Length, force and time scales of a run (SPEC section 4).

    Parameters
    ----------
    intruder_diameter : float
        ``D_i`` in m.
    bead_density : float
        Density of the bead material in kg/m^3.
    packing_fraction : float
        Measured solid fraction ``phi`` of the bed (averaged over the fills used), in (0, 1).
    g : float
        Magnitude of gravity in m/s^2.
    """

    intruder_diameter: float
    bead_density: float
    packing_fraction: float
    g: float = 9.81

    def __post_init__(self) -> None:
        check_real(self.intruder_diameter, "intruder_diameter", low=0.0, low_open=True)
        check_real(self.bead_density, "bead_density", low=0.0, low_open=True)
        check_real(self.g, "g", low=0.0, low_open=True)
        phi = check_real(self.packing_fraction, "packing_fraction", low=0.0, high=1.0, low_open=True)
        if phi >= 1.0:
            raise ConfigError(f"packing_fraction = {phi!r} must be < 1")

    @property
    def length(self) -> float:
        """``D_i`` in m."""
        return self.intruder_diameter

    @property
    def force(self) -> float:
        """``F_0 = rho phi g pi D_i^3 / 4`` in N."""
        return self.bead_density * self.packing_fraction * self.g * math.pi * self.intruder_diameter ** 3 / 4.0

    @property
    def time(self) -> float:
        """``sqrt(D_i / g)`` in s."""
        return math.sqrt(self.intruder_diameter / self.g)

    @property
    def velocity(self) -> float:
        """``sqrt(g D_i)`` in m/s (length over time scale)."""
        return math.sqrt(self.g * self.intruder_diameter)

    # Conversions: ``to_*`` takes SI and returns reduced units, ``from_*`` the reverse. They
    # work on floats and NumPy arrays alike.
    def to_length(self, x):
        return x / self.length

    def from_length(self, x):
        return x * self.length

    def to_force(self, f):
        return f / self.force

    def from_force(self, f):
        return f * self.force

    def to_time(self, t):
        return t / self.time

    def from_time(self, t):
        return t * self.time

    def to_dict(self) -> dict[str, float]:
        """The inputs and the derived scales, for reports."""
        out = asdict(self)
        out.update(length_m=self.length, force_N=self.force, time_s=self.time)
        return out


def time_unit(intruder_diameter: float, g: float = 9.81) -> float:
    """``sqrt(D_i / g)`` in s, for code that needs the time scale before the packing is known."""
    return math.sqrt(intruder_diameter / g)
