"""Safe rendering of names and numbers into LIGGGHTS input lines.

LIGGGHTS input is a command language with a ``shell`` command, ``$`` variable substitution,
``#`` comments, quotes and ``&`` line continuation. Every value that reaches a script goes
through one of the functions here, which accept only plain identifiers and finite numbers, so
that no value can change the meaning of a line (see the injection tests).
"""

from __future__ import annotations

import math
import re
from typing import Any, Iterable

import numpy as np

from ...errors import ConfigError
from ...scene import check_name

# A fully rendered command line may only contain these characters. It is the last guard: every
# value has already been validated, so a line failing this check is a bug in the writer.
_SAFE_LINE_RE = re.compile(r'^[A-Za-z0-9_ .:*+\-/()\[\]"%]*$')
# Internal query lines (``print "... ${var}"``) may also substitute variables; no value from the
# user is ever part of such a line.
_QUERY_LINE_RE = re.compile(r'^print "[A-Za-z0-9_ ${}]*"$')


def name(value: Any, what: str) -> str:
    """Return ``value`` if it is a safe identifier (see :func:`granfail.scene.check_name`)."""
    return check_name(value, what)


def num(value: Any, what: str) -> str:
    """Render a finite real number exactly (shortest round-trip ``repr`` of the float).

    Raises
    ------
    ConfigError
        If ``value`` is not a real number or is not finite; the message names ``what``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f"{what} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{what} must be finite, got {value!r}")
    # repr() gives the shortest string that parses back to the same double (strtod in LIGGGHTS).
    return repr(v)


def integer(value: Any, what: str, low: int = 0) -> str:
    """Render an integer ``>= low``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError(f"{what} must be an integer, got {value!r}")
    if int(value) < low:
        raise ConfigError(f"{what} = {int(value)} must be >= {low}")
    return str(int(value))


def nums(values: Iterable[Any], what: str) -> str:
    """Render several numbers separated by spaces."""
    return " ".join(num(v, f"{what}[{k}]") for k, v in enumerate(values))


def line(*tokens: str, query: bool = False) -> str:
    """Join already-rendered tokens into one command line, and check the result.

    Raises
    ------
    ConfigError
        If the line contains a character outside the safe set (newline, ``&``, ``$``, ``#``,
        ``;``, quotes inside tokens...), naming the line.
    """
    text = " ".join(tokens)
    if not (_QUERY_LINE_RE if query else _SAFE_LINE_RE).match(text):
        raise ConfigError(f"refusing to send an unsafe line to LIGGGHTS: {text!r}")
    return text
