"""The points of a patient's emotion timeline, and what the robot saw at one of its moments.

The timeline covers the whole window asked for, from a minute to a month, with at most
``MAX_POINTS`` points, whatever the length of the history:

- the last minutes, which the history has not rolled up yet (and a short window entirely),
  are the per-frame decisions, the same summaries the ward socket pushes live, so a page that
  loads history and then listens draws one curve; thinned to one frame in a few seconds when
  there are many, keeping each slice's lowest valence and highest C and every change;
- before that, the per-minute rollups, one point a minute, or one an hour over long windows
  (the database sums them up): the mean valence and, so that no peak is lost, the lowest, the
  highest C, and a marker wherever the robot called, smiled or began recording.
"""

import datetime

from django.db.models import Avg, Count, Max, Min, Sum
from django.db.models.functions import TruncHour
from django.urls import reverse
from django.utils import timezone

from robot.cognition.explain import explain
from robot.events import decision_summary, mood_of
from robot.models import Decision, HistoryMark, MinuteRollup, Observation
from robot.vocabulary import MODALITIES

MAX_POINTS = 2_000
# Per-frame points of the last stretch: at most this many rows are read, the newest first.
MOST_RAW_ROWS = 6_000
# Longer windows than this are summed up by the hour.
MINUTE_POINTS_UP_TO = datetime.timedelta(minutes=MAX_POINTS)
# The fields of a decision and its observation that its point (decision_summary) reads.
SUMMARY_FIELDS = (
    "ts",
    "patient",
    "robot",
    "perception",
    "appraisal",
    "actions",
    "expression",
    "call_raised",
    "changes",
    "observation__emotions",
)
# A click on the timeline shows the frame recorded nearest that moment, if one is this close.
NEAREST_FRAME_S = 5.0


def timeline(patient, hours: float, now: datetime.datetime | None = None) -> list[dict]:
    """The patient's points over the last ``hours``, oldest first."""
    now = now or timezone.now()
    since = now - datetime.timedelta(hours=hours)
    rolled = HistoryMark.objects.filter(name="rolled_up").values_list("at", flat=True).first()
    raw_from = since if rolled is None or rolled <= since else rolled
    points = _rolled_points(patient, since, raw_from, now - since) if raw_from > since else []
    return points + _raw_points(patient, raw_from, now)


def _raw_points(patient, start: datetime.datetime, end: datetime.datetime) -> list[dict]:
    decisions = list(
        Decision.objects.filter(patient=patient, ts__gte=start, ts__lte=end)
        .select_related("observation")
        # What a point shows: the trace's other fields are most of a decision's bytes.
        .only(*SUMMARY_FIELDS)
        .order_by("-ts")[:MOST_RAW_ROWS]
    )[::-1]
    if len(decisions) <= MAX_POINTS:
        return [decision_summary(decision) for decision in decisions]
    # Thinned in slices: each keeps the frame of its lowest valence, of its highest C for
    # calling, and every frame where behaviour changed.
    size = -(-len(decisions) // (MAX_POINTS // 3))
    kept = []
    for at in range(0, len(decisions), size):
        chunk = decisions[at : at + size]
        chosen = {d.pk: d for d in chunk if d.changes}
        read = [d for d in chunk if d.perception.get("valence") is not None]
        if read:
            lowest = min(read, key=lambda d: d.perception["valence"])
            chosen.setdefault(lowest.pk, lowest)
        loudest = max(chunk, key=lambda d: d.appraisal.get("call", 0.0))
        chosen.setdefault(loudest.pk, loudest)
        kept += sorted(chosen.values(), key=lambda d: d.ts)
    return [decision_summary(decision) for decision in kept]


def _rolled_points(patient, start, end, window: datetime.timedelta) -> list[dict]:
    rows = MinuteRollup.objects.filter(patient=patient, minute__gte=start, minute__lt=end)
    if window <= MINUTE_POINTS_UP_TO:
        return [_point_of(row.minute, _fields_of(row)) for row in rows.order_by("minute")]
    hours = (
        rows.annotate(hour=TruncHour("minute"))
        .values("hour")
        .annotate(
            frames=Sum("frames"),
            valence_mean=Avg("valence_mean"),
            valence_min=Min("valence_min"),
            valence_max=Max("valence_max"),
            call_max=Max("call_max"),
            smile_max=Max("smile_max"),
            calls=Sum("calls"),
            smiles=Sum("smiles"),
            recordings=Sum("recordings"),
            **{f"{m}_negative": Avg(f"{m}_negative") for m in MODALITIES},
        )
        .order_by("hour")
    )
    return [_point_of(row["hour"], row) for row in hours]


def _fields_of(row: MinuteRollup) -> dict:
    names = (
        "frames",
        "valence_mean",
        "valence_min",
        "valence_max",
        "call_max",
        "smile_max",
        "calls",
        "smiles",
        "recordings",
        *(f"{m}_negative" for m in MODALITIES),
    )
    return {name: getattr(row, name) for name in names}


def _point_of(at: datetime.datetime, row: dict) -> dict:
    """A summed-up point, in the shape of a decision's summary (what the page draws)."""
    changes = {}
    if row["smiles"]:
        changes["smile"] = "started"
    if row["recordings"]:
        changes["record"] = "started"
    return {
        "ts": at.isoformat(),
        "mood": mood_of(row["valence_mean"]),
        "valence": row["valence_mean"],
        "valence_min": row["valence_min"],
        "valence_max": row["valence_max"],
        "appraisal": {"call": row["call_max"] or 0.0, "smile": row["smile_max"] or 0.0},
        "negative": {m: row[f"{m}_negative"] for m in MODALITIES},
        "call_raised": bool(row["calls"]),
        "changes": changes,
        "frames": row["frames"],
        "summed": True,
    }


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
