"""The points of a patient's emotion timeline, and what the robot saw at one of its moments.

Points are the same summaries the ward socket pushes live, so a page that loads history and
then listens draws one curve.
"""

import datetime

from django.db.models import Count
from django.urls import reverse
from django.utils import timezone

from robot.cognition.explain import explain
from robot.events import decision_summary
from robot.models import Decision, Observation

MAX_POINTS = 20_000
# A click on the timeline shows the frame recorded nearest that moment, if one is this close.
NEAREST_FRAME_S = 5.0


def timeline(patient, hours: float) -> list[dict]:
    since = timezone.now() - datetime.timedelta(hours=hours)
    decisions = (
        Decision.objects.filter(patient=patient, ts__gte=since)
        .select_related("observation")
        .order_by("-ts")[:MAX_POINTS]
    )
    return [decision_summary(decision) for decision in reversed(decisions)]


def nearest_frame(patient, at: datetime.datetime, within_s: float = NEAREST_FRAME_S):
    """The patient's recorded observation closest to ``at``, or None beyond ``within_s``."""
    window = datetime.timedelta(seconds=within_s)
    recorded = Observation.objects.filter(visit__patient=patient).exclude(frame="")
    before = recorded.filter(ts__lte=at, ts__gte=at - window).order_by("-ts").first()
    after = recorded.filter(ts__gt=at, ts__lte=at + window).order_by("ts").first()
    candidates = [o for o in (before, after) if o is not None]
    return min(candidates, key=lambda o: abs(o.ts - at), default=None)


def moment(patient, at: datetime.datetime) -> dict:
    """What the robot saw nearest ``at`` and what it decided from it, for the patient page."""
    observation = nearest_frame(patient, at)
    if observation is None:
        return {
            "at": at.isoformat(),
            "frame": None,
            "message": f"No frame was recorded within {NEAREST_FRAME_S:g} s of this moment.",
        }
    decision = Decision.objects.filter(observation=observation).first()
    recording = reverse("dashboard-recording", args=[patient.pk, observation.visit_id])
    return {
        "at": at.isoformat(),
        "frame": reverse("dashboard-frame", args=[observation.pk]),
        "observation": observation.pk,
        "ts": observation.ts.isoformat(),
        "sound_db": observation.sound_db,
        "recording": f"{recording}?at={observation.pk}",
        "decision": None
        if decision is None
        else {
            "actions": decision.actions,
            "expression": decision.expression,
            "call": decision.appraisal.get("call"),
            "call_raised": decision.call_raised,
            "explanation": explain(decision),
        },
    }


def recorded_visits(patient, latest: int) -> list:
    """The patient's latest visits that kept frames, with how many (an indexed count)."""
    visits = list(patient.visits.select_related("robot").order_by("-started_at")[:latest])
    counts = dict(
        Observation.objects.filter(visit__in=visits)
        .exclude(frame="")
        .order_by()
        .values_list("visit")
        .annotate(n=Count("pk"))
    )
    for visit in visits:
        visit.frames = counts.get(visit.pk, 0)
    return [visit for visit in visits if visit.frames]
