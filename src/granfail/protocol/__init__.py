"""The pull-out protocol of SPEC section 3, written against the :class:`Simulator` interface only.

- :mod:`.plan`: config -> SI inputs, checked before any work;
- :mod:`.fill`: pouring rules; :mod:`.relax`: rest criterion; :mod:`.failure`: failure detection;
- :mod:`.driver`: :class:`PulloutRun` (phases, run file, checkpoints, resume);
- :mod:`.progress`: per-phase progress bars.

>>> from granfail import config, protocol
>>> summary = protocol.run(config.build(preset="demo"), "runs/demo")   # doctest: +SKIP
"""

from .driver import FIELDS, PHASES, PULL_START, RUN_FILE, SUMMARY_FILE, PulloutRun, fork, resume, run
from .failure import FailureDetector
from .plan import Plan, make_plan

__all__ = ["FIELDS", "FailureDetector", "PHASES", "PULL_START", "Plan", "PulloutRun", "RUN_FILE", "SUMMARY_FILE",
           "fork", "make_plan", "resume", "run"]
