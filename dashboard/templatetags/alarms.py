"""The alarm component: ``{% alarms ward %}`` on any page that shows a ward's people, and the
words of an alert (its priority's sign, its status, its history)."""

from django import template

from dashboard import alerts
from dashboard.models import Alert

register = template.Library()


@register.inclusion_tag("dashboard/_alarms.html", takes_context=True)
def alarms(context, ward, buttons=True):
    """The banner, sound, tab title and notifications of every unanswered alert of ``ward``.

    ``buttons=False`` on a page that already lists the alerts with their answers.
    """
    request = context["request"]
    return {
        **alerts.alarm_context(ward, request, buttons, request.get_full_path()),
        "perms": context.get("perms"),
        "csrf_token": context.get("csrf_token"),
    }


@register.filter
def alarm_sign(alert: Alert | None) -> str:
    return alerts.PRIORITY_SIGNS[Alert.Priority(alert.priority)] if alert else "!!!"


@register.filter
def alert_status(alert: Alert | None) -> str:
    return alerts.status(alert) if alert else ""


@register.filter
def alert_history(alert: Alert | None) -> list[str]:
    return alerts.history(alert) if alert else []
