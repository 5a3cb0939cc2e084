"""A patient's report for a period: emotion states by day, alerts and how fast nurses answered,
what the robot decided, and the patient's survey answers.

The figures are counted in the database (one grouped query per table), so a report over
months of decisions stays fast.
"""

import datetime
import statistics
from dataclasses import dataclass

from django.db.models import Case, Count, FloatField, Value, When
from django.db.models.fields.json import KT
from django.db.models.functions import Cast, TruncDate
from django.utils import timezone

from dashboard.models import Alert
from robot.models import Decision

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
        try:
            return datetime.date.fromisoformat(text)
        except ValueError:
            raise PeriodError(f"“{name}” must be a date like 2026-12-31, not {text!r}.") from None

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


def mood_by_day(patient, period: Period) -> dict[str, list[int]]:
    """For each emotion state, how many decisions of each day of the period read it."""
    decisions = Decision.objects.filter(patient=patient, ts__gte=period.start, ts__lt=period.end)
    counts = (
        _with_mood(decisions)
        .annotate(day=TruncDate("ts"))
        .values("day", "mood")
        .annotate(n=Count("pk"))
    )
    index = {day: n for n, day in enumerate(period.days)}
    series = {mood: [0] * len(index) for mood in MOODS}
    for row in counts:
        if row["day"] in index:
            series[row["mood"]][index[row["day"]]] = row["n"]
    return series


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
    decisions = Decision.objects.filter(patient=patient, ts__gte=period.start, ts__lt=period.end)
    moods = mood_by_day(patient, period)
    actions: dict[str, int] = {}
    # Actions are a short list per decision; counting them here keeps the query portable.
    for names in decisions.values_list("actions", flat=True).iterator():
        for name in names:
            actions[name] = actions.get(name, 0) + 1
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
        mood_by_day=moods,
        decisions=sum(sum(counts) for counts in moods.values()),
        actions=actions,
        smiles=decisions.filter(expression="smile").count(),
        alerts=alerts,
        outcomes=outcomes,
        median_response_s=statistics.median(answered) if answered else None,
        escalated=sum(alert.escalated_at is not None for alert in alerts),
        surveys=list(surveys),
    )
