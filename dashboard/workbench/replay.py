"""Replay (backtest): recorded observations re-run through another rule base.

``replay`` runs each visit's decided observations, from the visit's first, through the one
decision step live decisions use (``robot.cognition.step.decide``), with the weights each
decision used and the ward's facts, on the observations' own timestamps, writing nothing. So
with the rule base that decided them it gives exactly the recorded decisions. ``compare`` sets
the two side by side.
"""

from collections.abc import Callable, Iterable

from django.db import transaction
from django.db.models import Q
from django.utils import timezone

from dashboard.models import ReplayRun
from robot.cognition import step
from robot.cognition.cognitive_appraisal import Weights
from robot.cognition.step import Knowledge, Percept, VisitState
from robot.knowledge import rule_bases
from robot.knowledge.facts import facts_for
from robot.models import Observation, Visit

# A call that starts within this many seconds of a recorded one is the same call, moved.
MOVED_WITHIN_S = 120.0
MAX_ROWS = 300
PROGRESS_EVERY = 100


def replay(
    observations: Iterable[Observation],
    rule_base: rule_bases.CompiledRuleBase,
    facts: Callable[[int], dict],
    progress: Callable[[int], None] | None = None,
):
    """Yield one replayed decision (a dict) per decided observation, visit by visit in order.

    ``observations`` come ordered by visit, then ts and seq, each with its ``decision`` and
    ``visit.patient``; ``facts(ward_id)`` gives the knowledge facts of a ward.
    """
    visit_id, state = None, VisitState()
    knowledge_of: dict[int, Knowledge] = {}
    for count, observation in enumerate(observations, start=1):
        if observation.visit_id != visit_id:
            visit_id, state = observation.visit_id, VisitState()
        ward_id = observation.visit.patient.ward_id
        if ward_id not in knowledge_of:
            knowledge_of[ward_id] = Knowledge(rule_base, facts(ward_id))
        weights = Weights(**observation.decision.weights)
        outcome, state = step.decide(Percept.of(observation), state, knowledge_of[ward_id], weights)
        record = outcome.record()
        yield {
            "observation": observation.pk,
            "visit": visit_id,
            "ts": observation.ts,
            "appraisal": record["appraisal"],
            "actions": record["actions"],
            "expression": record["expression"],
            "call_raised": record["call_raised"],
        }
        if progress and count % PROGRESS_EVERY == 0:
            progress(count)


def observations_for(patient=None, ward=None, start=None, end=None):
    """The decided observations to replay: every visit with one in [start, end], from the
    visit's beginning (its appraisal state builds up from there) to ``end``."""
    scope = Q(patient=patient) if patient is not None else Q(patient__ward=ward)
    visits = Visit.objects.filter(
        scope, observations__ts__gte=start, observations__ts__lte=end
    ).distinct()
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
    d = observation.decision
    return {
        "observation": observation.pk,
        "visit": observation.visit_id,
        "ts": observation.ts,
        "appraisal": d.appraisal,
        "actions": d.actions,
        "expression": d.expression,
        "call_raised": d.call_raised,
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


def run(run_id: int) -> str | None:
    """Carry out one stored replay, keeping its progress; its final status, None if gone."""
    job = ReplayRun.objects.filter(pk=run_id).first()
    if job is None:
        return None
    if job.status in (ReplayRun.Status.DONE, ReplayRun.Status.FAILED):
        return job.status
    try:
        rule_base = rule_bases.compile_rule_base(job.fcl)
        observations = observations_for(job.patient, job.ward, job.start, job.end)
        total = observations.count()
        ReplayRun.objects.filter(pk=run_id).update(
            status=ReplayRun.Status.RUNNING, total=total, done=0
        )

        def progress(done: int) -> None:
            ReplayRun.objects.filter(pk=run_id).update(done=done)

        recorded = {}

        def source():
            for observation in observations.iterator(chunk_size=500):
                recorded[observation.pk] = _recorded(observation)
                yield observation

        replayed = replay(source(), rule_base, facts_for, progress)
        pairs = ((recorded.pop(row["observation"]), row) for row in replayed)
        result = compare(pairs, job.start, job.end)
    except Exception as error:
        ReplayRun.objects.filter(pk=run_id).update(
            status=ReplayRun.Status.FAILED, error=f"{type(error).__name__}: {error}"[:2000]
        )
        raise
    ReplayRun.objects.filter(pk=run_id).update(
        status=ReplayRun.Status.DONE, done=total, result=result
    )
    return ReplayRun.Status.DONE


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
