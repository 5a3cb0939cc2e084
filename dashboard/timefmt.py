"""One way to write a time on every page: 24-hour, in the hospital's ``TIME_ZONE``.

``16 Dec 2026 13:27:44`` in full, ``13:27:44`` as a clock, ``16 Dec 2026`` as a day, and
``3 min ago`` where the age matters more than the moment. ``static/dashboard/time.js``
writes exactly the same words in the browser, so a page's server-rendered times and the
ones its socket adds read alike.
"""

import datetime
import re

from django.utils import timezone

MONTHS = ("Jan", "Feb", "Mar", "Apr", "May", "Jun", "Jul", "Aug", "Sep", "Oct", "Nov", "Dec")
STYLES = ("full", "clock", "day", "ago")


def _local(value: datetime.datetime) -> datetime.datetime:
    if timezone.is_naive(value):
        value = timezone.make_aware(value, datetime.UTC)
    return timezone.localtime(value)


def day(value: datetime.date) -> str:
    if isinstance(value, datetime.datetime):
        value = _local(value)
    return f"{value.day} {MONTHS[value.month - 1]} {value.year}"


def clock(value: datetime.datetime) -> str:
    return f"{_local(value):%H:%M:%S}"


def full(value: datetime.datetime) -> str:
    return f"{day(value)} {clock(value)}"


def ago(value: datetime.datetime, now: datetime.datetime | None = None) -> str:
    seconds = ((now or timezone.now()) - value).total_seconds()
    if seconds < 10:
        return "just now"
    if seconds < 60:
        return f"{int(seconds)} s ago"
    if seconds < 3600:
        return f"{int(seconds // 60)} min ago"
    if seconds < 86400:
        return f"{int(seconds // 3600)} h ago"
    days = int(seconds // 86400)
    return f"{days} day{'s' if days != 1 else ''} ago"


def span(first: datetime.datetime, last: datetime.datetime) -> str:
    """``13:26:58–13:27:44``, with the day in front when it is not the same for both."""
    if day(first) == day(last):
        return f"{clock(first)}–{clock(last)}" if clock(first) != clock(last) else clock(first)
    return f"{full(first)} – {full(last)}"


_DAY = re.compile(r"^\s*(\d{1,2})\s+([A-Za-z]{3})[a-z]*\.?\s+(\d{4})\s*$")
_MOMENT = re.compile(
    r"^\s*(\d{1,2}\s+[A-Za-z]{3}[a-z]*\.?\s+\d{4})[\s,]+(\d{1,2}):(\d{2})(?::(\d{2}))?\s*$"
)


def parse_day(text: str) -> datetime.date | None:
    """``16 Dec 2026`` (as written here) or ``2026-12-16``; None if it is neither."""
    text = (text or "").strip()
    try:
        return datetime.date.fromisoformat(text)
    except ValueError:
        pass
    match = _DAY.match(text)
    if not match:
        return None
    months = [m.lower() for m in MONTHS]
    try:
        month = months.index(match[2].lower()) + 1
        return datetime.date(int(match[3]), month, int(match[1]))
    except ValueError:
        return None


def parse_moment(text: str) -> datetime.datetime | None:
    """``16 Dec 2026 16:14`` (seconds optional) or ISO ``2026-12-16T16:14``, as a naive
    datetime the caller makes aware in the hospital's time zone; None if neither."""
    text = (text or "").strip()
    try:
        moment = datetime.datetime.fromisoformat(text)
    except ValueError:
        match = _MOMENT.match(text)
        day_part = parse_day(match[1]) if match else None
        if day_part is None:
            return None
        try:
            time_part = datetime.time(int(match[2]), int(match[3]), int(match[4] or 0))
        except ValueError:
            return None
        return datetime.datetime.combine(day_part, time_part)
    return moment.replace(tzinfo=None) if moment.tzinfo is None else moment


def minute(value: datetime.datetime) -> str:
    """A moment to type into a form: ``16 Dec 2026 16:14``."""
    return f"{day(value)} {_local(value):%H:%M}"
