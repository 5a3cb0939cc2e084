"""What-if: one evaluation of a draft by the engine, and the appraisal it would lead to.

The numbers are the engine's own (``Engine.evaluate(trace=True)``). The appraisal shows the
state held long enough for the emotion appraisal to settle on the rules' evidence (its
steady state), with perception proposing from the emotion input and a confidence.
"""

import math

from dashboard.workbench import drafts
from robot.cognition.cognitive_appraisal import Weights
from robot.cognition.pipeline import perception_proposals
from robot.knowledge import rule_bases
from robot.knowledge.facts import DEFAULT_FACTS
from robot.perception.fusion import FusedEmotion
from robot.vocabulary import BEHAVIOURS


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def perception(valence: float | None, confidence: float) -> FusedEmotion:
    """A fused emotion with this valence: its happy or negative share, the rest neutral."""
    if valence is None:
        return FusedEmotion()
    happy, negative = max(0.0, valence), max(0.0, -valence)
    distribution = {"happiness": happy, "sadness": negative, "neutral": 1.0 - happy - negative}
    return FusedEmotion(distribution, confidence, ("face",))


def evaluate(spec: dict, inputs: dict, confidence: float = 0.9, weights=None, facts=None) -> dict:
    rule_base = rule_bases.compile_rule_base(drafts.checked_fcl(spec))
    engine = rule_base.engine
    values = {v.name: float(inputs.get(v.name, (v.minimum + v.maximum) / 2)) for v in engine.inputs}
    result = engine.evaluate(values, trace=True)
    rows = [n for n, r in enumerate(spec["rules"], start=1) if r.get("enabled", True)]
    x_fkbs = {}
    for behaviour, (output, _) in rule_bases.BEHAVIOUR_OUTPUTS.items():
        value = result.outputs[output]
        x_fkbs[behaviour] = value if math.isfinite(value) else 0.0
    x_ea = rule_base.evidence(result.strengths)
    x_p = perception_proposals(perception(values.get("emotion"), confidence))
    weights = weights or Weights()
    facts = facts or DEFAULT_FACTS
    appraisal = weights.combine(x_ea, x_fkbs, x_p)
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
            "proposals": {"ea": x_ea, "fkbs": x_fkbs, "p": x_p},
            "c": appraisal,
            "acts": {b: appraisal[b] >= facts[f"{b}.on"] for b in BEHAVIOURS},
            "thresholds": {b: facts[f"{b}.on"] for b in BEHAVIOURS},
        },
    }
