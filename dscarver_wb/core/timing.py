"""Stage timings: the seconds each named stage of a computation took, for reports and benchmarks."""

from __future__ import annotations

import time


class Stopwatch:
    """`lap(stage)` adds the time since the last lap (or the start) to `timings[stage]`."""

    def __init__(self, timings: dict | None = None):
        self.timings = {} if timings is None else timings
        self.started = self.last = time.perf_counter()

    def lap(self, stage: str) -> float:
        now = time.perf_counter()
        elapsed = now - self.last
        self.timings[stage] = self.timings.get(stage, 0.0) + elapsed
        self.last = now
        return elapsed

    @property
    def total(self) -> float:
        return time.perf_counter() - self.started
