"""Time and memory per pipeline step, for the report's Table 2 and the benchmarks."""

from __future__ import annotations

import contextlib
import resource
import time
from collections.abc import Iterator
from dataclasses import dataclass, field


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far, MiB (Linux ru_maxrss is in KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


@dataclass
class StepTimes:
    """Seconds and peak memory (MiB, process-wide so far) recorded per named step."""

    steps: list[tuple[str, float, float]] = field(default_factory=list)

    @contextlib.contextmanager
    def step(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.steps.append((name, time.perf_counter() - start, peak_rss_mb()))

    @property
    def total(self) -> float:
        return sum(seconds for _, seconds, _ in self.steps)

    def as_dict(self) -> dict[str, dict[str, float]]:
        return {name: {"seconds": s, "peak_rss_mb": m} for name, s, m in self.steps}
