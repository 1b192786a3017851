"""Progress of a batch of like tasks (runs, stones): done / planned, elapsed time and an ETA on stderr.

One line per finished task, so a log or a pipe keeps the history and a
terminal shows where a long command stands (a run's own cycle-by-cycle bar
is :class:`srmgen.run.Progress`). Nothing goes to stdout, which belongs to
the command's result (``--json``).
"""
from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass
class Tally:
    """Counts finished tasks of a batch and reports each one.

    Attributes
    ----------
    total : int
        Tasks planned.
    what : str
        What a task is, singular (``"run"``, ``"stone"``).
    prefix : str
        The command, at the start of each line (``"diagnose"``).
    show : bool
        Print the lines (False: count silently).
    clock : callable
        Seconds, monotonic (injectable for tests).
    """

    total: int
    what: str
    prefix: str = "srmgen"
    show: bool = True
    clock: Callable[[], float] = time.monotonic
    done: int = 0
    started: float = field(default=math.nan)

    def __post_init__(self) -> None:
        self.started = self.clock()

    def eta_s(self, now: float) -> float:
        """Seconds left at the mean pace so far (NaN before the first task ends)."""
        elapsed = now - self.started
        return math.nan if self.done == 0 else elapsed / self.done * (self.total - self.done)

    def line(self, note: str = "") -> str:
        now = self.clock()
        eta = self.eta_s(now)
        return (f"{self.prefix}: {self.what} {self.done}/{self.total} done, elapsed {now - self.started:.0f} s, "
                f"ETA {'--' if math.isnan(eta) else f'{eta:.0f} s'}" + (f" ({note})" if note else ""))

    def finished(self, note: str = "") -> None:
        """One more task is done: count it and print its line."""
        self.done += 1
        if self.show:
            print(self.line(note), file=sys.stderr, flush=True)
