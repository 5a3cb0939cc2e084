"""One observation in, one recorded decision out: the cognition stage of the pipeline.

Everything a decision reads (the visit's appraisal state) is locked for the length of
one transaction, so observations of one visit are applied one at a time and in timestamp
order; an observation older than one already applied is refused, not reordered. Running
this twice for one observation gives the same single decision (a unique constraint, not
hope, guarantees it).
"""

import logging
import math
import time

from django.db import transaction

from robot import events
from robot.behaviour.actions import commands_for_decision
from robot.behaviour.recording import keep_or_discard_frame
from robot.behaviour.selection import dump_gates, load_gates, select
from robot.cognition.emotion_appraisal import EmotionAppraisal
from robot.knowledge.facts import merge_facts
from robot.knowledge.rule_bases import BEHAVIOUR_OUTPUTS, active_rule_base
from robot.models import AppraisalState, Decision, KnowledgeFact, Observation, WeightProfile
from robot.perception.fusion import FusedEmotion, PerceptionError, choose_estimates, fuse
from robot.vocabulary import USER_ACTIONS

logger = logging.getLogger(__name__)


def facts_for(ward_id: int) -> dict[str, float]:
    rows = KnowledgeFact.objects.filter(ward__isnull=True).values_list("key", "value")
    overrides = dict(rows)
    overrides.update(KnowledgeFact.objects.filter(ward_id=ward_id).values_list("key", "value"))
    return merge_facts(overrides)


def weight_profile_for(patient) -> WeightProfile:
    """The patient's own weights, else their ward's, else the global default."""
    profile = (
        WeightProfile.objects.filter(patient=patient).first()
        or WeightProfile.objects.filter(ward_id=patient.ward_id).first()
        or WeightProfile.objects.filter(ward__isnull=True, patient__isnull=True).first()
    )
    return profile or WeightProfile.objects.create()


def fuzzy_inputs(engine, observation: Observation, fused: FusedEmotion, facts: dict) -> dict:
    """The engine's inputs from the observation; an unmeasured one takes its resting value."""
    measured = {
        "emotion": fused.valence,
        "sound": observation.sound_db,
        "head": observation.head_pitch,
    }
    for name, value in observation.environment.items():
        if isinstance(value, int | float) and not isinstance(value, bool):
            measured.setdefault(name, value)
    # The user's action reaches rules as inputs named action_<action>: 1 when doing it, else 0.
    if observation.user_action:
        for action in USER_ACTIONS:
            measured[f"action_{action}"] = float(action == observation.user_action)
    values, missing = {}, []
    for variable in engine.inputs:
        value = measured.get(variable.name)
        if value is None or not math.isfinite(value):
            missing.append(variable.name)
            value = facts.get(f"rest.{variable.name}", (variable.minimum + variable.maximum) / 2)
        values[variable.name] = float(value)
    return {"values": values, "missing": missing}


def perception_proposals(fused: FusedEmotion) -> dict[str, float]:
    """X_P: what perception alone suggests, scaled by how sure it is."""
    return {
        "call": fused.confidence * fused.negative,
        "record": fused.confidence,
        "smile": fused.confidence * fused.distribution.get("happiness", 0.0),
    }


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
    clock = time.perf_counter()

    def lap(stage: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        timings[stage] = round((now - clock) * 1000, 3)
        clock = now

    visit = observation.visit
    patient = visit.patient
    ts = observation.ts.timestamp()
    facts = facts_for(patient.ward_id)
    if perceived is not None:
        perceived.apply(observation)
        observation.save(update_fields=["emotions", "environment", "head_pitch", "user_action"])
    try:
        fused = fuse(choose_estimates(observation.emotions))
    except PerceptionError as error:
        # A bad estimate is kept out of the decision, and the decision says so.
        logger.warning("observation %s: emotion estimate ignored: %s", observation.pk, error)
        fused = FusedEmotion()
    lap("fusion")

    rule_base = active_rule_base()
    inputs = fuzzy_inputs(rule_base.engine, observation, fused, facts)
    result = rule_base.engine.evaluate(inputs["values"], trace=True)
    x_fkbs = {}
    for behaviour, (output, _) in BEHAVIOUR_OUTPUTS.items():
        value = result.outputs[output]
        x_fkbs[behaviour] = value if math.isfinite(value) else 0.0
    evidence = rule_base.evidence(result.strengths)
    lap("fkbs")

    stored = state.state or {}
    ea = EmotionAppraisal.from_state(stored.get("ea", {}))
    ea.update(ts, evidence, fused.valence, facts)
    x_ea = ea.proposals
    x_p = perception_proposals(fused)
    profile = weight_profile_for(patient)
    weights = profile.weights
    appraisal = weights.combine(x_ea, x_fkbs, x_p)
    lap("appraisal")

    gates = load_gates(stored.get("gates", {}))
    selection = select(gates, appraisal, ts, facts)
    state.state = {"ea": ea.to_state(), "gates": dump_gates(gates)}
    state.last_ts = observation.ts
    state.save(update_fields=["state", "last_ts"])
    lap("selection")

    decision = Decision.objects.create(
        observation=observation,
        visit=visit,
        patient=patient,
        robot=observation.robot,
        ts=observation.ts,
        inputs={**inputs, "defaulted": sorted(result.defaulted)},
        perception={**fused.as_dict(), **(perceived.record() if perceived else {})},
        memberships=result.memberships,
        rule_strengths=[
            {"rule": number, "text": text, "strength": strength}
            for number, (text, strength) in enumerate(
                zip(result.rules, result.strengths, strict=True), start=1
            )
        ],
        proposals={"ea": x_ea, "fkbs": x_fkbs, "p": x_p},
        weights=weights.as_dict(),
        appraisal=appraisal,
        affect=ea.affect,
        actions=selection.actions,
        expression=selection.expression,
        call_raised=selection.changes.get("call") == "started",
        changes=selection.changes,
        rule_base_id=rule_base.version_id,
        weight_profile=profile,
        weight_revision=profile.revision,
        timings_ms=timings,
    )
    observation.status = Observation.Status.DECIDED
    observation.save(update_fields=["status"])
    return decision
