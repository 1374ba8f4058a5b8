"""Progress of one phase: a tqdm bar on a terminal, plain lines at an interval elsewhere.

A run started with ``nohup`` or by a batch system has no terminal; it still reports where it is
(phase, simulated time, pull force, rise, steps/s, ETA) as one plain line every
:data:`LINE_INTERVAL_S` seconds of wall time (``GRANFAIL_PROGRESS_INTERVAL`` changes it), and
when the phase ends.
"""

from __future__ import annotations

import os
import shutil
import sys
import time as _time
from typing import Any, TextIO

from tqdm import tqdm

#: Wall seconds between two plain progress lines (no terminal).
LINE_INTERVAL_S = 60.0
INTERVAL_ENV = "GRANFAIL_PROGRESS_INTERVAL"


def _interval() -> float:
    raw = os.environ.get(INTERVAL_ENV)
    try:
        value = float(raw) if raw else LINE_INTERVAL_S
    except ValueError:
        value = LINE_INTERVAL_S
    return value if value > 0 else LINE_INTERVAL_S


def _clock(seconds: float) -> str:
    s = int(round(max(seconds, 0.0)))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


class PhaseProgress:
    """Progress of one phase in the phase's own unit, plus simulated time, F_p, steps/s.

    Parameters
    ----------
    phase : str
    total : float or None
        Target in the phase's unit (None when unknown: no ETA).
    unit : str
    enabled : bool or None
        True: a bar; False: nothing; None: a bar when stderr is a terminal, else plain lines.
    initial : float
        Value the phase starts from (a resumed phase).
    bound : bool
        ``total`` is a cap rather than the expected end (the pull before escape runs until the
        packing fails, at most to ``pull.max_force``): the ETA is shown as an upper bound.
    stream : file, optional
        Where plain lines go (default stderr).
    """

    def __init__(self, phase: str, total: float | None, unit: str, enabled: bool | None = None,
                 initial: float = 0.0, bound: bool = False, stream: TextIO | None = None) -> None:
        self.phase = phase
        self.total, self.unit, self.bound = total, unit, bound
        self.stream = stream
        if enabled is None:
            self.mode = "bar" if sys.stderr.isatty() else "lines"
        else:
            self.mode = "bar" if enabled else "off"
        self.bar = None
        if self.mode == "bar":
            # A pseudo-terminal can report zero columns, which makes tqdm print nothing at all.
            ncols = shutil.get_terminal_size((100, 20)).columns or 100
            self.bar = tqdm(total=total, desc=f"{phase:>6}", unit=unit, initial=initial, ncols=ncols, leave=True,
                            bar_format=("{desc}: {percentage:3.0f}%|{bar}| {n:.3g}/{total:.3g} {unit} "
                                        f"[{{elapsed}}, ETA{'<=' if bound else ' '}{{remaining}}{{postfix}}]")
                            if total else
                            "{desc}: {n:.3g} {unit} [{elapsed}{postfix}]")
        self._initial = self._last = initial
        self._t = _time.perf_counter()
        self._steps = 0
        self._interval = _interval()
        self._next_line = self._t + self._interval
        self._postfix: dict[str, str] = {}

    def update(self, value: float, steps: int, **postfix: Any) -> None:
        """Move to ``value``; ``steps`` taken since the last update."""
        self._steps += steps
        if self.total:
            value = min(value, self.total)  # the last block may overshoot the phase's end
        now = _time.perf_counter()
        rate = self._steps / max(now - self._t, 1e-9)
        self._postfix = {**{k: (f"{v:.4g}" if isinstance(v, float) else str(v)) for k, v in postfix.items()},
                         "steps/s": f"{rate:.3g}"}
        if self.bar is not None:
            self.bar.set_postfix(self._postfix, refresh=False)
            self.bar.update(value - self._last)
        self._last = value
        if self.mode == "lines" and now >= self._next_line:
            self._write_line(now)
            self._next_line = now + self._interval

    def _write_line(self, now: float, final: bool = False) -> None:
        elapsed = now - self._t
        where = f"{self._last:.4g}" + (f"/{self.total:.4g}" if self.total else "") + f" {self.unit}"
        eta = ""
        done = self._last - self._initial
        if self.total and not final:
            if done > 0:
                eta = f", ETA{'<=' if self.bound else ' '}{_clock((self.total - self._last) * elapsed / done)}"
            else:
                eta = ", ETA unknown"
        extra = "".join(f", {k} {v}" for k, v in self._postfix.items())
        print(f"granfail: {self.phase}{' done' if final else ''}: {where}{extra}, elapsed {_clock(elapsed)}{eta}",
              file=self.stream or sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.mode == "lines" and self._steps:
            self._write_line(_time.perf_counter(), final=True)
