"""The points of a patient's emotion timeline: the same summaries the ward socket pushes live."""

import datetime

from django.utils import timezone

from robot.events import decision_summary
from robot.models import Decision

MAX_POINTS = 20_000


def timeline(patient, hours: float) -> list[dict]:
    since = timezone.now() - datetime.timedelta(hours=hours)
    decisions = (
        Decision.objects.filter(patient=patient, ts__gte=since)
        .select_related("observation")
        .order_by("-ts")[:MAX_POINTS]
    )
    return [decision_summary(decision) for decision in reversed(decisions)]
