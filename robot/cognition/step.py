"""One decision step: a percept, the visit's memory, the knowledge base and the weights in; the
decision and the visit's next memory out.

    outcome, state = decide(percept, state, knowledge, weights)

It touches no database, reads no clock but the percept's own ``ts``, sends nothing: the
research's units in order (perception fusion, the fuzzy knowledge base, emotion appraisal,
cognitive appraisal, behaviour selection) as plain functions. Live decisions
(``robot.pipeline``), replay and the workbench's sandbox all call this one function, so replay
with the rule base that decided gives exactly the recorded decisions by construction.
"""

import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from robot.behaviour.selection import Gate, dump_gates, load_gates, select
from robot.cognition.cognitive_appraisal import Weights, perception_proposals
from robot.cognition.emotion_appraisal import EmotionAppraisal
from robot.knowledge.inputs import fuzzy_inputs
from robot.knowledge.rule_bases import BEHAVIOUR_OUTPUTS, CompiledRuleBase
from robot.perception.fusion import FusedEmotion, PerceptionError, choose_estimates, fuse
from robot.precision import compact

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Percept:
    """What the decision reads of one observation: its time and its readings, the server's
    estimates beside the robot's own."""

    ts: float
    emotions: Mapping[str, Any] = field(default_factory=dict)
    sound_db: float | None = None
    head_pitch: float | None = None
    user_action: str = ""
    environment: Mapping[str, Any] = field(default_factory=dict)
    # Already fused (the sandbox's emotion slider); otherwise the step fuses ``emotions``.
    fused: FusedEmotion | None = None

    @classmethod
    def of(cls, observation) -> "Percept":
        """The percept of a stored observation, as perception left it."""
        return cls(
            ts=observation.ts.timestamp(),
            emotions=observation.emotions,
            sound_db=observation.sound_db,
            head_pitch=observation.head_pitch,
            user_action=observation.user_action,
            environment=observation.environment,
        )


@dataclass(frozen=True)
class Knowledge:
    """The knowledge base in force: the compiled rule base and the system facts."""

    rule_base: CompiledRuleBase
    facts: Mapping[str, float]


@dataclass
class VisitState:
    """What the decision remembers of a visit between steps: the emotion appraisal and the
    behaviour gates, and the time of the last percept applied."""

    appraisal: EmotionAppraisal = field(default_factory=EmotionAppraisal)
    gates: dict[str, Gate] = field(default_factory=lambda: load_gates({}))
    ts: float | None = None

    @classmethod
    def from_json(cls, data: Mapping | None) -> "VisitState":
        data = data or {}
        return cls(
            appraisal=EmotionAppraisal.from_state(data.get("ea", {})),
            gates=load_gates(data.get("gates", {})),
            ts=data.get("ts"),
        )

    def to_json(self) -> dict:
        return {"ea": self.appraisal.to_state(), "gates": dump_gates(self.gates), "ts": self.ts}

    def copy(self) -> "VisitState":
        return VisitState.from_json(self.to_json())


@dataclass(frozen=True)
class Outcome:
    """One decision, with everything needed to record and explain it."""

    inputs: dict
    perception: dict
    memberships: dict
    rule_strengths: list[dict]
    reasons: dict
    proposals: dict
    weights: dict
    appraisal: dict
    affect: dict
    actions: list[str]
    expression: str
    changes: dict

    @property
    def call_raised(self) -> bool:
        return self.changes.get("call") == "started"

    def record(self) -> dict:
        """The decision as it is stored: numbers to seven significant digits (a month of a
        ward's decisions is kept), the robot's affect without the appraisal's levels (they are
        X_EA), the rules' strengths without their text (the rule-base version has it), and for
        each behaviour the rules that fired for it, strongest first, by number and strength:
        each one's conditions and their degrees follow from the decision's rule-base version and
        memberships (``CompiledRuleBase.reasons``), so they are not written out again for every
        frame. Live decisions and replay compare these, so they agree to the digit."""
        return {
            "inputs": compact(self.inputs),
            "perception": compact(self.perception),
            "memberships": compact(self.memberships),
            "rule_strengths": compact(self.rule_strengths),
            "reasons": {
                behaviour: [
                    {"rule": reason["rule"], "strength": compact(reason["strength"])}
                    for reason in fired
                ]
                for behaviour, fired in self.reasons.items()
            },
            "proposals": compact(self.proposals),
            "weights": self.weights,
            "affect": compact({k: v for k, v in self.affect.items() if k != "levels"}),
            "changes": self.changes,
            **self.behaviour(),
        }

    def behaviour(self) -> dict:
        """What the robot does, as ``record`` stores it: C for each behaviour, the actions,
        the expression, whether a call started. Replay compares only these, so a day's replay
        does not write out the rest of each of its 200,000 traces."""
        return {
            "appraisal": compact(self.appraisal),
            "actions": self.actions,
            "expression": self.expression,
            "call_raised": self.call_raised,
        }


def fused_emotion(emotions: Mapping[str, Any]) -> FusedEmotion:
    """The modalities' estimates fused; a bad estimate is kept out, not allowed to stop the
    decision (the decision shows no emotion read from it)."""
    try:
        return fuse(choose_estimates(dict(emotions)))
    except PerceptionError as error:
        logger.warning("emotion estimate ignored: %s", error)
        return FusedEmotion()


def decide(
    percept: Percept, state: VisitState, knowledge: Knowledge, weights: Weights
) -> tuple[Outcome, VisitState]:
    """The decision for ``percept`` and the visit's memory after it; ``state`` is unchanged."""
    state = state.copy()
    facts = knowledge.facts
    rule_base = knowledge.rule_base

    fused = percept.fused if percept.fused is not None else fused_emotion(percept.emotions)
    inputs = fuzzy_inputs(
        rule_base.engine,
        fused.valence,
        percept.sound_db,
        percept.head_pitch,
        percept.user_action,
        percept.environment,
        facts,
    )
    result = rule_base.engine.evaluate(inputs["values"], trace=True, sets=False)
    x_fkbs = {}
    for behaviour, (output, _) in BEHAVIOUR_OUTPUTS.items():
        value = result.outputs[output]
        x_fkbs[behaviour] = value if math.isfinite(value) else 0.0

    state.appraisal.update(percept.ts, rule_base.evidence(result.strengths), fused.valence, facts)
    x_ea = state.appraisal.proposals
    x_p = perception_proposals(
        fused.confidence, fused.negative, fused.distribution.get("happiness", 0.0)
    )
    appraisal = weights.combine(x_ea, x_fkbs, x_p)

    selection = select(state.gates, appraisal, percept.ts, facts)
    state.ts = percept.ts

    outcome = Outcome(
        inputs={**inputs, "defaulted": sorted(result.defaulted)},
        perception=fused.as_dict(),
        memberships=result.memberships,
        rule_strengths=[
            {"rule": number, "strength": strength}
            for number, strength in enumerate(result.strengths, start=1)
        ],
        reasons=rule_base.reasons(result.memberships, result.strengths),
        proposals={"ea": x_ea, "fkbs": x_fkbs, "p": x_p},
        weights=weights.as_dict(),
        appraisal=appraisal,
        affect=state.appraisal.affect,
        actions=selection.actions,
        expression=selection.expression,
        changes=selection.changes,
    )
    return outcome, state
