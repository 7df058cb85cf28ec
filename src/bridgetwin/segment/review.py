"""Review of uncertain matches (t2 <= score <= t1) by a person.

The queue is ``OUT/review.json``; each decision is written to it at once, so a review
that is interrupted keeps what was decided and resumes with the rest.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from bridgetwin.segment.folder import read_review, record_decision


def pending(out: str | Path) -> list[dict]:
    """The uncertain matches of ``OUT/review.json`` without a decision yet."""
    return [item for item in read_review(out)["items"] if not item["decision"]]


def run_review(out: str | Path, ask: Callable[[dict], str]) -> tuple[int, int]:
    """Ask about every pending match; ``ask(item)`` returns "a" (accept), "r" (reject) or
    "q" (stop here). Returns (decided now, still pending)."""
    items = pending(out)
    decided = 0
    for position, item in enumerate(items):
        answer = ask(item)
        if answer == "q":
            return decided, len(items) - position
        record_decision(out, item["key"], answer == "a")
        decided += 1
    return decided, 0
