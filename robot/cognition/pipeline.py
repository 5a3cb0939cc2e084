"""One observation in, one recorded decision out: the cognition stage of the pipeline.

Everything a decision reads (the visit's appraisal state) is locked for the length of
one transaction, so observations of one visit are applied one at a time and in timestamp
order; an observation older than one already applied is refused, not reordered. Running
this twice for one observation gives the same single decision (a unique constraint, not
hope, guarantees it).
"""

import logging
import time

from django.db import transaction

from robot import events
from robot.behaviour.actions import commands_for_decision
from robot.behaviour.recording import keep_or_discard_frame
from robot.cognition import step
from robot.cognition.step import Knowledge, Percept, VisitState
from robot.knowledge.facts import facts_for
from robot.knowledge.rule_bases import active_rule_base
from robot.models import AppraisalState, Decision, Observation, WeightProfile

logger = logging.getLogger(__name__)


def refuse(observation: Observation, reason: str) -> None:
    observation.status = Observation.Status.REFUSED
    observation.refusal = reason[:200]
    observation.save(update_fields=["status", "refusal"])
    logger.warning("observation %s refused: %s", observation.pk, reason)


def decide(observation_id: int, perceived=None) -> Decision | None:
    """Turn a stored observation into its decision; None when there is nothing to decide.

    ``perceived`` is what the perception stage read from the observation's frame
    (a ``robot.perception.worker.Perceived``); it joins the observation's own readings.
    """
    with transaction.atomic():
        observation = (
            Observation.objects.select_for_update()
            .select_related("visit__patient", "robot")
            .filter(pk=observation_id)
            .first()
        )
        if observation is None:
            logger.info("observation %s no longer exists; nothing to decide", observation_id)
            return None
        if observation.status == Observation.Status.DECIDED:
            return observation.decision
        if observation.status == Observation.Status.REFUSED:
            return None
        state, _ = AppraisalState.objects.get_or_create(visit=observation.visit)
        state = AppraisalState.objects.select_for_update().get(pk=state.pk)
        if state.last_ts is not None and observation.ts < state.last_ts:
            refuse(observation, f"older than an observation already applied ({state.last_ts})")
            return None
        decision = _decide(observation, state, perceived)
        keep_or_discard_frame(observation, decision)
        commands_for_decision(decision)
        events.decision_made.send(sender=Decision, decision=decision)
        transaction.on_commit(lambda: events.announce_decision(decision))
        return decision


def _decide(observation: Observation, state: AppraisalState, perceived=None) -> Decision:
    timings = dict(perceived.timings_ms) if perceived else {}
    visit = observation.visit
    patient = visit.patient
    if perceived is not None:
        perceived.apply(observation)
        observation.save(update_fields=["emotions", "environment", "head_pitch", "user_action"])
    started = time.perf_counter()
    profile = WeightProfile.for_patient(patient)
    knowledge = Knowledge(active_rule_base(), facts_for(patient.ward_id))
    outcome, after = step.decide(
        Percept.of(observation), VisitState.from_json(state.state), knowledge, profile.weights
    )
    timings["decision"] = round((time.perf_counter() - started) * 1000, 3)
    state.state = after.to_json()
    state.last_ts = observation.ts
    state.save(update_fields=["state", "last_ts"])
    decision = Decision.objects.create(
        observation=observation,
        visit=visit,
        patient=patient,
        robot=observation.robot,
        ts=observation.ts,
        inputs=outcome.inputs,
        perception={**outcome.perception, **(perceived.summary() if perceived else {})},
        memberships=outcome.memberships,
        rule_strengths=outcome.rule_strengths,
        reasons=outcome.reasons,
        proposals=outcome.proposals,
        weights=outcome.weights,
        appraisal=outcome.appraisal,
        affect=outcome.affect,
        actions=outcome.actions,
        expression=outcome.expression,
        call_raised=outcome.call_raised,
        changes=outcome.changes,
        rule_base_id=knowledge.rule_base.version_id,
        weight_profile=profile,
        weight_revision=profile.revision,
        timings_ms=timings,
    )
    observation.status = Observation.Status.DECIDED
    observation.save(update_fields=["status"])
    return decision
