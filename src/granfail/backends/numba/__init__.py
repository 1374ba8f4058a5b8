"""Native DEM backend compiled with Numba (registered as ``"numba"``)."""

from .simulator import NumbaSimulator

__all__ = ["NumbaSimulator"]
