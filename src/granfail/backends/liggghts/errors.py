"""Errors of the LIGGGHTS backend (subclasses of :class:`granfail.GranfailError`)."""

from __future__ import annotations

from typing import Any

from ...errors import GranfailError


class LiggghtsError(GranfailError, RuntimeError):
    """LIGGGHTS stopped with an error.

    Attributes
    ----------
    message : str
        LIGGGHTS's own ``ERROR`` line, verbatim (empty if it printed none, e.g. a crash).
    input_line : str
        The input command LIGGGHTS was executing (the last one it echoed).
    returncode : int or None
        Exit status of the process.
    output_tail : str
        The last lines LIGGGHTS printed.
    frames : list
        Trajectory snapshots (:class:`granfail.Snapshot`, no contacts) read from the dumps
        written before the failure (see ``LiggghtsConfig.dump_every``).
    """

    def __init__(self, text: str, *, message: str = "", input_line: str = "", returncode: int | None = None,
                 output_tail: str = "", frames: list[Any] | None = None) -> None:
        super().__init__(text)
        self.message = message
        self.input_line = input_line
        self.returncode = returncode
        self.output_tail = output_tail
        self.frames = list(frames or [])


class LiggghtsCrashError(LiggghtsError):
    """LIGGGHTS exited (killed, crashed, or timed out) without printing an ERROR line."""
