"""Native DEM backend compiled with Numba (registered as ``"numba"``)."""

from pathlib import Path

from .threading_layer import prefer_openmp

# GNU OpenMP first, before any kernel can run (see .threading_layer); a user's
# NUMBA_THREADING_LAYER or NUMBA_THREADING_LAYER_PRIORITY still wins.
prefer_openmp()

from ._cache_guard import clear_stale_cache  # noqa: E402

clear_stale_cache(Path(__file__).resolve().parent)  # before any kernel module is imported

from .simulator import NumbaSimulator  # noqa: E402

__all__ = ["NumbaSimulator"]
