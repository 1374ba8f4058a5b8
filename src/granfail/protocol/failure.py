"""Failure detection during the pull: first motion and escape.

Two events are recorded, each once, with the pull force ``F_p`` at which it happened:

- **first motion**: the intruder's rise ``z - z_0`` above its height at the start of the pull
  first reaches ``first_motion_rise`` (default 0.005 ``D_i``);
- **escape** (the failure force ``F_pf``): the rise has reached ``escape_rise`` (default
  0.05 ``D_i``) *and* the intruder's mean upward velocity over the last ``velocity_window``
  (default 0.05 time units) is at least ``escape_velocity`` (default 0.05 ``sqrt(g D_i)``,
  about 0.03 m/s). Slow creep accumulates rise without the velocity, so it does not fire; a
  vibration has velocity without the rise.

The detector only ever looks at samples in time order and latches each event, so it fires at
most once. Its state is plain data (:meth:`FailureDetector.state`) for checkpoints.
"""

from __future__ import annotations

from collections import deque
from typing import Any, Mapping


class FailureDetector:
    """Latching detector of first motion and escape (SI inputs).

    Parameters
    ----------
    z0 : float
        Intruder height at the start of the pull (m).
    first_motion_rise, escape_rise : float
        Rises in m.
    escape_velocity : float
        Mean upward speed in m/s.
    velocity_window : float
        Averaging window of the velocity, in s.
    """

    def __init__(self, z0: float, first_motion_rise: float, escape_rise: float, escape_velocity: float,
                 velocity_window: float) -> None:
        if escape_rise < first_motion_rise:
            raise ValueError(f"escape_rise {escape_rise!r} < first_motion_rise {first_motion_rise!r}")
        self.z0 = float(z0)
        self.first_motion_rise = float(first_motion_rise)
        self.escape_rise = float(escape_rise)
        self.escape_velocity = float(escape_velocity)
        self.velocity_window = float(velocity_window)
        self.history: deque[tuple[float, float]] = deque()
        self.first_motion: dict[str, float] | None = None
        self.escape: dict[str, float] | None = None

    def mean_velocity(self) -> float:
        """Mean vertical velocity over the window (0 until the window holds two samples)."""
        if len(self.history) < 2:
            return 0.0
        (t0, z0), (t1, z1) = self.history[0], self.history[-1]
        return (z1 - z0) / (t1 - t0) if t1 > t0 else 0.0

    def update(self, time: float, pull_force: float, z: float) -> list[str]:
        """Feed one sample; returns the names of the events that fired on it."""
        self.history.append((float(time), float(z)))
        # Keep one sample at or before the window start so the difference spans the window.
        while len(self.history) > 2 and self.history[1][0] <= time - self.velocity_window:
            self.history.popleft()
        rise = z - self.z0
        fired = []
        if self.first_motion is None and rise >= self.first_motion_rise:
            self.first_motion = {"time": float(time), "F_p": float(pull_force), "rise": float(rise)}
            fired.append("first_motion")
        v = self.mean_velocity()
        full_window = len(self.history) >= 2 and self.history[-1][0] - self.history[0][0] >= \
            self.velocity_window * (1 - 1e-9)
        if self.escape is None and rise >= self.escape_rise and full_window and v >= self.escape_velocity:
            self.escape = {"time": float(time), "F_p": float(pull_force), "rise": float(rise), "velocity": float(v)}
            fired.append("escape")
        return fired

    def state(self) -> dict[str, Any]:
        return {"z0": self.z0, "first_motion_rise": self.first_motion_rise, "escape_rise": self.escape_rise,
                "escape_velocity": self.escape_velocity, "velocity_window": self.velocity_window,
                "history": [list(h) for h in self.history], "first_motion": self.first_motion,
                "escape": self.escape}

    @classmethod
    def from_state(cls, s: Mapping[str, Any]) -> "FailureDetector":
        obj = cls(s["z0"], s["first_motion_rise"], s["escape_rise"], s["escape_velocity"], s["velocity_window"])
        obj.history = deque((float(t), float(z)) for t, z in s["history"])
        obj.first_motion = s["first_motion"]
        obj.escape = s["escape"]
        return obj
