"""One writer per run file: an exclusive lock that the operating system releases when its holder dies.

A run file has an owner while something writes to it (``run``, ``resume``, ``fork``, ``analyse``,
every point of a ``sweep``). The lock is a ``flock`` on a small file beside it, ``RUN.h5.lock``,
which also records who holds it (process id, host, command, since when) so that a refusal can
name the owner. A run killed by any signal releases it at once (the kernel drops the lock with
the process), so a killed run stays resumable; a paused run keeps it, so a second ``resume``
cannot write into the same file while the first one waits.

Within one process the lock is re-entrant: a run that analyses its own file does not lock
itself out.
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import socket
import sys
import threading
import time as _time
from pathlib import Path
from typing import Any

from .errors import ConfigError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: no locking
    fcntl = None  # type: ignore[assignment]


class RunFileBusyError(ConfigError):
    """The run file is being written by another process."""


_held: dict[str, list[Any]] = {}   # lock path -> [fd, count]
_guard = threading.Lock()


def lock_path(path: str | Path) -> Path:
    """The lock file of a run file."""
    path = Path(path)
    return path.with_name(path.name + ".lock")


def owner(path: str | Path) -> dict[str, Any] | None:
    """Who holds the lock of ``path`` now (None when nobody does)."""
    lp = lock_path(path)
    if fcntl is None or not lp.exists():
        return None
    key = str(lp.resolve())
    with _guard:
        if key in _held:
            return _read_owner(lp) or {"pid": os.getpid()}
    try:
        fd = os.open(lp, os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return _read_owner(lp) or {"pid": None}
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def _read_owner(lp: Path) -> dict[str, Any] | None:
    try:
        return json.loads(lp.read_text() or "null")
    except (OSError, ValueError):
        return None


def _owner_soon(lp: Path, wait_s: float = 0.5) -> dict[str, Any] | None:
    """The owner of a lock just taken by another process: it writes who it is right after
    locking, so an empty file is read again for up to ``wait_s``."""
    deadline = _time.monotonic() + wait_s
    while True:
        info = _read_owner(lp)
        if info or _time.monotonic() >= deadline:
            return info
        _time.sleep(0.02)


def describe(info: dict[str, Any] | None) -> str:
    """'process 1234 on host (granfail run ..., since ...)' for a refusal message."""
    if not info:
        return "another process"
    text = f"process {info.get('pid')}"
    if info.get("host") and info.get("host") != socket.gethostname():
        text += f" on {info['host']}"
    extra = ", ".join(x for x in (info.get("purpose"), f"since {info['since']}" if info.get("since") else "") if x)
    return text + (f" ({extra})" if extra else "")


def acquire(path: str | Path, purpose: str) -> Path:
    """Take the lock of run file ``path`` for this process (re-entrant); returns the lock file.

    Raises
    ------
    RunFileBusyError
        Another live process holds it; the message names that process.
    """
    lp = lock_path(path)
    if fcntl is None:
        return lp
    lp.parent.mkdir(parents=True, exist_ok=True)
    key = str(lp.resolve())
    with _guard:
        if key in _held:
            _held[key][1] += 1
            return lp
        fd = os.open(lp, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            busy = True
        else:
            busy = False
            info = {"pid": os.getpid(), "host": socket.gethostname(), "purpose": purpose,
                    "command": " ".join(sys.argv[:3]),
                    "since": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")}
            os.ftruncate(fd, 0)
            os.write(fd, json.dumps(info).encode())
            _held[key] = [fd, 1]
    if busy:  # named outside the guard: waiting for the owner's note must not hold up other threads
        raise RunFileBusyError(
            f"run file {str(path)!r} is in use by {describe(_owner_soon(lp))}: wait for it to finish or "
            "stop it first (a killed run releases its lock and can then be resumed)")
    return lp


def release(path: str | Path) -> None:
    """Give back one hold of the lock (the last one unlocks)."""
    if fcntl is None:
        return
    key = str(lock_path(path).resolve())
    with _guard:
        entry = _held.get(key)
        if entry is None:
            return
        entry[1] -= 1
        if entry[1] <= 0:
            fd = entry[0]
            del _held[key]
            try:
                os.ftruncate(fd, 0)
            except OSError:
                pass
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)


class holding:
    """``with holding(path, purpose):`` the lock for the block."""

    def __init__(self, path: str | Path, purpose: str) -> None:
        self.path, self.purpose = path, purpose

    def __enter__(self) -> Path:
        return acquire(self.path, self.purpose)

    def __exit__(self, *exc: Any) -> None:
        release(self.path)
