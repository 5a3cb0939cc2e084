"""History in tiers: what a ward keeps of its robots' frames, and for how long (DESIGN.md §6).

A robot sends five observations a second; each becomes a decision. Kept whole for ever, a ward's
history would grow by about a gigabyte a robot-day and every page over it would slow down. So:

- **Raw** (per frame: the observation's readings, the decision's trace) lives for
  ``settings.RAW_RETENTION_HOURS`` (72 h by default): replay, the timeline's short windows, the
  frames of a moment.
- **Kept for good**: every decision where behaviour changed (a call, a recording or a smile
  starting or stopping), with its full explanation; the *episodes*, contiguous spans of one
  visit in one emotion state and one behaviour (kept up to date as decisions come); one
  *rollup* per patient and minute (emotion states, valence, each reading, C for each
  behaviour, what was missing, calls); and, elsewhere, alerts and surveys.

``keep_history`` (celery beat every minute; in process the server runs it) rolls the
complete minutes up, then removes the raw records older than the retention window, in bounded
batches. It is idempotent (a minute is rolled up afresh from its decisions, replacing what was
there) and resumable (marks say how far each part has got, and move only once a batch has
committed), and it never touches an observation whose frame is kept in a recording, nor one in
the window of a replay that is running (``HistoryHold``).
"""

import datetime
import logging
import time
from collections import defaultdict

from django.conf import settings
from django.db import transaction
from django.db.models import ProtectedError, Q
from django.utils import timezone

from robot.events import mood_of
from robot.models import (
    Decision,
    Episode,
    HistoryHold,
    HistoryMark,
    MinuteRollup,
    Observation,
    RobotCommand,
    VisitState,
)
from robot.perception.fusion import negative_share
from robot.vocabulary import BEHAVIOURS, MODALITIES

logger = logging.getLogger(__name__)

MINUTE = datetime.timedelta(minutes=1)
# A minute is rolled up once no frame of it can still be arriving or waiting to be decided.
SETTLED_AFTER = datetime.timedelta(minutes=2)
# A visit's frames this far apart begin a new episode even in the same state (the robot paused).
EPISODE_GAP = datetime.timedelta(seconds=60)
# Work per batch, so one run never holds the database for long.
ROLLUP_MINUTES_PER_BATCH = 30
PURGE_ROWS_PER_BATCH = 2000


# ------------------------------------------------------------------------------------ episodes


def episode_state(decision: Decision) -> tuple[str, list[str], str]:
    """What an episode holds steady: the emotion state, as the robot's own appraisal has felt it
    (steadier than one frame's reading), the actions in force and the expression."""
    felt = (
        decision.affect.get("valence") if decision.perception.get("valence") is not None else None
    )
    return mood_of(felt), sorted(decision.actions), decision.expression


def extend_episode(memory: VisitState, decision: Decision) -> Episode:
    """Inside the decision's transaction: extend the visit's episode with the decision, or begin
    a new one when the state changed (or after a pause); the episode, also set as the memory's
    (which the caller saves)."""
    episode = next_episode(memory.episode, decision)
    episode.save()
    # The caller writes the visit's memory, its episode with it.
    memory.episode = episode
    return episode


def next_episode(episode: Episode | None, decision: Decision) -> Episode:
    """``episode`` extended with the decision, or a new one when the state changed (or after a
    pause); not saved (a history written in bulk saves its episodes together)."""
    mood, actions, expression = episode_state(decision)
    valence = decision.perception.get("valence")
    calling = [r["rule"] for r in decision.reasons.get("call", [])]
    continues = (
        episode is not None
        and (episode.mood, sorted(episode.actions), episode.expression)
        == (mood, actions, expression)
        and decision.ts - episode.ended_at <= EPISODE_GAP
        and decision.ts >= episode.ended_at
    )
    if not continues:
        episode = Episode(
            visit_id=decision.visit_id,
            patient_id=decision.patient_id,
            started_at=decision.ts,
            ended_at=decision.ts,
            mood=mood,
            actions=actions,
            expression=expression,
            frames=0,
            first_decision=decision,
        )
    episode.ended_at = decision.ts
    episode.frames += 1
    if valence is not None:
        episode.valence_sum += valence
        episode.valence_frames += 1
        episode.valence_min = (
            valence if episode.valence_min is None else min(episode.valence_min, valence)
        )
        episode.valence_max = (
            valence if episode.valence_max is None else max(episode.valence_max, valence)
        )
    episode.call_max = max(episode.call_max, decision.appraisal.get("call", 0.0))
    episode.calls += int(decision.call_raised)
    for rule in calling:
        episode.reasons[str(rule)] = episode.reasons.get(str(rule), 0) + 1
    return episode


# ------------------------------------------------------------------------------------- rollups


def _floor_minute(at: datetime.datetime) -> datetime.datetime:
    return at.replace(second=0, microsecond=0)


def _mark(name: str) -> datetime.datetime | None:
    return HistoryMark.objects.filter(name=name).values_list("at", flat=True).first()


def _set_mark(name: str, at: datetime.datetime) -> None:
    HistoryMark.objects.update_or_create(name=name, defaults={"at": at})


class MinuteSums:
    """The running sums of one patient's minute."""

    def __init__(self):
        self.frames = 0
        self.moods: dict[str, int] = defaultdict(int)
        self.valences: list[float] = []
        self.readings: dict[str, list[float]] = defaultdict(list)
        self.appraisal: dict[str, list[float]] = defaultdict(list)
        self.behaviour: dict[str, int] = defaultdict(int)
        self.missing: dict[str, int] = defaultdict(int)
        self.calls = self.smiles = self.recordings = 0

    def add(
        self, perception, inputs, appraisal, actions, expression, call_raised, changes, emotions
    ):
        self.frames += 1
        valence = perception.get("valence")
        self.moods[mood_of(valence)] += 1
        if valence is not None:
            self.valences.append(valence)
        values = inputs.get("values", {})
        missing = set(inputs.get("missing", []))
        for name in ("sound", "head"):
            if name in values and name not in missing:
                self.readings[name].append(values[name])
        for name in missing:
            self.missing[name] += 1
        for modality in MODALITIES:
            share = negative_share((emotions or {}).get(modality))
            if share is not None:
                self.readings[f"{modality}_negative"].append(share)
        for behaviour in BEHAVIOURS:
            if behaviour in appraisal:
                self.appraisal[behaviour].append(appraisal[behaviour])
        for action in actions:
            self.behaviour[action] += 1
        if expression == "smile":
            self.behaviour["smile"] += 1
        self.calls += int(call_raised)
        self.smiles += int((changes or {}).get("smile") == "started")
        self.recordings += int((changes or {}).get("record") == "started")

    def row(self, patient_id: int, minute: datetime.datetime) -> MinuteRollup:
        def mean(values: list[float]) -> float | None:
            return round(sum(values) / len(values), 4) if values else None

        def stats(values: list[float]) -> list:
            return [mean(values), min(values), max(values), len(values)]

        columns: dict[str, float | None] = {}
        for behaviour in BEHAVIOURS:
            values = self.appraisal.get(behaviour, [])
            columns[f"{behaviour}_mean"] = mean(values)
            columns[f"{behaviour}_max"] = max(values, default=None)
        for modality in MODALITIES:
            columns[f"{modality}_negative"] = mean(self.readings.get(f"{modality}_negative", []))
        return MinuteRollup(
            patient_id=patient_id,
            minute=minute,
            frames=self.frames,
            moods=dict(self.moods),
            valence_mean=mean(self.valences),
            valence_min=min(self.valences, default=None),
            valence_max=max(self.valences, default=None),
            readings={name: stats(values) for name, values in self.readings.items()},
            behaviour=dict(self.behaviour),
            missing=dict(self.missing),
            calls=self.calls,
            smiles=self.smiles,
            recordings=self.recordings,
            **columns,
        )


def roll_up_minutes(start: datetime.datetime, end: datetime.datetime) -> int:
    """Roll up every patient's minutes in [start, end) from their decisions, replacing what was
    rolled up before; how many minutes were written."""
    minutes: dict[tuple[int, datetime.datetime], MinuteSums] = defaultdict(MinuteSums)
    decisions = (
        Decision.objects.filter(ts__gte=start, ts__lt=end)
        .order_by("ts")
        .values_list(
            "patient_id",
            "ts",
            "perception",
            "inputs",
            "appraisal",
            "actions",
            "expression",
            "call_raised",
            "changes",
            "observation__emotions",
        )
    )
    for patient_id, ts, *fields in decisions.iterator(chunk_size=2000):
        minutes[(patient_id, _floor_minute(ts))].add(*fields)
    with transaction.atomic():
        MinuteRollup.objects.filter(minute__gte=start, minute__lt=end).delete()
        MinuteRollup.objects.bulk_create(
            [sums.row(patient_id, minute) for (patient_id, minute), sums in minutes.items()],
            batch_size=500,
        )
    return len(minutes)


def roll_up(now: datetime.datetime | None = None, most_batches: int = 1_000_000) -> int:
    """Roll up the settled minutes since the last run, a batch at a time; minutes written."""
    until = _floor_minute((now or timezone.now()) - SETTLED_AFTER)
    start = _mark("rolled_up")
    if start is None:
        first = Decision.objects.order_by("ts").values_list("ts", flat=True).first()
        if first is None:
            return 0
        start = _floor_minute(first)
    written = 0
    for _ in range(most_batches):
        if start >= until:
            break
        end = min(until, start + ROLLUP_MINUTES_PER_BATCH * MINUTE)
        written += roll_up_minutes(start, end)
        _set_mark("rolled_up", end)
        start = end
    return written


# --------------------------------------------------------------------------------------- purge


def _held() -> Q:
    """Observations no purge may touch: those in the window of a running replay."""
    held = Q(pk__in=[])
    for start, end in HistoryHold.objects.filter(expires_at__gt=timezone.now()).values_list(
        "start", "end"
    ):
        held |= Q(ts__gte=start, ts__lte=end)
    return held


def purge_batch(
    limit: datetime.datetime, since: datetime.datetime | None
) -> tuple[int, datetime.datetime]:
    """Remove one batch of raw records older than ``limit``, from ``since`` on, and return how
    many went and where the next batch starts (``limit`` once nothing is left before it)."""
    window = Observation.objects.filter(ts__lt=limit)
    if since is not None:
        window = window.filter(ts__gte=since)
    batch = list(window.order_by("ts").values_list("pk", "ts")[:PURGE_ROWS_PER_BATCH])
    if len(batch) < PURGE_ROWS_PER_BATCH:
        nxt = limit
    else:
        # What is kept before the batch's last instant is never looked at again; a few frames
        # of that instant may be looked at twice.
        nxt = batch[-1][1]
        if nxt == batch[0][1]:
            nxt += datetime.timedelta(microseconds=1)
    ids = [pk for pk, _ in batch]
    doomed = list(
        Observation.objects.filter(pk__in=ids, frame="")
        .exclude(_held())
        .filter(Q(decision__isnull=True) | Q(decision__changes={}, decision__call_raised=False))
        .values_list("pk", flat=True)
    )
    with transaction.atomic():
        try:
            Decision.objects.filter(observation_id__in=doomed).delete()
        except ProtectedError as error:
            # A decision another record still names (a missed call a nurse reported) stays.
            named = [getattr(obj, "decision_id", None) for obj in error.protected_objects]
            keep = set(
                Decision.objects.filter(pk__in=named).values_list("observation_id", flat=True)
            )
            doomed = [pk for pk in doomed if pk not in keep]
            Decision.objects.filter(observation_id__in=doomed).delete()
        removed, _ = Observation.objects.filter(pk__in=doomed).delete()
    return removed, nxt


def purge(now: datetime.datetime | None = None, most_batches: int = 1_000_000) -> int:
    """Remove the raw records past the retention window that were rolled up; how many."""
    now = now or timezone.now()
    limit = now - datetime.timedelta(hours=settings.RAW_RETENTION_HOURS)
    rolled = _mark("rolled_up")
    if rolled is None:
        return 0
    limit = min(limit, rolled)
    since = _mark("purged")
    removed = 0
    for _ in range(most_batches):
        if since is not None and since >= limit:
            break
        count, since = purge_batch(limit, since)
        _set_mark("purged", since)
        removed += count
    # Commands are kept as long as what they answered: a person's, and the approach's, as raw.
    RobotCommand.objects.filter(created_at__lt=limit, decision__isnull=True).delete()
    return removed


def keep_history(now: datetime.datetime | None = None, budget_s: float = 20.0) -> dict:
    """Roll up, then purge, each in batches, until nothing is left or ``budget_s`` is spent."""
    started = time.monotonic()
    rolled = removed = 0
    while time.monotonic() - started < budget_s:
        step_rolled = roll_up(now, most_batches=1)
        rolled += step_rolled
        if step_rolled == 0 and _caught_up(now):
            break
    while time.monotonic() - started < budget_s and not _purged_up(now):
        removed += purge(now, most_batches=1)
    return {"minutes_rolled_up": rolled, "raw_removed": removed}


def _caught_up(now: datetime.datetime | None) -> bool:
    mark = _mark("rolled_up")
    until = _floor_minute((now or timezone.now()) - SETTLED_AFTER)
    return mark is None or mark >= until


def _purged_up(now: datetime.datetime | None) -> bool:
    rolled, purged = _mark("rolled_up"), _mark("purged")
    if rolled is None:
        return True
    limit = min(
        rolled, (now or timezone.now()) - datetime.timedelta(hours=settings.RAW_RETENTION_HOURS)
    )
    return purged is not None and purged >= limit
