"""One tqdm progress bar per phase, quiet when stderr is not a terminal."""

from __future__ import annotations

import shutil
import sys
import time as _time
from typing import Any

from tqdm import tqdm


class PhaseProgress:
    """A bar for one phase: progress in the phase's own unit, plus simulated time, F_p, steps/s.

    Parameters
    ----------
    phase : str
    total : float or None
        Target in the bar's unit (None when unknown: no ETA).
    unit : str
    enabled : bool or None
        None = only when stderr is a terminal.
    initial : float
        Value the bar starts from (a resumed phase).
    bound : bool
        ``total`` is a cap rather than the expected end (the pull before escape runs until the
        packing fails, at most to ``pull.max_force``): the ETA is shown as an upper bound.
    """

    def __init__(self, phase: str, total: float | None, unit: str, enabled: bool | None = None,
                 initial: float = 0.0, bound: bool = False) -> None:
        self.phase = phase
        if enabled is None:
            enabled = sys.stderr.isatty()
        # A pseudo-terminal can report zero columns, which makes tqdm print nothing at all.
        ncols = shutil.get_terminal_size((100, 20)).columns or 100
        self.bar = tqdm(total=total, desc=f"{phase:>6}", unit=unit, initial=initial, disable=not enabled,
                        ncols=ncols, leave=True,
                        bar_format=("{desc}: {percentage:3.0f}%|{bar}| {n:.3g}/{total:.3g} {unit} "
                                    f"[{{elapsed}}, ETA{'<=' if bound else ' '}{{remaining}}{{postfix}}]")
                        if total else
                        "{desc}: {n:.3g} {unit} [{elapsed}{postfix}]")
        self._last = initial
        self._t = _time.perf_counter()
        self._steps = 0

    def update(self, value: float, steps: int, **postfix: Any) -> None:
        """Move the bar to ``value``; ``steps`` taken since the last update."""
        self._steps += steps
        if self.bar.total:
            value = min(value, self.bar.total)  # the last block may overshoot the phase's end
        now = _time.perf_counter()
        rate = self._steps / max(now - self._t, 1e-9)
        self.bar.set_postfix({**{k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in postfix.items()},
                              "steps/s": f"{rate:.3g}"}, refresh=False)
        self.bar.update(value - self._last)
        self._last = value

    def close(self) -> None:
        self.bar.close()
