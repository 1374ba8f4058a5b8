"""LIGGGHTS backend: the granfail scenes on LIGGGHTS-PUBLIC 3.8 (see ``docs/liggghts.md``).

>>> from granfail import Simulator
>>> sim = Simulator.create("liggghts", scene, dt=5e-7)  # doctest: +SKIP
"""

from .config import LiggghtsConfig
from .errors import LiggghtsCrashError, LiggghtsError
from .simulator import LiggghtsSimulator

__all__ = ["LiggghtsConfig", "LiggghtsCrashError", "LiggghtsError", "LiggghtsSimulator"]
