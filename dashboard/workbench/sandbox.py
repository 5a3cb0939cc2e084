"""What-if: one evaluation of a draft by the engine, and the decision it would lead to.

The numbers of the rules are the engine's own (``Engine.evaluate(trace=True)``). The appraisal
is the live decision step's (``robot.cognition.step.decide``), run on the same reading held
second after second until nothing changes any more: the emotion appraisal has settled on the
rules' evidence and the behaviour gates have opened or closed, as they would for a patient in
that state for a while. The emotion input is taken as the fused emotion, read with the
confidence given, so perception proposes from it at that confidence.
"""

import math

from dashboard.workbench import drafts
from robot.cognition import step
from robot.cognition.cognitive_appraisal import Weights
from robot.cognition.step import Knowledge, Percept, VisitState
from robot.knowledge import rule_bases
from robot.knowledge.facts import DEFAULT_FACTS
from robot.perception.fusion import FusedEmotion
from robot.vocabulary import BEHAVIOURS, EMOTIONS

# A held state settles well within this (the slowest appraisal follows in seconds).
MOST_HELD_S = 1200


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def perception(valence: float | None, confidence: float) -> FusedEmotion:
    """A fused emotion with this valence: its happy or negative share, the rest neutral."""
    if valence is None:
        return FusedEmotion()
    happy, negative = max(0.0, valence), max(0.0, -valence)
    distribution = dict.fromkeys(EMOTIONS, 0.0)
    distribution.update(happiness=happy, sadness=negative, neutral=1.0 - happy - negative)
    return FusedEmotion(distribution, confidence, ("face",))


def held(percept: Percept, knowledge: Knowledge, weights: Weights) -> step.Outcome:
    """The decision once ``percept`` has been held long enough that nothing changes."""
    state = VisitState()
    outcome = None
    for second in range(MOST_HELD_S):
        at = Percept(**{**percept.__dict__, "ts": percept.ts + second})
        outcome, after = step.decide(at, state, knowledge, weights)
        if after.appraisal.levels == state.appraisal.levels and _gates(after) == _gates(state):
            break
        state = after
    return outcome


def _gates(state: VisitState) -> dict:
    return {b: (g.active, g.charge, g.crossing) for b, g in state.gates.items()}


def evaluate(spec: dict, inputs: dict, confidence: float = 0.9, weights=None, facts=None) -> dict:
    rule_base = rule_bases.compile_rule_base(drafts.checked_fcl(spec))
    engine = rule_base.engine
    values = {v.name: float(inputs.get(v.name, (v.minimum + v.maximum) / 2)) for v in engine.inputs}
    result = engine.evaluate(values, trace=True)
    rows = [n for n, r in enumerate(spec["rules"], start=1) if r.get("enabled", True)]
    facts = facts or DEFAULT_FACTS
    weights = weights or Weights()
    others = {name: value for name, value in values.items() if name not in ("sound", "head")}
    percept = Percept(
        ts=0.0,
        fused=perception(values.get("emotion"), confidence),
        sound_db=values.get("sound"),
        head_pitch=values.get("head"),
        environment=others,
    )
    decided = held(percept, Knowledge(rule_base, facts), weights)
    in_force = {
        "call": "call_nurses" in decided.actions,
        "record": "record_data" in decided.actions,
        "smile": decided.expression == "smile",
    }
    return {
        "inputs": result.inputs,
        "outputs": {name: _finite(value) for name, value in result.outputs.items()},
        "defaulted": sorted(result.defaulted),
        "memberships": result.memberships,
        "rules": [
            {"rule": row, "text": text, "strength": strength}
            for row, text, strength in zip(rows, result.rules, result.strengths, strict=True)
        ],
        "aggregated": {
            name: None if xy is None else {"x": xy[0].tolist(), "y": xy[1].tolist()}
            for name, xy in result.aggregated.items()
        },
        "appraisal": {
            "weights": weights.as_dict(),
            "proposals": decided.proposals,
            "c": decided.appraisal,
            "acts": in_force,
            "thresholds": {b: facts[f"{b}.on"] for b in BEHAVIOURS},
        },
    }
