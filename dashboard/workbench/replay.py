"""Replay (backtest): recorded observations re-run through another rule base.

``replay`` runs each visit's decided observations, from the visit's first, through the one
decision step live decisions use (``robot.cognition.step.decide``), with the weights each
decision used and the ward's facts, on the observations' own timestamps, writing nothing. So
with the rule base that decided them it gives exactly the recorded decisions. ``compare`` sets
the two side by side.

A day of one robot is about 400,000 rows, so ``run`` reads them in chunks of what the step needs
(never one cursor held open across the run), writes its progress in short transactions (on
SQLite the robots' frames are being stored meanwhile), keeps a heartbeat, so that a run whose
worker died is marked failed (``fail_abandoned``), and holds its window against the history's
purge until it is done. Only per-frame records within the retention window can be replayed;
the result says which part of the period asked for lies beyond it.
"""

import datetime
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from django.conf import settings
from django.db import OperationalError, transaction
from django.db.models import Q
from django.utils import timezone

from dashboard.models import ReplayRun
from robot.cognition import step
from robot.cognition.cognitive_appraisal import Weights
from robot.cognition.step import Knowledge, Percept, VisitState
from robot.knowledge import rule_bases
from robot.knowledge.facts import facts_for
from robot.models import HistoryHold, Observation, Visit

# A call that starts within this many seconds of a recorded one is the same call, moved.
MOVED_WITHIN_S = 120.0
MAX_ROWS = 300
PROGRESS_EVERY = 100
# Progress is written at most this often (a day is some 400,000 rows).
PROGRESS_WRITE_S = 1.0
CHUNK = 2000
# A run that has not moved for this long has lost its worker.
ABANDONED_AFTER = datetime.timedelta(minutes=3)


@dataclass(frozen=True)
class Recorded:
    """One decided observation as replay reads it: what the step needs, and what was decided."""

    observation: int
    visit: int
    ward: int
    ts: datetime.datetime
    emotions: Any
    sound_db: float | None
    head_pitch: float | None
    user_action: str
    environment: Any
    weights: dict
    appraisal: dict
    actions: list
    expression: str
    call_raised: bool

    @classmethod
    def of(cls, observation) -> "Recorded":
        decision = observation.decision
        return cls(
            observation.pk,
            observation.visit_id,
            observation.visit.patient.ward_id,
            observation.ts,
            observation.emotions,
            observation.sound_db,
            observation.head_pitch,
            observation.user_action,
            observation.environment,
            decision.weights,
            decision.appraisal,
            decision.actions,
            decision.expression,
            decision.call_raised,
        )

    def percept(self) -> Percept:
        # It carries what a stored observation does, by the same names.
        return Percept.of(self)


FIELDS = (
    "pk",
    "visit_id",
    "visit__patient__ward_id",
    "ts",
    "emotions",
    "sound_db",
    "head_pitch",
    "user_action",
    "environment",
    "decision__weights",
    "decision__appraisal",
    "decision__actions",
    "decision__expression",
    "decision__call_raised",
)


def recorded_rows(observations, chunk: int = CHUNK) -> Iterator[Recorded]:
    """The observations (ordered by visit, ts, pk) as ``Recorded``, read a chunk at a time: each
    chunk a query of its own, picking up after the last one's key."""
    after = None
    while True:
        rows = observations.order_by("visit_id", "ts", "pk")
        if after is not None:
            visit, ts, pk = after
            rows = rows.filter(
                Q(visit_id__gt=visit)
                | Q(visit_id=visit, ts__gt=ts)
                | Q(visit_id=visit, ts=ts, pk__gt=pk)
            )
        batch = list(rows.values_list(*FIELDS)[:chunk])
        for row in batch:
            yield Recorded(*row)
        if len(batch) < chunk:
            return
        after = (batch[-1][1], batch[-1][3], batch[-1][0])


def replay(
    observations: Iterable,
    rule_base: rule_bases.CompiledRuleBase,
    facts: Callable[[int], dict],
    progress: Callable[[int], None] | None = None,
):
    """Yield one replayed decision (a dict) per decided observation, visit by visit in order.

    ``observations`` are ``Recorded`` rows or decided ``Observation``s (with their decision
    and ``visit.patient``), ordered by visit, then ts; ``facts(ward_id)`` gives a ward's facts.
    """
    visit_id, state = None, VisitState()
    knowledge_of: dict[int, Knowledge] = {}
    for count, item in enumerate(observations, start=1):
        recorded = item if isinstance(item, Recorded) else Recorded.of(item)
        if recorded.visit != visit_id:
            visit_id, state = recorded.visit, VisitState()
        if recorded.ward not in knowledge_of:
            knowledge_of[recorded.ward] = Knowledge(rule_base, facts(recorded.ward))
        outcome, state = step.decide(
            recorded.percept(), state, knowledge_of[recorded.ward], Weights(**recorded.weights)
        )
        yield {
            "observation": recorded.observation,
            "visit": visit_id,
            "ts": recorded.ts,
            **outcome.behaviour(),
        }
        if progress and count % PROGRESS_EVERY == 0:
            progress(count)


def observations_for(patient=None, ward=None, start=None, end=None):
    """The decided observations to replay: every visit with one in [start, end], from the
    visit's beginning (its appraisal state builds up from there) to ``end``."""
    scope = Q(patient=patient) if patient is not None else Q(patient__ward=ward)
    # Found once: as a subquery, every chunk of the run would look through the window again.
    visits = list(
        Visit.objects.filter(scope, observations__ts__gte=start, observations__ts__lte=end)
        .distinct()
        .values_list("pk", flat=True)
    )
    return (
        Observation.objects.filter(visit__in=visits, status=Observation.Status.DECIDED, ts__lte=end)
        .select_related("decision", "visit__patient")
        .order_by("visit_id", "ts", "seq")
    )


def _match_calls(recorded: list[dict], replayed: list[dict]) -> dict:
    """Calls kept (same time), moved (within MOVED_WITHIN_S), removed and added."""
    kept, moved, removed = [], [], []
    free = list(replayed)
    for call in recorded:
        same_visit = [c for c in free if c["visit"] == call["visit"]]
        nearest = min(
            same_visit, key=lambda c: abs((c["ts"] - call["ts"]).total_seconds()), default=None
        )
        shift = None if nearest is None else (nearest["ts"] - call["ts"]).total_seconds()
        if nearest is not None and abs(shift) <= MOVED_WITHIN_S:
            free.remove(nearest)
            (kept if shift == 0 else moved).append(
                {"from": call["ts"].isoformat(), "to": nearest["ts"].isoformat(), "shift_s": shift}
            )
        else:
            removed.append({"at": call["ts"].isoformat()})
    added = [{"at": c["ts"].isoformat()} for c in free]
    return {"kept": kept, "moved": moved, "removed": removed, "added": added}


def _recorded(observation) -> dict:
    recorded = observation if isinstance(observation, Recorded) else Recorded.of(observation)
    return {
        "observation": recorded.observation,
        "visit": recorded.visit,
        "ts": recorded.ts,
        "appraisal": recorded.appraisal,
        "actions": recorded.actions,
        "expression": recorded.expression,
        "call_raised": recorded.call_raised,
    }


DECIDED = ("actions", "expression", "call_raised")


def _side(row: dict) -> dict:
    return {key: row[key] for key in DECIDED} | {"call": row["appraisal"]["call"]}


def compare(pairs: Iterable[tuple[dict, dict]], start, end) -> dict:
    """Recorded and replayed decisions side by side, for the observations in [start, end].

    ``pairs`` is consumed one at a time, so a long window costs no more memory than the
    changed rows shown (at most MAX_ROWS) and the calls.
    """
    seen = changed = 0
    calls = ([], [])
    in_force = {action: [0, 0] for action in ("call_nurses", "record_data")}
    smiling = [0, 0]
    rows = []
    for recorded, replayed in pairs:
        if not start <= recorded["ts"] <= end:
            continue
        seen += 1
        for side, row in enumerate((recorded, replayed)):
            if row["call_raised"]:
                calls[side].append(row)
            for action in in_force:
                in_force[action][side] += action in row["actions"]
            smiling[side] += row["expression"] == "smile"
        if any(recorded[key] != replayed[key] for key in DECIDED):
            changed += 1
            if len(rows) < MAX_ROWS:
                rows.append(
                    {
                        "ts": recorded["ts"].isoformat(),
                        "recorded": _side(recorded),
                        "replayed": _side(replayed),
                    }
                )
    return {
        "observations": seen,
        "changed": changed,
        "calls": {
            "recorded": len(calls[0]),
            "replayed": len(calls[1]),
            **_match_calls(*calls),
        },
        "in_force": {
            action: {"recorded": counts[0], "replayed": counts[1]}
            for action, counts in in_force.items()
        },
        "smiling": {"recorded": smiling[0], "replayed": smiling[1]},
        "rows": rows,
    }


def _write(run_id: int, **fields) -> None:
    """A short write of the run's state, tried again while SQLite's writer is busy."""
    for attempt in range(5):
        try:
            ReplayRun.objects.filter(pk=run_id).update(heartbeat_at=timezone.now(), **fields)
            return
        except OperationalError:
            if attempt == 4:
                raise
            time.sleep(0.5 * (attempt + 1))


def beyond_retention(start: datetime.datetime, now: datetime.datetime | None = None) -> dict | None:
    """The part of a period before the retention window, whose frames cannot be replayed."""
    kept_from = (now or timezone.now()) - datetime.timedelta(hours=settings.RAW_RETENTION_HOURS)
    if start >= kept_from:
        return None
    return {"from": start.isoformat(), "to": kept_from.isoformat()}


def run(run_id: int) -> str | None:
    """Carry out one stored replay, keeping its progress; its final status, None if gone."""
    job = ReplayRun.objects.filter(pk=run_id).first()
    if job is None:
        return None
    if job.status in (ReplayRun.Status.DONE, ReplayRun.Status.FAILED):
        return job.status
    hold = HistoryHold.objects.create(
        start=job.start,
        end=job.end,
        expires_at=timezone.now() + datetime.timedelta(hours=6),
        reason=f"replay {run_id}",
    )
    try:
        rule_base = rule_bases.compile_rule_base(job.fcl)
        observations = observations_for(job.patient, job.ward, job.start, job.end)
        total = observations.count()
        _write(run_id, status=ReplayRun.Status.RUNNING, total=total, done=0)
        recorded = {}

        def source():
            for row in recorded_rows(observations):
                recorded[row.observation] = _recorded(row)
                yield row

        written = [0.0]

        def progress(done: int) -> None:
            if time.monotonic() - written[0] >= PROGRESS_WRITE_S:
                written[0] = time.monotonic()
                _write(run_id, done=done)

        replayed = replay(source(), rule_base, facts_for, progress)
        pairs = ((recorded.pop(row["observation"]), row) for row in replayed)
        result = compare(pairs, job.start, job.end)
        result["beyond_retention"] = beyond_retention(job.start)
    except Exception as error:
        _write(
            run_id, status=ReplayRun.Status.FAILED, error=f"{type(error).__name__}: {error}"[:2000]
        )
        raise
    finally:
        hold.delete()
    _write(run_id, status=ReplayRun.Status.DONE, done=total, result=result)
    return ReplayRun.Status.DONE


def fail_abandoned(now: datetime.datetime | None = None) -> int:
    """Mark failed every run whose worker stopped (no progress for ``ABANDONED_AFTER``)."""
    stale = (now or timezone.now()) - ABANDONED_AFTER
    quiet = Q(heartbeat_at__lt=stale) | Q(heartbeat_at__isnull=True, created_at__lt=stale)
    return ReplayRun.objects.filter(
        quiet, status__in=(ReplayRun.Status.PENDING, ReplayRun.Status.RUNNING)
    ).update(
        status=ReplayRun.Status.FAILED,
        error="The worker running this replay stopped before it finished: start it again.",
    )


@transaction.atomic
def start(draft, by, start, end, patient=None, ward=None) -> ReplayRun:
    """Store a replay of the draft as it is now and hand it to a worker."""
    from dashboard.workbench import drafts
    from dashboard.workbench.tasks import replay_draft
    from robot.task_queue import enqueue

    if not start < end:
        raise ValueError("the window needs a start before its end")
    if (patient is None) == (ward is None):
        raise ValueError("choose a patient or a ward")
    job = ReplayRun.objects.create(
        draft=draft,
        fcl=drafts.checked_fcl(draft.spec),
        patient=patient,
        ward=ward,
        start=start,
        end=end,
        created_by=by,
        created_at=timezone.now(),
    )
    enqueue(replay_draft, job.pk)
    return job
