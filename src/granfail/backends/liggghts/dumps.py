"""LIGGGHTS text dumps: the backend-independent reader lives in :mod:`granfail.dumpfiles`."""

from ...dumpfiles import DumpFormatError, DumpFrame, read_dump

__all__ = ["DumpFormatError", "DumpFrame", "read_dump"]
