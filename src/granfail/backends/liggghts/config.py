"""How the LIGGGHTS program is found and started (binary, MPI launcher, working directory).

:class:`LiggghtsConfig` is separate from :class:`granfail.SimulatorOptions` (the numerics shared
by every backend). Its defaults can be set from the environment, so that code going through
``Simulator.create("liggghts", ...)`` can still pick the binary or the MPI launcher:

``GRANFAIL_LIGGGHTS``          binary name or path (default ``liggghts`` on PATH)
``GRANFAIL_LIGGGHTS_MPIRUN``   MPI launcher (default ``mpirun`` on PATH)
``GRANFAIL_LIGGGHTS_RANKS``    MPI ranks (default: ``SimulatorOptions.threads``, else 1)
``GRANFAIL_LIGGGHTS_WORKDIR``  parent folder of the per-simulator working directories
``GRANFAIL_LIGGGHTS_KEEP``     ``1`` keeps the working directory after ``close()``
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping

from ...errors import BackendNotAvailableError, ConfigError


@dataclass(frozen=True)
class LiggghtsConfig:
    """Where LIGGGHTS is and how it is run.

    Parameters
    ----------
    binary : str
        Name looked up on PATH, or a path to the executable.
    ranks : int or None
        MPI ranks; ``None`` takes ``SimulatorOptions.threads`` (1 when that is ``None``).
        One rank runs the binary directly; more run it under ``mpirun -np N``.
    mpirun : str
        MPI launcher (name on PATH or path).
    mpi_args : tuple of str
        Extra launcher arguments (e.g. a hostfile). ``--allow-run-as-root`` is added by itself
        when running as root, since OpenMPI refuses otherwise.
    workdir : str or None
        Parent folder of the simulator's temporary working directory (system default if None).
    keep_workdir : bool
        Keep the working directory (input echo, log, dumps, restarts) after ``close()``.
    timeout : float or None
        Seconds to wait for one batch of commands (a whole ``step(n)``); None waits forever.
    dump_every : int or None
        During ``step``, write a per-atom dump every this many steps (the trajectory, read back
        by :meth:`LiggghtsSimulator.trajectory`, also after a crash); None writes none.
    """

    binary: str = "liggghts"
    ranks: int | None = None
    mpirun: str = "mpirun"
    mpi_args: tuple[str, ...] = ()
    workdir: str | None = None
    keep_workdir: bool = False
    timeout: float | None = None
    dump_every: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.binary, str) or not self.binary:
            raise ConfigError(f"liggghts binary = {self.binary!r} must be a non-empty string")
        if self.ranks is not None and (not isinstance(self.ranks, int) or isinstance(self.ranks, bool)
                                       or self.ranks < 1):
            raise ConfigError(f"liggghts ranks = {self.ranks!r} must be a positive integer or None")
        if not isinstance(self.mpirun, str) or not self.mpirun:
            raise ConfigError(f"liggghts mpirun = {self.mpirun!r} must be a non-empty string")
        object.__setattr__(self, "mpi_args", tuple(self.mpi_args))
        for arg in self.mpi_args:
            if not isinstance(arg, str):
                raise ConfigError(f"liggghts mpi_args entry {arg!r} must be a string")
        if self.timeout is not None and (isinstance(self.timeout, bool) or not isinstance(self.timeout, (int, float))
                                         or not self.timeout > 0):
            raise ConfigError(f"liggghts timeout = {self.timeout!r} must be a positive number of seconds or None")
        if self.dump_every is not None and (not isinstance(self.dump_every, int) or isinstance(self.dump_every, bool)
                                            or self.dump_every < 1):
            raise ConfigError(f"liggghts dump_every = {self.dump_every!r} must be a positive integer or None")

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None, **overrides: Any) -> "LiggghtsConfig":
        """Defaults taken from ``GRANFAIL_LIGGGHTS*`` environment variables, then ``overrides``."""
        env = os.environ if env is None else env
        values: dict[str, Any] = {}
        if env.get("GRANFAIL_LIGGGHTS"):
            values["binary"] = env["GRANFAIL_LIGGGHTS"]
        if env.get("GRANFAIL_LIGGGHTS_MPIRUN"):
            values["mpirun"] = env["GRANFAIL_LIGGGHTS_MPIRUN"]
        if env.get("GRANFAIL_LIGGGHTS_RANKS"):
            text = env["GRANFAIL_LIGGGHTS_RANKS"]
            try:
                values["ranks"] = int(text)
            except ValueError:
                raise ConfigError(f"GRANFAIL_LIGGGHTS_RANKS = {text!r} is not an integer") from None
        if env.get("GRANFAIL_LIGGGHTS_WORKDIR"):
            values["workdir"] = env["GRANFAIL_LIGGGHTS_WORKDIR"]
        if env.get("GRANFAIL_LIGGGHTS_KEEP"):
            values["keep_workdir"] = env["GRANFAIL_LIGGGHTS_KEEP"] not in ("0", "", "no", "false")
        values.update(overrides)
        return cls(**values)

    def replace(self, **changes: Any) -> "LiggghtsConfig":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def command(self, ranks: int) -> list[str]:
        """The argument vector that starts LIGGGHTS reading commands from stdin.

        Raises
        ------
        BackendNotAvailableError
            If the binary (or, for ``ranks > 1``, the MPI launcher) cannot be found.
        """
        binary = _find(self.binary, "LIGGGHTS binary",
                       "install the Debian package 'liggghts' or name the binary with "
                       "LiggghtsConfig(binary=...) / GRANFAIL_LIGGGHTS")
        # LIGGGHTS's stdout is block-buffered on a pipe: stdbuf makes it line-buffered, so each
        # batch's end marker arrives when it is printed. -echo screen lets the runner see which
        # input line an error belongs to.
        stdbuf = _find("stdbuf", "line-buffering helper", "install GNU coreutils (stdbuf)")
        core = [stdbuf, "-oL", binary, "-echo", "screen", "-log", "log.liggghts"]
        if ranks == 1:
            return core
        launcher = _find(self.mpirun, "MPI launcher",
                         "install OpenMPI or name the launcher with LiggghtsConfig(mpirun=...)")
        extra = list(self.mpi_args)
        if hasattr(os, "geteuid") and os.geteuid() == 0 and "--allow-run-as-root" not in extra:
            extra.append("--allow-run-as-root")
        return [launcher, "-np", str(ranks), *extra, *core]


def _find(program: str, what: str, hint: str) -> str:
    if os.sep in program:
        path = Path(program)
        if path.is_file() and os.access(path, os.X_OK):
            return str(path)
        raise BackendNotAvailableError(f"{what} {program!r} does not exist or is not executable; {hint}")
    found = shutil.which(program)
    if found is None:
        raise BackendNotAvailableError(f"{what} {program!r} not found on PATH; {hint}")
    return found

