"""A progress bar on stderr for long solves: share of the allowed volume classified, boxes, rate.

Silent when stderr is not a terminal (logs, pipes, CI) or when asked to be quiet.
"""
from __future__ import annotations

import sys


class Progress:
    def __init__(self, enabled: bool = True, min_seconds: float = 0.5):
        self.enabled = enabled and sys.stderr.isatty()
        self.bar = None
        self.min_seconds = min_seconds
        self._start_volume = None

    def __enter__(self):
        if self.enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=100.0, unit="%", file=sys.stderr, delay=self.min_seconds, leave=False, nrows=50,
                            bar_format="{l_bar}{bar}| {n:.1f}/100% volume [{elapsed}<{remaining}{postfix}]")
        return self

    def update(self, solver) -> None:
        if self.bar is None:
            return
        pending = solver.pending_volume()
        if self._start_volume is None:
            self._start_volume = pending + sum(solver.paving.volume(c) for c in ("feasible", "neglected",
                                                                                 "infeasible")) or 1.0
        done = 100.0 * (1.0 - pending / self._start_volume)
        self.bar.n = max(0.0, min(100.0, done))
        elapsed = max(self.bar.format_dict["elapsed"], 1e-9)
        boxes = solver.stats.boxes_tested
        self.bar.set_postfix_str(f"{boxes:,} boxes, {boxes / elapsed:,.0f} boxes/s", refresh=False)
        self.bar.refresh()

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()
