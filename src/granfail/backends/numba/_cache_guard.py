"""Keep Numba's on-disk cache of this package's kernels in step with their sources.

Numba's cache checks only the source file of a cached function, not the files of the functions
it inlines: after an edit of :mod:`.contact_law`, the cached step of :mod:`.step` would still
run the old contact law. So the kernels' sources are hashed together, and when the hash differs
from the one stamped beside the cache, the package's cache files are deleted (they are rebuilt
by the next compile). Hashing the ~40 KB of sources costs well under a millisecond per import.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

#: The modules that hold compiled (cached) kernels; any edit of one invalidates them all.
KERNEL_MODULES = ("atomics", "branchless", "cycles", "codes", "contact_law", "stores", "pair_lanes", "wall_lanes", "neighbours", "step")
STAMP_NAME = "granfail-kernels.sha256"


def sources_digest(package_dir: Path, modules: tuple[str, ...] = KERNEL_MODULES) -> str:
    """SHA-256 of the kernel modules' sources, in a fixed order."""
    h = hashlib.sha256()
    for name in modules:
        h.update(name.encode() + b"\0" + (package_dir / f"{name}.py").read_bytes() + b"\0")
    return h.hexdigest()


def clear_stale_cache(package_dir: Path, modules: tuple[str, ...] = KERNEL_MODULES) -> bool:
    """Delete the package's Numba cache files if the kernels' sources changed since they were made.

    Returns True when files were deleted. Does nothing where the cache folder cannot be written
    (a read-only install, whose sources nobody edits) or the sources cannot be read.
    """
    cache = package_dir / "__pycache__"
    try:
        digest = sources_digest(package_dir, modules)
        stamp = cache / STAMP_NAME
        if stamp.is_file() and stamp.read_text().strip() == digest:
            return False
        removed = False
        for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            f.unlink(missing_ok=True)
            removed = True
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest + "\n")
        return removed
    except OSError:
        return False
