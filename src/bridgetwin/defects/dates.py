"""Dates given by a person (command line, web filters): ISO dates or date-times."""

from __future__ import annotations

import datetime as dt

from bridgetwin.core.errors import BridgetwinError, ParameterError


def parse_when(text: str | None, end: bool = False, error: type[BridgetwinError] = ParameterError) -> dt.datetime | None:
    """An ISO date or date-time, as naive UTC; None for no text. A bare date as an upper
    bound (``end``) means the whole of its day.

    >>> parse_when("2026-12-17", end=True)
    datetime.datetime(2026, 12, 17, 23, 59, 59, 999999)
    """
    if not text:
        return None
    try:
        value = dt.datetime.fromisoformat(text)
    except ValueError:
        raise error(f"date {text!r}: use YYYY-MM-DD or YYYY-MM-DDTHH:MM[:SS]") from None
    if value.tzinfo is not None:
        value = value.astimezone(dt.UTC).replace(tzinfo=None)
    if end and len(text) == 10:
        value += dt.timedelta(days=1, microseconds=-1)
    return value
