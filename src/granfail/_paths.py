"""Output folders: made, or refused with a clear error, before anything is written into them."""

from __future__ import annotations

import os
from pathlib import Path

from .errors import ConfigError


def make_out_dir(out_dir: str | Path) -> Path:
    """The output folder ``out_dir``, created if missing; ConfigError when it cannot be one."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"output folder {str(out)!r} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"cannot create the output folder {str(out)!r}: {exc.strerror or exc}") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise ConfigError(f"output folder {str(out)!r} is not writable")
    return out
