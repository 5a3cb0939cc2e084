"""From a stored observation to what the robot does: the one path every frame takes.

    claim (robot.claim: fair turns, overload shed) → perceive (robot.perception.reader, once
    per frame) → approach (robot.behaviour.approach, from the face perception found) → decide
    (robot.cognition.step, the pure decision step) → store (the Decision) → act
    (robot.behaviour.actions: commands, recording, events to the ward)

The task ``robot.perception.process_observation`` calls ``run``. A task's own observation is
its ticket: while it is waiting, the task serves rounds of turns, the visits served longest ago
first (which may not include its own), and after a few rounds runs again behind the others if
its own is still waiting. So the workers' time is shared fairly between robots, and every
waiting frame keeps a task.

Several visits' frames are read together in a round, their faces through the expression
network in one pass (``settings.PERCEPTION_BATCH`` visits at most): one reader serving a busy
ward keeps up with more robots. A quiet ward has nothing waiting: each frame is read at once,
alone, and nothing waits for a round to fill.

Each decision is one transaction, with its visit's memory locked: running a task again gives
the same single decision (a unique constraint, not hope, guarantees it). A frame that cannot be
decided is refused alone, with the reason, and the round's other decisions stand.
"""

import logging
import time
from contextlib import contextmanager
from functools import partial

from django.conf import settings
from django.db import DatabaseError, transaction
from django.utils import timezone

from robot import claim, events, history, revision
from robot.behaviour import actions, approach, recording
from robot.cognition import step
from robot.cognition.step import Knowledge, Percept, VisitState
from robot.knowledge.facts import facts_for
from robot.knowledge.rule_bases import active_rule_base
from robot.models import Decision, Observation, WeightProfile
from robot.models import VisitState as VisitMemory
from robot.perception.reader import Perceived, perceive_batch, remember

logger = logging.getLogger(__name__)

# Rounds a task serves for others before it gives its place up and runs again behind them.
MOST_ROUNDS = 20


def run(observation_id: int, batch_size: int | None = None) -> tuple[Decision | None, bool]:
    """Serve rounds of turns while the observation waits, at most ``MOST_ROUNDS``.

    Returns the observation's decision (None when it was shed or refused) and whether it is
    still waiting, so its task should run again behind the others.
    """
    batch_size = settings.PERCEPTION_BATCH if batch_size is None else batch_size
    for _ in range(MOST_ROUNDS):
        own = Observation.objects.filter(pk=observation_id).values("status", "visit_id").first()
        if own is None or own["status"] != Observation.Status.PENDING:
            # Decided in another's round, shed, refused: under overload most tasks end here,
            # so they end at the cost of one query.
            return decision_of(observation_id), False
        for decision in serve_round(batch_size, own_visit_id=own["visit_id"]):
            if decision.observation_id == observation_id:
                return decision, False
    status = Observation.objects.filter(pk=observation_id).values_list("status", flat=True).first()
    return decision_of(observation_id), status == Observation.Status.PENDING


def decision_of(observation_id: int) -> Decision | None:
    return Decision.objects.filter(observation_id=observation_id).first()


def serve_round(batch_size: int, own_visit_id: int | None = None) -> list[Decision]:
    """One round: take turns, read their frames together, decide each; the decisions made."""
    with revision.one_reading(), _round():
        turns = claim.take_turns(max(1, batch_size), own_visit_id)
        if not turns:
            return []
        items = [(turn.observation, turn.state.perception) for turn in turns]
        perceived = perceive_batch(items)
        decisions = []
        for turn, seen in zip(turns, perceived, strict=True):
            approach.step_for(turn.observation, seen.frame)
            decision = _decide_in_turn(turn, seen)
            if decision is not None:
                decisions.append(decision)
        return decisions


@contextmanager
def _round():
    """PostgreSQL: the round's turns stay locked until its decisions commit. SQLite: no
    transaction over the reading (it would stop every robot's frames being stored)."""
    if claim.locks_rows():
        with transaction.atomic():
            yield
    else:
        yield


def _decide_in_turn(turn: claim.Turn, seen: Perceived) -> Decision | None:
    """The turn's decision; a frame that cannot be decided is refused alone."""
    try:
        with transaction.atomic():
            return _decide(turn.observation, turn.state, seen)
    except MemoryMoved:
        # Another worker applied a frame of the visit meanwhile (SQLite takes no lock for a
        # turn): nothing was kept, and the frame waits for its next turn.
        logger.info("visit %s moved on; %s waits", turn.state.visit_id, turn.observation.pk)
        return None
    except DatabaseError:
        # The database, not the frame: the whole task is retried (nothing was committed).
        raise
    except Exception as error:
        logger.exception("observation %s could not be decided", turn.observation.pk)
        with transaction.atomic():
            refuse(turn.observation, f"could not be decided: {type(error).__name__}: {error}")
            claim.served(turn.state)
        return None


def refuse(observation: Observation, reason: str) -> None:
    """Refuse the observation alone, with the reason; the robot hears of it once committed."""
    Observation.objects.filter(pk=observation.pk).update(
        status=Observation.Status.REFUSED, refusal=reason[:200]
    )
    logger.warning("observation %s refused: %s", observation.pk, reason)
    notice = partial(events.notify_robot, observation.robot_id, "refused", reason, observation.pk)
    transaction.on_commit(notice, robust=True)


def decide(observation_id: int, perceived: Perceived | None = None) -> Decision | None:
    """Decide a stored observation, store the decision and act on it; None when there is
    nothing to decide (gone, shed, refused). ``perceived`` is what perception read in it.

    The visit's memory is locked for the length of the transaction, so a visit's observations
    are applied one at a time and in time order; one older than an observation already applied
    is refused, not reordered.
    """
    with revision.one_reading(), transaction.atomic():
        observation = (
            # Only the observation's row: locking the visit's and robot's too would stop the
            # link storing the robot's next frames (their foreign keys) until this commits.
            Observation.objects.select_for_update(of=("self",))
            .select_related("visit__patient", "robot")
            .filter(pk=observation_id)
            .first()
        )
        if observation is None:
            logger.info("observation %s no longer exists; nothing to decide", observation_id)
            return None
        if observation.status == Observation.Status.DECIDED:
            return observation.decision
        if observation.status != Observation.Status.PENDING:
            return None
        memory, _ = (
            VisitMemory.objects.select_related("episode")
            .select_for_update(of=("self",))
            .get_or_create(visit=observation.visit)
        )
        return _decide(observation, memory, perceived)


class MemoryMoved(Exception):
    """The visit's memory changed since the turn read it: the turn's frame was not decided."""


def _decide(
    observation: Observation, memory: VisitMemory, perceived: Perceived | None
) -> Decision | None:
    """Inside a transaction, with the pending observation and its visit's memory as read under
    the visit's turn: decide, store and act."""
    if memory.last_ts is not None and observation.ts < memory.last_ts:
        refuse(observation, f"older than an observation already applied ({memory.last_ts})")
        claim.served(memory)
        return None
    decision, announce = _store(observation, memory, perceived)
    actions.act(decision, announce)
    return decision


def _store(
    observation: Observation, memory: VisitMemory, perceived: Perceived | None
) -> tuple[Decision, bool]:
    """Store the decision, the readings and the visit's memory: a few writes, one per row;
    the decision and whether the ward's pages should hear of it."""
    timings = dict(perceived.timings_ms) if perceived else {}
    visit = observation.visit
    patient = visit.patient
    applied_before = memory.last_ts
    if perceived is not None:
        perceived.apply(observation)
        memory.perception = remember(memory.perception, observation, perceived)
    started = time.perf_counter()
    profile = weights_for(patient)
    knowledge = Knowledge(active_rule_base(), facts_for(patient.ward_id))
    outcome, after = step.decide(
        Percept.of(observation), VisitState.from_json(memory.state), knowledge, profile.weights
    )
    timings["decision"] = round((time.perf_counter() - started) * 1000, 3)
    record = outcome.record()
    record["perception"] = {**record["perception"], **(perceived.summary() if perceived else {})}
    decision = Decision.objects.create(
        observation=observation,
        visit=visit,
        patient=patient,
        robot=observation.robot,
        ts=observation.ts,
        **record,
        rule_base_id=knowledge.rule_base.version_id,
        weight_profile=profile,
        weight_revision=profile.revision,
        timings_ms=timings,
    )
    observation.status = Observation.Status.DECIDED
    Observation.objects.filter(pk=observation.pk).update(
        status=observation.status,
        **{field: getattr(observation, field) for field in PERCEIVED_FIELDS},
        **recording.release_files(observation, decision),
    )
    episode = history.extend_episode(memory, decision)
    memory.state = after.to_json()
    memory.last_ts = observation.ts
    memory.served_at = timezone.now()
    _save_memory(memory, applied_before)
    announce = actions.worth_drawing(decision, applied_before, episode.first_decision_id)
    return decision, announce


# What perception writes into the observation it read.
PERCEIVED_FIELDS = ("emotions", "environment", "head_pitch", "sound_db", "user_action")


def _save_memory(memory: VisitMemory, applied_before) -> None:
    """Write the visit's memory, unless another worker applied a frame of the visit since it
    was read (then ``MemoryMoved``, and the transaction keeps nothing)."""
    unchanged = {"last_ts__isnull": True} if applied_before is None else {"last_ts": applied_before}
    written = VisitMemory.objects.filter(pk=memory.pk, **unchanged).update(
        state=memory.state,
        perception=memory.perception,
        last_ts=memory.last_ts,
        served_at=memory.served_at,
        episode=memory.episode,
    )
    if not written:
        raise MemoryMoved(memory.visit_id)


def weights_for(patient) -> WeightProfile:
    """The patient's weights in force, kept until the knowledge base changes."""
    return revision.kept(
        ("weights", patient.pk, patient.ward_id), lambda: WeightProfile.for_patient(patient)
    )
