"""Time and memory per pipeline step, for the report and the benchmarks.

Memory is the resident set size (RSS) of this process, the memory it holds in RAM. Per
step we record the RSS when the step begins and the highest RSS while it runs:

- on Linux the kernel's peak counter of the process (``VmHWM``) is reset to the current
  RSS at the start of each step (``/proc/self/clear_refs``) and read at its end: an exact
  peak, however short;
- where that is not allowed, a background thread reads the RSS every
  :data:`SAMPLE_SECONDS`; a peak shorter than that may be missed.

A reset also lowers what ``getrusage`` reports as the process peak afterwards, so the
peak of a whole run is :attr:`StepTimes.peak_rss_mib`, the largest step peak.
"""

from __future__ import annotations

import contextlib
import os
import resource
import threading
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

#: the sampling interval of the fallback measurement, seconds
SAMPLE_SECONDS = 0.01

_STATUS = Path("/proc/self/status")
_CLEAR_REFS = Path("/proc/self/clear_refs")
_PAGE_MIB = os.sysconf("SC_PAGE_SIZE") / 2**20 if hasattr(os, "sysconf") else 4096 / 2**20


def peak_rss_mb() -> float:
    """Peak resident memory of this process so far, MiB (Linux ru_maxrss is in KiB).

    After a :class:`StepTimes` step this is the peak since that step began."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def rss_mib() -> float:
    """Resident memory of this process now, MiB."""
    try:
        return int(Path("/proc/self/statm").read_text().split()[1]) * _PAGE_MIB
    except (OSError, ValueError, IndexError):
        import psutil

        return psutil.Process().memory_info().rss / 2**20


def _status_mib(key: str) -> float | None:
    """A ``kB`` line of ``/proc/self/status`` (``VmHWM``, ``VmRSS``) in MiB, or None."""
    try:
        for line in _STATUS.read_text().splitlines():
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


def reset_peak() -> bool:
    """Set the kernel's peak-RSS counter of this process to its current RSS; False where
    the system does not allow it (not Linux, or /proc is read-only)."""
    try:
        _CLEAR_REFS.write_text("5")
    except OSError:
        return False
    return _status_mib("VmHWM") is not None


class _Sampler:
    """Highest RSS seen by a daemon thread reading it every ``interval`` seconds."""

    def __init__(self, interval: float = SAMPLE_SECONDS) -> None:
        self.interval = interval
        self.peak = rss_mib()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="rss-sampler", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            self.peak = max(self.peak, rss_mib())

    def stop(self) -> float:
        self._stop.set()
        self._thread.join()
        return max(self.peak, rss_mib())


#: how the memory of a step was measured
METHODS = {
    "peak counter": "the kernel's peak-RSS counter, reset when the step began (exact)",
    "sampled": f"the RSS read every {1000 * SAMPLE_SECONDS:.0f} ms (a shorter peak may be missed)",
    "reused": "not measured: the step's output of an earlier run was reused",
}


@dataclass(frozen=True)
class StepRecord:
    """One step: wall-clock seconds and memory, MiB.

    start_rss_mib : RSS when the step began; peak_rss_mib : highest RSS while it ran
    (None when the step was reused); method : a key of :data:`METHODS`.
    """

    name: str
    seconds: float
    start_rss_mib: float | None = None
    peak_rss_mib: float | None = None
    method: str = "peak counter"

    @property
    def reused(self) -> bool:
        return self.method == "reused"

    @property
    def added_mib(self) -> float | None:
        """How far the RSS rose above its level at the step's start, MiB (>= 0)."""
        if self.peak_rss_mib is None or self.start_rss_mib is None:
            return None
        return max(self.peak_rss_mib - self.start_rss_mib, 0.0)

    def to_dict(self) -> dict:
        record = asdict(self)
        record.pop("name")
        record["added_mib"] = self.added_mib
        return record


@dataclass
class StepTimes:
    """The :class:`StepRecord` of every step of a run, in order.

    >>> times = StepTimes()
    >>> with times.step("sum"):
    ...     total = sum(range(1000))
    >>> record = times.steps[0]
    >>> record.name, record.peak_rss_mib >= record.start_rss_mib
    ('sum', True)
    """

    steps: list[StepRecord] = field(default_factory=list)

    @contextlib.contextmanager
    def step(self, name: str) -> Iterator[None]:
        """Time the block and measure its memory (see the module docstring)."""
        exact = reset_peak()
        start_rss = rss_mib()
        sampler = None if exact else _Sampler()
        start = time.perf_counter()
        try:
            yield
        finally:
            seconds = time.perf_counter() - start
            if exact:
                peak = max(_status_mib("VmHWM") or 0.0, start_rss)
            else:
                peak = sampler.stop()
            self.steps.append(StepRecord(name, seconds, start_rss, peak, "peak counter" if exact else "sampled"))

    def reuse(self, name: str, seconds: float) -> None:
        """Record a step whose output of an earlier run (that took ``seconds``) is reused."""
        self.steps.append(StepRecord(name, float(seconds), None, None, "reused"))

    @property
    def total(self) -> float:
        """Seconds of all steps (a reused step counts with the time of its earlier run)."""
        return sum(record.seconds for record in self.steps)

    @property
    def peak_rss_mib(self) -> float | None:
        """The highest RSS of the measured steps, MiB; None when every step was reused."""
        peaks = [record.peak_rss_mib for record in self.steps if record.peak_rss_mib is not None]
        return max(peaks) if peaks else None

    def as_dict(self) -> dict[str, dict]:
        """step name -> {seconds, start_rss_mib, peak_rss_mib, added_mib, method}."""
        return {record.name: record.to_dict() for record in self.steps}
