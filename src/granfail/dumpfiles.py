"""Reading LIGGGHTS text dumps (``dump custom`` atoms, ``dump local`` entries) by header names.

A dump file holds one or more frames::

    ITEM: TIMESTEP
    <step>
    ITEM: NUMBER OF ATOMS        (or: NUMBER OF ENTRIES)
    <n>
    ITEM: BOX BOUNDS ...
    <3 lines>
    ITEM: ATOMS id type x ...    (or: ENTRIES c_pc[1] c_pc[2] ...)
    <n rows>

Columns are looked up by the names in the last ``ITEM:`` header, never by position. A frame cut
short (a crash while writing) is dropped, and the complete frames before it are kept.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import GranfailError


class DumpFormatError(GranfailError, ValueError):
    """A dump file does not have the expected layout (the message names the file and line)."""


@dataclass(frozen=True)
class DumpFrame:
    """One frame of a dump: its step and its columns by header name."""

    step: int
    columns: dict[str, np.ndarray]

    def __len__(self) -> int:
        return 0 if not self.columns else len(next(iter(self.columns.values())))

    def column(self, name: str) -> np.ndarray:
        """The column called ``name``; raises DumpFormatError listing the ones present."""
        try:
            return self.columns[name]
        except KeyError:
            raise DumpFormatError(f"dump column {name!r} missing; present: {', '.join(self.columns)}") from None

    def vectors(self, *names: str) -> np.ndarray:
        """Several columns stacked as an (n, len(names)) array."""
        return np.column_stack([self.column(n) for n in names]) if names else np.zeros((len(self), 0))


def read_dump(path: str | Path) -> list[DumpFrame]:
    """All complete frames of a dump file (an incomplete last frame is dropped)."""
    path = Path(path)
    text = path.read_text()
    lines = text.splitlines()
    if text and not text.endswith("\n"):
        lines = lines[:-1]  # the last line was being written: it may be cut inside a number
    frames: list[DumpFrame] = []
    k = 0
    while k < len(lines):
        if not lines[k].strip():
            k += 1
            continue
        frame, k_next = _read_frame(lines, k, path)
        if frame is None:
            break
        frames.append(frame)
        k = k_next
    return frames


def _read_frame(lines: list[str], k: int, path: Path) -> tuple[DumpFrame | None, int]:
    def expect(at: int, prefix: str) -> None:
        if at >= len(lines):
            raise EOFError
        if not lines[at].startswith(prefix):
            raise DumpFormatError(f"{path}:{at + 1}: expected {prefix!r}, found {lines[at]!r}")

    try:
        expect(k, "ITEM: TIMESTEP")
        step = int(lines[k + 1])
        expect(k + 2, "ITEM: NUMBER OF")
        count = int(lines[k + 3])
        expect(k + 4, "ITEM: BOX BOUNDS")
        header_at = k + 8
        expect(header_at, "ITEM:")
    except (EOFError, IndexError, ValueError):
        return None, len(lines)  # cut short while being written
    head = lines[header_at].split()
    if len(head) < 2 or head[1] not in ("ATOMS", "ENTRIES"):
        raise DumpFormatError(f"{path}:{header_at + 1}: expected 'ITEM: ATOMS' or 'ITEM: ENTRIES', "
                              f"found {lines[header_at]!r}")
    names = head[2:]
    if len(set(names)) != len(names):
        raise DumpFormatError(f"{path}:{header_at + 1}: repeated column names in {names}")
    rows = lines[header_at + 1: header_at + 1 + count]
    if len(rows) < count:
        return None, len(lines)
    if count == 0:
        data = np.zeros((0, len(names)))
    else:
        try:
            data = np.array([row.split() for row in rows], dtype=float)
        except ValueError:
            # A row with missing fields is a frame cut short, unless more frames follow it.
            if header_at + 1 + count >= len(lines):
                return None, len(lines)
            raise DumpFormatError(f"{path}: a row of the frame at step {step} is not numeric") from None
        if data.ndim != 2 or data.shape[1] != len(names):
            if header_at + 1 + count >= len(lines):
                return None, len(lines)
            raise DumpFormatError(f"{path}: frame at step {step} has rows of {data.shape} for columns {names}")
    return DumpFrame(step, {n: data[:, c].copy() for c, n in enumerate(names)}), header_at + 1 + count
