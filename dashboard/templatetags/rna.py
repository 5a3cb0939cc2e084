import datetime
from pprint import pformat

from django import template
from django.utils.html import format_html

from dashboard import timefmt
from robot.cognition.explain import explain
from robot.events import mood_of

register = template.Library()
WEIGHT_NAMES = {"ea": "W_EA", "fkbs": "W_FKBS", "p": "W_P"}


@register.filter
def mood(valence):
    return mood_of(valence)


@register.filter
def words(value: str) -> str:
    """call_nurses → call nurses."""
    return str(value).replace("_", " ")


@register.filter
def sum_of(values) -> int:
    return sum(values)


@register.simple_tag
def when_span(first, last):
    """``13:26:58–13:27:44`` (dashboard.timefmt.span), in a ``<time>`` element."""
    return format_html(
        '<time datetime="{}">{}</time>', first.isoformat(), timefmt.span(first, last)
    )


@register.filter
def explanation(decision) -> list[str]:
    """The decision in words, line by line."""
    return explain(decision)


@register.filter
def when(value, style: str = "full"):
    """A time as every page writes it (``dashboard.timefmt``), in a ``<time>`` element.

    ``{{ t|when }}`` 16 Dec 2026 13:27:44 · ``{{ t|when:"clock" }}`` 13:27:44 ·
    ``{{ d|when:"day" }}`` 16 Dec 2026 · ``{{ t|when:"ago" }}`` 3 min ago (kept current by
    time.js, the full time in its title).
    """
    if value in (None, ""):
        return ""
    if style not in timefmt.STYLES:
        raise template.TemplateSyntaxError(f"when: style {style!r} is not one of {timefmt.STYLES}")
    if not isinstance(value, datetime.datetime):
        return format_html('<time datetime="{}">{}</time>', value.isoformat(), timefmt.day(value))
    iso = value.isoformat()
    if style == "ago":
        return format_html(
            '<time datetime="{}" data-ago title="{}">{}</time>',
            iso,
            timefmt.full(value),
            timefmt.ago(value),
        )
    text = getattr(timefmt, style)(value)
    return format_html('<time datetime="{}">{}</time>', iso, text)


@register.filter
def weight(value) -> str:
    """A weight of the cognitive appraisal, as every page shows it: two decimals."""
    if value in (None, ""):
        return "—"
    return f"{float(value):.2f}"


@register.filter
def audit_value(value):
    """An audit entry's before or after: weights as shown everywhere, the rest as data."""
    if value is None:
        return "—"
    if isinstance(value, dict) and set(value) == {"ea", "fkbs", "p"}:
        return " / ".join(f"{name} {weight(value[unit])}" for unit, name in WEIGHT_NAMES.items())
    return format_html(
        "<details><summary>data</summary><pre>{}</pre></details>", pformat(value, width=100)
    )


@register.filter
def day_value(value) -> str:
    """A day for a form's text box, written as pages write it: ``16 Dec 2026``."""
    return timefmt.day(value) if value else ""
