"""Birth ranges of SPEC section 6: strong (> 2.5), medium [1.0, 2.5], weak [0, 1.0)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError


@dataclass(frozen=True)
class BirthRange:
    """An interval of birth values, with each end open or closed.

    Attributes
    ----------
    lo, hi : float
    lo_closed, hi_closed : bool
    name : str
    """

    lo: float
    hi: float
    lo_closed: bool = True
    hi_closed: bool = False
    name: str = ""

    def contains(self, values: np.ndarray) -> np.ndarray:
        """Mask of the values inside the range."""
        v = np.asarray(values, dtype=np.float64)
        above = v >= self.lo if self.lo_closed else v > self.lo
        below = v <= self.hi if self.hi_closed else v < self.hi
        return above & below


#: The named ranges of SPEC section 6 (in units of the mean normal force).
BIRTH_RANGES: dict[str, BirthRange] = {
    "strong": BirthRange(2.5, np.inf, False, False, "strong"),
    "medium": BirthRange(1.0, 2.5, True, True, "medium"),
    "weak": BirthRange(0.0, 1.0, True, False, "weak"),
}

RangeLike = BirthRange | str | tuple[float, float] | None


def resolve_range(birth_range: RangeLike) -> BirthRange:
    """Turn ``None`` (everything), a name, a ``(lo, hi)`` pair (``[lo, hi)``) or a BirthRange into a BirthRange."""
    if birth_range is None:
        return BirthRange(-np.inf, np.inf, True, True, "all")
    if isinstance(birth_range, BirthRange):
        return birth_range
    if isinstance(birth_range, str):
        try:
            return BIRTH_RANGES[birth_range]
        except KeyError:
            raise ConfigError(f"birth_range = {birth_range!r}; named ranges: {', '.join(BIRTH_RANGES)}") from None
    try:
        lo, hi = (float(x) for x in birth_range)
    except (TypeError, ValueError):
        raise ConfigError(f"birth_range = {birth_range!r}; expected a name, (lo, hi) or a BirthRange") from None
    if not lo <= hi:
        raise ConfigError(f"birth_range = {birth_range!r}; needs lo <= hi")
    return BirthRange(lo, hi, True, False, f"[{lo:g}, {hi:g})")
