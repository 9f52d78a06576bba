"""What a long solve is doing, on stderr: time, boxes tested, pending boxes, the shares decided so far.

On a terminal, one status line rewritten in place (at most a few times a second, from `min_seconds` on)
and cleared when the solve ends, so that what is printed next starts on a clean line. Off a terminal
(logs, pipes, batch jobs on a cluster), one line every `every` seconds (30 by default), nothing for a
shorter solve. Silent when asked to be quiet.

No estimate of the time left is shown: none that can be read off the solver holds up. Measured on the
active wrist (rounds logged with the time, the boxes tested, the pending boxes and pairs, the decided
volume): on its 28 segments (18.5 s), 64% of the volume is decided after 2% of the time and 94% at 60%
of it, so an estimate by volume says 0.2 s are left when 18 s are; the search is depth first, so the
pending boxes (about 1,000 to 7,600 all along, 2,176 at 2% of the time and 1,085 at 99%) measure the
width of the front, not the work left, and an estimate by pending boxes or pairs said 0.1 to 0.7 s
left all through the run. On its check points with the accuracy (65 s), the volume happens to follow
the time (within a few seconds from 20% on), but pending boxes again said 1 to 7 s when 60 s were left.
"""
from __future__ import annotations

import math
import shutil
import sys
import time

CATEGORIES = ("feasible", "neglected", "infeasible")


class Progress:
    """`with Progress(enabled) as p: ... p.update(solver) ...` after every round of a solve (or of each
    solve of a run made of several: the boxes tested add up)."""

    EVERY = 30.0     # seconds between two status lines off a terminal
    REFRESH = 0.25   # seconds between two rewrites of the line on a terminal

    def __init__(self, enabled: bool = True, min_seconds: float = 0.5, every: float | None = None,
                 stream=None):
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        try:
            self.terminal = bool(self.stream.isatty())
        except (AttributeError, ValueError):
            self.terminal = False
        self.min_seconds = min_seconds
        self.every = self.EVERY if every is None else every
        self.start = None
        self._next = 0.0
        self._shown = False           # a status line is on the terminal, to clear
        self._solver = None
        self._boxes_before = 0        # boxes tested by the earlier solves of the run
        self._allowed = 1.0

    def __enter__(self):
        self.start = time.perf_counter()
        self._next = self.start + (self.min_seconds if self.terminal else self.every)
        return self

    def update(self, solver) -> None:
        if not self.enabled:
            return
        if solver is not self._solver:
            if self._solver is not None:
                self._boxes_before += self._solver.stats.boxes_tested
            self._solver = solver
            width = solver.problem.design_hi - solver.problem.design_lo
            self._allowed = float(math.prod(float(w) for w in width)) or 1.0
        now = time.perf_counter()
        if self.start is None:
            self.__enter__()
        if now < self._next:
            return
        self._next = now + (self.REFRESH if self.terminal else self.every)
        text = self.status(solver, now - self.start)
        if self.terminal:
            columns = shutil.get_terminal_size((100, 24)).columns
            self.stream.write("\r" + text[:max(columns - 1, 20)] + "\x1b[K")
            self._shown = True
        else:
            self.stream.write("ivdesign solve: " + text + "\n")
        self.stream.flush()

    def status(self, solver, elapsed: float) -> str:
        """One line: elapsed time, boxes tested and their rate, pending boxes, the volume shares so far."""
        boxes = self._boxes_before + solver.stats.boxes_tested
        shares = [solver.paving.volume(c) / self._allowed for c in CATEGORIES]
        return (f"{_clock(elapsed)}: {boxes:,} boxes tested, {solver.pending_boxes():,} pending; "
                + ", ".join(f"{c} {s:.1%}" for c, s in zip(CATEGORIES, shares))
                + f" of the volume; {boxes / max(elapsed, 1e-9):,.0f} boxes/s")

    def __exit__(self, *exc):
        if self._shown:
            self.stream.write("\r\x1b[K")
            self.stream.flush()
            self._shown = False


def _clock(seconds: float) -> str:
    s = int(seconds)
    if s < 60:
        return f"{seconds:.1f} s"
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"
