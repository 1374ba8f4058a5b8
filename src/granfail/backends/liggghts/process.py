"""A persistent LIGGGHTS process fed commands through its standard input.

LIGGGHTS (like LAMMPS) reads its input line by line from stdin when no ``-in`` file is given,
so one process lives as long as the simulator: contact history stays inside LIGGGHTS between
``step`` calls, and nothing is restarted. Each batch of commands ends with a ``print`` of a
unique marker; the batch is done when the marker comes back on stdout. An ``ERROR`` line or the
end of the output instead raises :class:`LiggghtsError` with LIGGGHTS's message verbatim and
the input line it was executing (known from ``-echo screen``).
"""

from __future__ import annotations

import collections
import queue
import subprocess
import threading
import time
from pathlib import Path
from typing import Callable, Sequence

from . import render
from .errors import LiggghtsCrashError, LiggghtsError

_MARKER = "GRANFAIL_SYNC_"
# Seconds to wait for the rest of the output (and the exit) once an ERROR line was seen.
_ERROR_GRACE = 10.0


class LiggghtsProcess:
    """One running LIGGGHTS program.

    Parameters
    ----------
    argv : sequence of str
        Command line (see :meth:`LiggghtsConfig.command`).
    cwd : Path
        Working directory: every file name in the script is relative to it.
    timeout : float or None
        Seconds to wait for one batch.
    on_failure : callable, optional
        Called with no argument when the process fails, before the error is raised; returns
        the trajectory frames to attach to the error.
    """

    def __init__(self, argv: Sequence[str], cwd: Path, timeout: float | None = None,
                 on_failure: Callable[[], list] | None = None) -> None:
        self.argv = list(argv)
        self.cwd = Path(cwd)
        self.timeout = timeout
        self.on_failure = on_failure
        self._batch = 0
        self._tail: collections.deque[str] = collections.deque(maxlen=60)
        self._lines: queue.Queue[str | None] = queue.Queue()
        self.warnings: list[str] = []
        self._input_log = open(self.cwd / "input.liggghts", "a")  # everything sent, for the record
        try:
            self._proc = subprocess.Popen(self.argv, cwd=self.cwd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                          stderr=subprocess.STDOUT, text=True, bufsize=1,
                                          # LIGGGHTS echoes bytes of a corrupt input file verbatim:
                                          # undecodable ones must not kill the reader thread
                                          errors="backslashreplace")
        except OSError as exc:
            self._input_log.close()
            raise LiggghtsCrashError(f"could not start LIGGGHTS ({' '.join(self.argv)}): {exc}") from exc
        self._reader = threading.Thread(target=self._read, name="liggghts-stdout", daemon=True)
        self._reader.start()
        self.failed = False

    @property
    def pid(self) -> int:
        """Process id (of the launcher when running under MPI)."""
        return self._proc.pid

    @property
    def alive(self) -> bool:
        """True while the process runs."""
        return self._proc.poll() is None

    def _read(self) -> None:
        assert self._proc.stdout is not None
        try:
            for raw in self._proc.stdout:
                self._lines.put(raw.rstrip("\n"))
        finally:
            self._lines.put(None)  # whatever ends the reading, the waiting side learns of it

    # ------------------------------------------------------------------------------ commands
    def execute(self, lines: Sequence[str]) -> list[str]:
        """Send command lines and wait until LIGGGHTS has executed all of them.

        Returns
        -------
        list of str
            What LIGGGHTS printed while executing them (echoed commands included).

        Raises
        ------
        LiggghtsError
            With LIGGGHTS's ERROR line and the input line that caused it.
        LiggghtsCrashError
            If the process ends (or the timeout passes) without an ERROR line.
        """
        if self.failed or not self.alive:
            raise LiggghtsCrashError("the LIGGGHTS process is no longer running "
                                     f"(exit status {self._proc.poll()}); create a new simulator")
        self._batch += 1
        marker = f"{_MARKER}{self._batch}"
        sent = list(lines) + [render.line(f'print "{marker}"')]
        text = "".join(s + "\n" for s in sent)
        self._input_log.write(text)
        self._input_log.flush()
        try:
            assert self._proc.stdin is not None
            self._proc.stdin.write(text)
            self._proc.stdin.flush()
        except (BrokenPipeError, OSError):
            pass  # the process died; reading its output below tells why
        out: list[str] = []
        pending = collections.deque(sent)  # echoed lines come back in this order
        current = ""
        deadline = None if self.timeout is None else time.monotonic() + self.timeout
        while True:
            wait = None if deadline is None else max(deadline - time.monotonic(), 0.0)
            try:
                got = self._lines.get(timeout=wait)
            except queue.Empty:
                self._fail()
                raise self._error(LiggghtsCrashError, f"LIGGGHTS did not finish within {self.timeout} s "
                                  "(LiggghtsConfig.timeout); it was stopped", "", current)
            if got is None:
                code = self._proc.wait()
                self._fail()
                raise self._error(LiggghtsCrashError, f"LIGGGHTS ended unexpectedly with exit status {code} "
                                  "and no ERROR message", "", current)
            self._tail.append(got)
            if pending and got == pending[0]:
                current = pending.popleft()
                if current.startswith("print ") and marker in current:
                    continue
            elif got == marker:
                return out
            if got.startswith("ERROR"):
                self._collect_rest()
                self._fail()
                raise self._error(LiggghtsError, f"LIGGGHTS error: {got}", got, current)
            if got.startswith("WARNING"):
                self.warnings.append(got)
            out.append(got)

    def _collect_rest(self) -> None:
        end = time.monotonic() + _ERROR_GRACE
        while time.monotonic() < end:
            try:
                got = self._lines.get(timeout=max(end - time.monotonic(), 0.0))
            except queue.Empty:
                break
            if got is None:
                break
            self._tail.append(got)

    def _fail(self) -> None:
        self.failed = True
        self.kill()

    def _error(self, cls: type[LiggghtsError], headline: str, message: str, current: str) -> LiggghtsError:
        frames = []
        if self.on_failure is not None:
            try:
                frames = self.on_failure()
            except Exception:  # noqa: BLE001 - a broken dump must not hide the real error
                frames = []
        tail = "\n".join(self._tail)
        text = (f"{headline}\n  while executing input line: {current or '(none yet)'}\n"
                f"  working directory: {self.cwd}\n  last output:\n    " + "\n    ".join(list(self._tail)[-8:]))
        return cls(text, message=message, input_line=current, returncode=self._proc.poll(),
                   output_tail=tail, frames=frames)

    # ------------------------------------------------------------------------------ shutdown
    def kill(self) -> None:
        """Stop the process now: SIGTERM first, which mpirun forwards to its ranks (SIGKILL
        cannot be forwarded and would orphan them), then SIGKILL if it does not end."""
        if self.alive:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
        try:
            self._proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            pass

    def close(self) -> None:
        """End the process: close its input (LIGGGHTS exits at end of input), then wait."""
        if self.alive and not self.failed:
            try:
                assert self._proc.stdin is not None
                self._proc.stdin.close()
                self._proc.wait(timeout=30)
            except (OSError, subprocess.TimeoutExpired):
                pass
        self.kill()
        for stream in (self._proc.stdin, self._proc.stdout):
            try:
                if stream is not None:
                    stream.close()
            except OSError:
                pass
        self._input_log.close()
