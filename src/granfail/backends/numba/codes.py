"""Status and error codes the compiled kernels of the Numba backend return, and wall shapes."""

# statuses in order of precedence (the kernels combine them with max)

STATUS_DONE = 0
STATUS_REBUILD = 1
STATUS_ERROR = 2

ERR_NONE = 0
ERR_NONFINITE = 1
ERR_OVERLAP = 2
ERR_COINCIDENT = 3
ERR_THROUGH_WALL = 4
FLAG_REBUILD = -1  # not an error: the next drift leaves the neighbour list's validity region

WALL_PLANE = 0
WALL_CYLINDER = 1
