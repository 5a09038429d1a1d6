"""A study's clock times as the pages write them, in the one date format of config/formats/en/formats.py."""

from __future__ import annotations

import datetime as dt

from django.utils import formats


def clock_text(when: dt.datetime, first_day: dt.date, *, seconds: bool = True) -> str:
    """``07:30:05`` on the study's first day, ``11 Mar 2026 07:30:05`` after it (a multi-day recording):
    the date in the site's one format (``DATE_FORMAT``), never a second way of writing it; without ``seconds``
    ``07:30`` (an interval's start)."""
    time = f"{when:%H:%M:%S}" if seconds else f"{when:%H:%M}"
    if when.date() == first_day:
        return time
    return f"{formats.date_format(when.date(), 'DATE_FORMAT')} {time}"
