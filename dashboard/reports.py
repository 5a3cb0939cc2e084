"""A patient's report for a period: emotion states by day, alerts and how fast nurses answered,
what the robot decided, and the patient's survey answers.

The figures come from the history's per-minute rollups for what has been rolled up (robot.history:
about 1,440 rows a day, whatever the frame rate) and from the per-frame decisions only for the
last minutes since, counted in the database; so a report over months stays fast, and it stays
the same after the per-frame records are gone.
"""

import datetime
import statistics
from dataclasses import dataclass

from django.db.models import Case, Count, FloatField, Value, When
from django.db.models.fields.json import KT
from django.db.models.functions import Cast, TruncDate
from django.utils import timezone

from dashboard import timefmt
from dashboard.models import Alert
from robot.models import Decision, HistoryMark, MinuteRollup

MAX_DAYS = 366
MOODS = ("distressed", "calm", "content", "not read")


class PeriodError(ValueError):
    """A period that cannot be read; the message says what to enter."""


@dataclass(frozen=True)
class Period:
    first_day: datetime.date
    last_day: datetime.date

    @property
    def start(self) -> datetime.datetime:
        return timezone.make_aware(datetime.datetime.combine(self.first_day, datetime.time.min))

    @property
    def end(self) -> datetime.datetime:
        """The moment after the last day: the period is [start, end)."""
        day_after = self.last_day + datetime.timedelta(days=1)
        return timezone.make_aware(datetime.datetime.combine(day_after, datetime.time.min))

    @property
    def days(self) -> list[datetime.date]:
        count = (self.last_day - self.first_day).days + 1
        return [self.first_day + datetime.timedelta(days=n) for n in range(count)]

    def as_params(self) -> str:
        return f"from={self.first_day.isoformat()}&to={self.last_day.isoformat()}"


def parse_period(params, default_days: int = 7) -> Period:
    """The ``from`` and ``to`` dates (YYYY-MM-DD, both included); the last week by default."""
    today = timezone.localdate()

    def day(name: str, default: datetime.date) -> datetime.date:
        text = (params.get(name) or "").strip()
        if not text:
            return default
        parsed = timefmt.parse_day(text)
        if parsed is None:
            raise PeriodError(f"“{name}” must be a date like 31 Dec 2026, not {text!r}.")
        return parsed

    last = day("to", today)
    first = day("from", last - datetime.timedelta(days=default_days - 1))
    if first > last:
        raise PeriodError("The period starts after it ends: “from” must not be after “to”.")
    if (last - first).days + 1 > MAX_DAYS:
        raise PeriodError(f"Choose a period of at most {MAX_DAYS} days.")
    return Period(first, last)


def _with_mood(decisions):
    """Decisions annotated with the emotion state in words, as mood_of() gives it."""
    valence = Cast(KT("perception__valence"), FloatField())
    return decisions.annotate(valence=valence).annotate(
        mood=Case(
            When(valence__isnull=True, then=Value("not read")),
            When(valence__lte=-0.3, then=Value("distressed")),
            When(valence__gte=0.3, then=Value("content")),
            default=Value("calm"),
        )
    )


def _rolled_until(period: Period) -> datetime.datetime:
    """Where the rolled-up part of the period ends and the per-frame part begins."""
    mark = HistoryMark.objects.filter(name="rolled_up").values_list("at", flat=True).first()
    if mark is None:
        return period.start
    return min(max(mark, period.start), period.end)


@dataclass
class Counts:
    """What the robot read and did over the period, frame by frame."""

    moods: dict[str, list[int]]
    behaviour: dict[str, int]

    @property
    def frames(self) -> int:
        return sum(sum(counts) for counts in self.moods.values())


def counts(patient, period: Period) -> Counts:
    """For each emotion state, how many frames of each day read it; and for each behaviour, in
    how many frames it was in force."""
    index = {day: n for n, day in enumerate(period.days)}
    moods = {mood: [0] * len(index) for mood in MOODS}
    behaviour: dict[str, int] = {}
    split = _rolled_until(period)
    minutes = MinuteRollup.objects.filter(
        patient=patient, minute__gte=period.start, minute__lt=split
    )
    for minute, by_mood, in_force in minutes.values_list("minute", "moods", "behaviour").iterator(
        chunk_size=2000
    ):
        day = timezone.localdate(minute)
        if day in index:
            for mood, frames in by_mood.items():
                moods[mood][index[day]] += frames
        for name, frames in in_force.items():
            behaviour[name] = behaviour.get(name, 0) + frames
    decisions = Decision.objects.filter(patient=patient, ts__gte=split, ts__lt=period.end)
    grouped = (
        _with_mood(decisions)
        .annotate(day=TruncDate("ts"))
        .values("day", "mood")
        .annotate(n=Count("pk"))
    )
    for row in grouped:
        if row["day"] in index:
            moods[row["mood"]][index[row["day"]]] += row["n"]
    # Actions are a short list per decision; counting them here keeps the query portable.
    for names, expression in decisions.values_list("actions", "expression").iterator():
        for name in names:
            behaviour[name] = behaviour.get(name, 0) + 1
        if expression == "smile":
            behaviour["smile"] = behaviour.get("smile", 0) + 1
    return Counts(moods, behaviour)


def mood_by_day(patient, period: Period) -> dict[str, list[int]]:
    """For each emotion state, how many frames of each day of the period read it."""
    return counts(patient, period).moods


def alerts_in(patient, period: Period):
    return (
        Alert.objects.filter(patient=patient, raised_at__gte=period.start, raised_at__lt=period.end)
        .select_related("acknowledged_by", "resolved_by")
        .prefetch_related("events__by")
        .order_by("raised_at")
    )


def seconds_between(start, end) -> float | None:
    return None if start is None or end is None else (end - start).total_seconds()


@dataclass
class PatientReport:
    patient: object
    period: Period
    mood_by_day: dict[str, list[int]]
    decisions: int
    actions: dict[str, int]
    smiles: int
    alerts: list
    outcomes: dict[str, int]
    median_response_s: float | None
    escalated: int
    surveys: list


def patient_report(patient, period: Period) -> PatientReport:
    counted = counts(patient, period)
    actions = {name: n for name, n in counted.behaviour.items() if name != "smile"}
    alerts = list(alerts_in(patient, period))
    for alert in alerts:
        alert.response_s = seconds_between(alert.raised_at, alert.acknowledged_at)
    answered = [
        alert.response_s
        for alert in alerts
        if alert.response_s is not None and alert.outcome != Alert.Outcome.MISSED
    ]
    outcomes = {label: 0 for label in Alert.Outcome.labels}
    for alert in alerts:
        if alert.outcome:
            outcomes[alert.get_outcome_display()] += 1
    surveys = patient.surveys.filter(
        recorded_at__gte=period.start, recorded_at__lt=period.end
    ).select_related("recorded_by")
    return PatientReport(
        patient=patient,
        period=period,
        mood_by_day=counted.moods,
        decisions=counted.frames,
        actions=actions,
        smiles=counted.behaviour.get("smile", 0),
        alerts=alerts,
        outcomes=outcomes,
        median_response_s=statistics.median(answered) if answered else None,
        escalated=sum(alert.escalated_at is not None for alert in alerts),
        surveys=list(surveys),
    )
