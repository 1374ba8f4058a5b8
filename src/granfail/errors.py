"""Exceptions raised by granfail.

Every error a user can trigger is a subclass of :class:`GranfailError`, so scripts can catch the
whole family at once, and each message names the offending value and what would be allowed.
"""

from __future__ import annotations

from typing import Any


class GranfailError(Exception):
    """Base class of every error raised on purpose by granfail."""


class ConfigError(GranfailError, ValueError):
    """Invalid input (scene, options, config file), raised before any simulation work is done."""


class BackendNotAvailableError(GranfailError, LookupError):
    """A backend name that is unknown, or whose external requirements are missing."""


class StabilityError(GranfailError):
    """The time step is above the stated stable limit of the scene."""


class NumericalBlowUpError(GranfailError, FloatingPointError):
    """The integration produced a non-finite value or a runaway overlap.

    Attributes
    ----------
    step : int
        Step count at which the problem was detected.
    body : int
        Index of the body where it was detected (-1 if not attributable to one body).
    quantity : str
        What went wrong (``"position"``, ``"velocity"``, ``"overlap"``, ...).
    value : float
        The offending value.
    state : dict or None
        The simulator state saved at the start of the chunk in which the blow-up happened
        (restorable with ``Simulator.restore_state``), so nothing is lost.
    """

    def __init__(self, message: str, *, step: int, body: int, quantity: str, value: float,
                 state: dict[str, Any] | None = None) -> None:
        super().__init__(message)
        self.step = step
        self.body = body
        self.quantity = quantity
        self.value = value
        self.state = state

    def __reduce__(self):
        # keyword-only arguments: picklable for process pools and Dask workers
        return (_rebuild_blow_up, (str(self), self.step, self.body, self.quantity, self.value, self.state))


def _rebuild_blow_up(message, step, body, quantity, value, state):
    return NumericalBlowUpError(message, step=step, body=body, quantity=quantity, value=value, state=state)
