"""A ward's history written in bulk, as the live pipeline and the history's purge leave it
(``manage.py seed_history``; ``bench_history`` measures the pages over it).

Each visit is one of a few template visits whose every frame was decided for real, from
synthetic readings, by the step live decisions use (``robot.cognition.step.decide``). A visit of
the same template at another time holds the same decisions at its own times: the step reads
only the time between frames, so a replay of a seeded visit gives back its recorded decisions.

- Within the retention window, every frame: its observation and its decision, as
  ``robot.pipeline`` stores them.
- Before it, what the purge leaves: the decisions where behaviour changed or a call started,
  with their observations.
- For every day: the episodes (``robot.history.next_episode``), one rollup per patient and
  minute (``robot.history.MinuteSums``), an alert for each call (acknowledged and resolved by a
  nurse), a survey per patient-day; and the history's marks, so its periodic work carries on
  from where the seeded history ends.

Robot ``i`` spends its days beside patient ``i`` of the seeded wards (``patients_per_ward``
patients a ward), one visit after another.
"""

import datetime
import json
import math
import random
import time
from collections import Counter, defaultdict
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cached_property

from django.conf import settings
from django.contrib.auth import get_user_model
from django.db import connection, models, transaction
from django.utils import timezone

from dashboard.alerts import HIGH_PRIORITY_RULES_AT
from dashboard.models import Alert, AlertEvent, Survey, WardMembership
from dashboard.reasons import reason_for
from dashboard.roles import NURSE, assign_role
from robot import history
from robot.cognition import step
from robot.cognition.step import Knowledge, Percept, VisitState
from robot.knowledge.facts import facts_for
from robot.knowledge.rule_bases import active_rule_base, ensure_baseline
from robot.models import (
    Decision,
    Episode,
    HistoryMark,
    MinuteRollup,
    Observation,
    Patient,
    Robot,
    Visit,
    Ward,
    WeightProfile,
)
from robot.models import VisitState as VisitMemory
from robot.precision import CompactJSON
from robot.tooling.scenarios import CALM, DISTRESSED, FACES, HAPPY, LOOKING_DOWN, Reading

WARD_PREFIX = "History ward"
NURSE_NAME = "history-nurse"
BATCH = 2000
# A seeded call is acknowledged, then resolved, this long after it was raised.
ACKNOWLEDGED_AFTER = datetime.timedelta(seconds=45)
RESOLVED_AFTER = datetime.timedelta(minutes=3)

# What a visit of each template holds, as shares of the visit: a quiet hour, an hour with a
# short spell of distress, an hour with a long one.
TEMPLATES: dict[str, tuple[tuple[float, Reading], ...]] = {
    "resting": ((0.45, CALM), (0.1, HAPPY), (0.45, CALM)),
    "unsettled": ((0.3, CALM), (0.15, LOOKING_DOWN), (0.05, DISTRESSED), (0.5, CALM)),
    "distressed": ((0.2, CALM), (0.1, DISTRESSED), (0.4, CALM), (0.05, DISTRESSED), (0.25, CALM)),
}


class SeedError(Exception):
    """The history cannot be seeded as asked (a seeded ward is already there)."""


@dataclass(frozen=True)
class SeedOptions:
    robots: int = 1
    days: int = 30
    patients_per_ward: int = 3
    fps: float = 5.0
    hours_per_day: float = 12.0
    visit_minutes: int = 60
    seed: int = 7


@dataclass
class SeedReport:
    rows: Counter = field(default_factory=Counter)
    seconds: float = 0.0
    decide_seconds: float = 0.0
    frames: int = 0
    raw_from: datetime.datetime | None = None
    first: datetime.datetime | None = None
    last: datetime.datetime | None = None
    wards: list[int] = field(default_factory=list)
    patients: list[int] = field(default_factory=list)

    @property
    def rows_per_s(self) -> float:
        return sum(self.rows.values()) / self.seconds if self.seconds else 0.0


# ------------------------------------------------------------------------------- templates


@dataclass
class Frame:
    """One decided frame of a template visit, its time as an offset from the visit's start."""

    offset: datetime.timedelta
    reading: dict
    record: dict
    timings: dict

    @property
    def kept(self) -> bool:
        """Whether the purge keeps it: behaviour changed, or a call started."""
        return bool(self.record["changes"]) or self.record["call_raised"]

    @cached_property
    def observation_values(self) -> dict:
        return {
            name: dumped(value) if isinstance(value, dict | list) else value
            for name, value in self.reading.items()
        }

    @cached_property
    def decision_values(self) -> dict:
        values = {
            name: dumped(value) if isinstance(value, dict | list) else value
            for name, value in self.record.items()
        }
        return values | {"timings_ms": dumped(self.timings)}


@dataclass
class Template:
    name: str
    frames: list[Frame]
    state: dict
    # The decision of each frame, unsaved, at the template's own times (from ``base``).
    base: datetime.datetime
    decisions: list[Decision]


def _noisy_reading(reading: Reading, rng: random.Random) -> dict:
    """One frame's readings as the robot sends them, each with a little noise."""
    emotions = {}
    if reading.face is not None:
        weights = {e: p * rng.uniform(0.85, 1.15) for e, p in FACES[reading.face].items()}
        total = sum(weights.values())
        emotions["face"] = {
            "probabilities": {e: round(w / total, 4) for e, w in weights.items()},
            "confidence": round(rng.uniform(0.75, 0.95), 3),
            "source": "client",
        }

    def noisy(value: float | None) -> float | None:
        return None if value is None else round(value + rng.gauss(0, 1.5), 1)

    return {
        "emotions": emotions,
        "sound_db": noisy(reading.sound_db),
        "head_pitch": noisy(reading.head_pitch),
        "user_action": reading.action,
        "environment": {},
    }


def decide_template(
    name: str, frames: int, fps: float, base: datetime.datetime, knowledge: Knowledge, weights
) -> Template:
    """A template visit of ``frames`` frames, each decided by the live decision step."""
    phases = TEMPLATES[name]
    rng = random.Random(f"{name}-{frames}")
    length = frames / fps
    state = VisitState()
    decided: list[Frame] = []
    decisions: list[Decision] = []
    for index in range(frames):
        seconds = index / fps
        share = seconds / length
        reading = phases[-1][1]
        for part, phase_reading in phases:
            if share < part:
                reading = phase_reading
                break
            share -= part
        values = _noisy_reading(reading, rng)
        offset = datetime.timedelta(microseconds=round(index * 1_000_000 / fps))
        started = time.perf_counter()
        outcome, state = step.decide(
            Percept(ts=(base + offset).timestamp(), **values), state, knowledge, weights
        )
        timings = {"decision": round((time.perf_counter() - started) * 1000, 3)}
        record = outcome.record()
        decided.append(Frame(offset, values, record, timings))
        decisions.append(Decision(ts=base + offset, **record))
    return Template(name, decided, state.to_json(), base, decisions)


@dataclass
class Shape:
    """What a template visit leaves besides its frames: its episodes (each with the index of
    its first frame) and its minutes' sums, at offsets from the visit's start."""

    episodes: list[tuple[Episode, int]]
    minutes: list[tuple[datetime.timedelta, history.MinuteSums]]


def shape_of(template: Template) -> Shape:
    index_of = {id(decision): i for i, decision in enumerate(template.decisions)}
    episodes: list[Episode] = []
    current = None
    for decision in template.decisions:
        extended = history.next_episode(current, decision)
        if extended is not current:
            episodes.append(extended)
        current = extended
    sums: dict[datetime.timedelta, history.MinuteSums] = defaultdict(history.MinuteSums)
    base_minute = template.base.replace(second=0, microsecond=0)
    for frame, decision in zip(template.frames, template.decisions, strict=True):
        record = frame.record
        minute = decision.ts.replace(second=0, microsecond=0) - base_minute
        sums[minute].add(
            record["perception"],
            record["inputs"],
            record["appraisal"],
            record["actions"],
            record["expression"],
            record["call_raised"],
            record["changes"],
            frame.reading["emotions"],
        )
    return Shape(
        [(episode, index_of[id(episode.first_decision)]) for episode in episodes],
        sorted(sums.items(), key=lambda item: item[0]),
    )


# ------------------------------------------------------------------------------------ plan


@dataclass(frozen=True)
class PlannedVisit:
    robot: Robot
    patient: Patient
    start: datetime.datetime
    template: str
    frames: int


def plan(options: SeedOptions, robots, patients, end: datetime.datetime) -> list[PlannedVisit]:
    """Every robot's visits, day by day, oldest first: each day's streaming ends at ``end``'s
    time of day, in visits of ``visit_minutes`` (the last one shorter when they do not fit)."""
    per_day = round(options.hours_per_day * 3600 * options.fps)
    per_visit = max(1, round(options.visit_minutes * 60 * options.fps))
    names = list(TEMPLATES)
    planned = []
    for day in range(options.days - 1, -1, -1):
        day_start = end - datetime.timedelta(days=day, hours=options.hours_per_day)
        for robot, patient in zip(robots, patients, strict=False):
            done = number = 0
            while done < per_day:
                frames = min(per_visit, per_day - done)
                start = day_start + datetime.timedelta(seconds=done / options.fps)
                template = names[(day * 7 + number + robot.pk) % len(names)]
                planned.append(PlannedVisit(robot, patient, start, template, frames))
                done += frames
                number += 1
    return planned


# ---------------------------------------------------------------------------------- writing


class Dumped(str):
    """A JSON field's value already written as its text (a template's frame, written again in
    every visit of the template, is encoded once)."""


def dumped(value) -> Dumped:
    # As the observations' and decisions' fields write it.
    return Dumped(json.dumps(value, cls=CompactJSON))


class Table:
    """Rows written straight into one model's table, each column as Django writes it (its
    ``get_db_prep_save``; JSON as their ``CompactJSON`` text), with ids taken from the table's own
    sequence: PostgreSQL's COPY, SQLite's executemany. Observations and decisions are most of
    a month's rows; through ``bulk_create`` they would take most of the seeding's time."""

    def __init__(self, model):
        self.model = model
        self.fields = list(model._meta.concrete_fields)
        self.defaults = {f.attname: f.get_default() for f in self.fields}
        self.table = connection.ops.quote_name(model._meta.db_table)
        self.columns = ", ".join(connection.ops.quote_name(f.column) for f in self.fields)

    def row(self, values: dict) -> tuple:
        merged = self.defaults | values
        row = []
        for f in self.fields:
            value = merged[f.attname]
            if isinstance(f, models.JSONField):
                value = value if isinstance(value, Dumped) or value is None else dumped(value)
                row.append(str(value) if value is not None else None)
            else:
                row.append(f.get_db_prep_save(value, connection))
        return tuple(row)

    def ids(self, count: int) -> list[int]:
        """``count`` new ids: drawn from PostgreSQL's sequence; on SQLite, after the largest
        (one writer: the seeding holds the database's write lock)."""
        if not count:
            return []
        with connection.cursor() as cursor:
            if connection.vendor == "postgresql":
                cursor.execute(
                    "SELECT nextval(pg_get_serial_sequence(%s, 'id')) FROM generate_series(1, %s)",
                    [self.model._meta.db_table, count],
                )
                return [pk for (pk,) in cursor.fetchall()]
            cursor.execute(f"SELECT COALESCE(MAX(id), 0) FROM {self.table}")
            largest = cursor.fetchone()[0]
        return list(range(largest + 1, largest + 1 + count))

    def insert(self, rows: list[tuple]) -> None:
        if not rows:
            return
        with connection.cursor() as cursor:
            if connection.vendor == "postgresql":
                sql = f"COPY {self.table} ({self.columns}) FROM STDIN"
                with cursor.cursor.copy(sql) as copy:
                    for row in rows:
                        copy.write_row(row)
                return
            marks = ", ".join(["%s"] * len(self.fields))
            for at in range(0, len(rows), BATCH):
                cursor.executemany(
                    f"INSERT INTO {self.table} ({self.columns}) VALUES ({marks})",
                    rows[at : at + BATCH],
                )


class Seeder:
    def __init__(self, options: SeedOptions, now: datetime.datetime | None = None):
        self.options = options
        self.now = now or timezone.now()
        self.report = SeedReport()
        self.raw_from = self.now - datetime.timedelta(hours=settings.RAW_RETENTION_HOURS)
        # Streaming goes on until now; as live, its last minutes are not rolled up yet.
        self.end = self.now.replace(second=0, microsecond=0)
        self.rolled_until = (self.now - history.SETTLED_AFTER).replace(second=0, microsecond=0)
        self.templates: dict[tuple[str, int], Template] = {}
        self.shapes: dict[tuple[str, int], Shape] = {}
        self.calls: list[tuple[PlannedVisit, Decision, tuple[str, int], int]] = []
        self.rng = random.Random(options.seed)

    def template(self, visit: PlannedVisit) -> tuple[Template, Shape]:
        key = (visit.template, visit.frames)
        if key not in self.templates:
            started = time.perf_counter()
            knowledge = Knowledge(active_rule_base(), facts_for(visit.patient.ward_id))
            weights = WeightProfile.for_patient(visit.patient).weights
            self.templates[key] = decide_template(
                visit.template, visit.frames, self.options.fps, self.end, knowledge, weights
            )
            self.shapes[key] = shape_of(self.templates[key])
            self.report.decide_seconds += time.perf_counter() - started
        return self.templates[key], self.shapes[key]

    def run(self) -> SeedReport:
        started = time.perf_counter()
        ensure_baseline()
        wards, robots, patients = self.site()
        self.nurse = self.ward_nurse(wards)
        self.rule_base_id = active_rule_base().version_id
        self.profiles = {p.pk: WeightProfile.for_patient(p) for p in patients}
        planned = plan(self.options, robots, patients, self.end)
        self.observations, self.decisions = Table(Observation), Table(Decision)
        for visit in planned:
            with transaction.atomic():
                self.write_visit(visit)
        with transaction.atomic():
            self.write_alerts()
            self.write_surveys(planned)
            self.set_marks()
            Robot.objects.filter(pk__in=[r.pk for r in robots]).update(last_seen=self.end)
        if connection.vendor == "postgresql":
            # What autovacuum does after a large load, before the pages are measured.
            with connection.cursor() as cursor:
                cursor.execute("ANALYZE")
        self.report.seconds = time.perf_counter() - started
        self.report.raw_from = self.raw_from
        if planned:
            self.report.first = planned[0].start
            self.report.last = self.end
        return self.report

    # The site: wards, patients, robots, a nurse ---------------------------------------------

    @transaction.atomic
    def site(self):
        options = self.options
        count = max(1, math.ceil(options.robots / options.patients_per_ward))
        names = [f"{WARD_PREFIX} {n}" for n in range(1, count + 1)]
        taken = list(Ward.objects.filter(name__in=names).values_list("name", flat=True))
        if taken:
            raise SeedError(
                f"{', '.join(taken)} already holds a seeded history: seed into an empty "
                "database (or reuse it: bench_history --skip-seed)."
            )
        wards, robots, patients = [], [], []
        for number, name in enumerate(names, start=1):
            ward = Ward.objects.create(name=name, description="A seeded month of history")
            wards.append(ward)
            for bed in range(1, options.patients_per_ward + 1):
                index = len(patients)
                robot = None
                if index < options.robots:
                    robot = Robot.objects.create(
                        name=f"H{number}-{bed}", serial=f"HIST-{number:02d}-{bed:02d}", ward=ward
                    )
                    robots.append(robot)
                patients.append(
                    Patient.objects.create(
                        hospital_id=f"HIST-{number:02d}-{bed:02d}",
                        full_name=f"History patient {number}.{bed}",
                        date_of_birth=datetime.date(1940 + bed, 1 + bed % 12, 1 + bed),
                        ward=ward,
                        room=f"{number}{bed:02d}",
                        assigned_robot=robot,
                    )
                )
        self.report.wards = [w.pk for w in wards]
        self.report.patients = [p.pk for p in patients]
        self.report.rows.update(ward=len(wards), patient=len(patients), robot=len(robots))
        return wards, robots, patients

    def ward_nurse(self, wards):
        nurse, made = get_user_model().objects.get_or_create(username=NURSE_NAME)
        if made:
            nurse.set_unusable_password()
            nurse.save()
            assign_role(nurse, NURSE)
        WardMembership.objects.bulk_create(
            [WardMembership(user=nurse, ward=ward) for ward in wards], ignore_conflicts=True
        )
        return nurse

    # A visit ---------------------------------------------------------------------------------

    def write_visit(self, planned: PlannedVisit) -> None:
        template, shape = self.template(planned)
        shift = planned.start - template.base
        frames = template.frames
        end = planned.start + frames[-1].offset
        visit = Visit.objects.create(
            robot=planned.robot,
            patient=planned.patient,
            started_at=planned.start,
            ended_at=end,
        )
        # Frames before the retention window are kept only where the purge keeps them.
        written = [
            index
            for index, frame in enumerate(frames)
            if frame.kept or planned.start + frame.offset >= self.raw_from
        ]
        profile = self.profiles[planned.patient.pk]
        observation_ids = self.observations.ids(len(written))
        decision_ids = self.decisions.ids(len(written))
        observations, decisions = [], []
        for index, observation_id, decision_id in zip(
            written, observation_ids, decision_ids, strict=True
        ):
            frame = frames[index]
            ts = planned.start + frame.offset
            received = ts + datetime.timedelta(milliseconds=30)
            observations.append(
                self.observations.row(
                    {
                        "id": observation_id,
                        "robot_id": planned.robot.pk,
                        "visit_id": visit.pk,
                        "seq": index + 1,
                        "message_id": f"{visit.pk}-{index + 1}",
                        "ts": ts,
                        "robot_ts": ts,
                        "received_at": received,
                        "status": Observation.Status.DECIDED,
                        **frame.observation_values,
                    }
                )
            )
            decisions.append(
                self.decisions.row(
                    {
                        "id": decision_id,
                        "observation_id": observation_id,
                        "visit_id": visit.pk,
                        "patient_id": planned.patient.pk,
                        "robot_id": planned.robot.pk,
                        "ts": ts,
                        "decided_at": received + datetime.timedelta(milliseconds=12),
                        "rule_base_id": self.rule_base_id,
                        "weight_profile_id": profile.pk,
                        "weight_revision": profile.revision,
                        **frame.decision_values,
                    }
                )
            )
            if frame.record["call_raised"]:
                call = Decision(
                    pk=decision_id,
                    visit_id=visit.pk,
                    patient_id=planned.patient.pk,
                    ts=ts,
                    rule_base_id=self.rule_base_id,
                    **frame.record,
                )
                self.calls.append((planned, call, (planned.template, len(frames)), index))
        self.observations.insert(observations)
        self.decisions.insert(decisions)
        decision_at = dict(zip(written, decision_ids, strict=True))
        episodes = []
        for episode, first in shape.episodes:
            copy = Episode(
                **{
                    f.attname: getattr(episode, f.attname)
                    for f in Episode._meta.concrete_fields
                    if f.attname not in ("id", "first_decision_id")
                }
            )
            copy.reasons = dict(episode.reasons)
            copy.visit_id, copy.patient_id = visit.pk, planned.patient.pk
            copy.started_at += shift
            copy.ended_at += shift
            copy.first_decision_id = decision_at.get(first)
            episodes.append(copy)
        Episode.objects.bulk_create(episodes, batch_size=BATCH)
        minute = planned.start.replace(second=0, microsecond=0)
        rollups = [
            sums.row(planned.patient.pk, minute + offset)
            for offset, sums in shape.minutes
            if minute + offset < self.rolled_until
        ]
        MinuteRollup.objects.bulk_create(rollups, batch_size=BATCH)
        VisitMemory.objects.filter(visit=visit).update(
            last_ts=end, served_at=end, episode=episodes[-1] if episodes else None
        )
        rows = self.report.rows
        rows.update(
            visit=1,
            observation=len(observations),
            decision=len(decisions),
            episode=len(episodes),
            minute_rollup=len(rollups),
        )
        self.report.frames += len(frames)

    # Alerts, surveys, marks ------------------------------------------------------------------

    def write_alerts(self) -> None:
        """Each call an alert, as the dashboard raises it: a call while the patient's alert is
        still open folds into it. Each is acknowledged and resolved by the ward's nurse."""
        reasons: dict[tuple[tuple[str, int], int], str] = {}
        # A template's calls read alike in every visit of it: the newest visit's (whose
        # frames before the call are still kept, if any visit's are) words them.
        for planned, decision, key, index in reversed(self.calls):
            if (key, index) not in reasons:
                decision.patient = planned.patient
                reasons[(key, index)] = reason_for(decision)
        open_alerts: dict[int, Alert] = {}
        alerts: list[Alert] = []
        folded: list[tuple[Alert, datetime.datetime]] = []
        for planned, decision, key, index in self.calls:
            patient, at = planned.patient, decision.ts
            high = decision.proposals["fkbs"]["call"] >= HIGH_PRIORITY_RULES_AT
            priority = Alert.Priority.HIGH if high else Alert.Priority.MEDIUM
            alert = open_alerts.get(patient.pk)
            if alert is not None and at <= alert.resolved_at:
                alert.calls += 1
                alert.decision_id, alert.last_call_at = decision.pk, at
                alert.reason = reasons[(key, index)]
                alert.resolved_at = max(alert.resolved_at, at + ACKNOWLEDGED_AFTER)
                if high:
                    alert.priority = priority
                folded.append((alert, at))
                continue
            alert = Alert(
                patient_id=patient.pk,
                ward_id=patient.ward_id,
                room=patient.room,
                decision_id=decision.pk,
                priority=priority,
                reason=reasons[(key, index)],
                state=Alert.State.RESOLVED,
                raised_at=at,
                last_call_at=at,
                acknowledged_at=at + ACKNOWLEDGED_AFTER,
                acknowledged_by=self.nurse,
                resolved_at=at + RESOLVED_AFTER,
                resolved_by=self.nurse,
                outcome=Alert.Outcome.FALSE_ALARM if len(alerts) % 4 == 3 else Alert.Outcome.NEEDED,
                escalate_at=at + datetime.timedelta(seconds=settings.ALERT_ESCALATE_AFTER_S),
                realert_at=at
                + ACKNOWLEDGED_AFTER
                + datetime.timedelta(seconds=settings.ALERT_REALERT_AFTER_S),
            )
            open_alerts[patient.pk] = alert
            alerts.append(alert)
        Alert.objects.bulk_create(alerts, batch_size=BATCH)
        events = []
        for alert in alerts:
            events += [
                AlertEvent(alert=alert, kind=AlertEvent.Kind.RAISED, at=alert.raised_at),
                AlertEvent(
                    alert=alert,
                    kind=AlertEvent.Kind.ACKNOWLEDGED,
                    at=alert.acknowledged_at,
                    by=self.nurse,
                ),
                AlertEvent(
                    alert=alert,
                    kind=AlertEvent.Kind.RESOLVED,
                    at=alert.resolved_at,
                    by=self.nurse,
                    note=alert.get_outcome_display(),
                ),
            ]
        events += [
            AlertEvent(alert=alert, kind=AlertEvent.Kind.CALLED, at=at) for alert, at in folded
        ]
        AlertEvent.objects.bulk_create(events, batch_size=BATCH)
        self.report.rows.update(alert=len(alerts), alert_event=len(events))

    def write_surveys(self, planned: list[PlannedVisit]) -> None:
        """A survey per patient and day, after the day's last visit."""
        last: dict[tuple[int, datetime.date], datetime.datetime] = {}
        for visit in planned:
            key = (visit.patient.pk, visit.start.date())
            last[key] = max(last.get(key, visit.start), visit.start)
        surveys = [
            Survey(
                patient_id=patient_id,
                user_friendly=self.rng.choice((2, 3, 3)),
                real_time=self.rng.choice((2, 3)),
                proper_results=self.rng.choice((1, 2, 3, 3)),
                comment=self.rng.choice(("", "", "The robot was kind.", "A little slow today.")),
                recorded_by=self.nurse,
                recorded_at=at + datetime.timedelta(minutes=self.options.visit_minutes),
            )
            for (patient_id, _), at in sorted(last.items())
        ]
        Survey.objects.bulk_create(surveys, batch_size=BATCH)
        self.report.rows.update(survey=len(surveys))

    def set_marks(self) -> None:
        """The history's periodic work goes on from here: every settled minute is rolled up,
        and nothing before the retention window is left to purge."""
        for name, at in (("rolled_up", self.rolled_until), ("purged", self.raw_from)):
            mark = HistoryMark.objects.filter(name=name).first()
            if mark is None or mark.at < at:
                HistoryMark.objects.update_or_create(name=name, defaults={"at": at})


def seed(options: SeedOptions, now: datetime.datetime | None = None) -> SeedReport:
    return Seeder(options, now).run()


def summary(report: SeedReport) -> Iterator[str]:
    """The seeding in a few lines, for the commands."""
    yield (
        f"Seeded {report.frames:,} frames from {report.first:%Y-%m-%d %H:%M} to "
        f"{report.last:%Y-%m-%d %H:%M} (per-frame records from {report.raw_from:%Y-%m-%d %H:%M})"
    )
    for name, count in sorted(report.rows.items()):
        yield f"  {name:<14} {count:>12,}"
    yield (
        f"{sum(report.rows.values()):,} rows in {report.seconds:.1f} s "
        f"({report.rows_per_s:,.0f} rows/s; deciding the template visits took "
        f"{report.decide_seconds:.1f} s)"
    )
