"""Why the robot called, in words a nurse reads at a glance::

    Distressed and loud for 20 s (face strongly negative, voice 72 dB)
    Quiet and looking down for 14 s (voice 36 dB, head 26° down)

Built from the decision's structured rule data (``decision.reasons["call"]``: the rules that
fired for calling, each condition's input, term, hedges, negation and degree) and its input
values, in the rule base's own words for them (``dashboard.labels``); never from rule text. A
decision from before ``reasons`` was kept gets the same data rebuilt from its rule strengths and
memberships with the rule base that made it. How long comes from the visit's recent decisions,
read back in one bounded, indexed query.
"""

import datetime
import functools
from dataclasses import dataclass

from django.db.models import FloatField
from django.db.models.fields.json import KT
from django.db.models.functions import Cast

from dashboard import labels
from robot.knowledge.rule_bases import CompiledRuleBase, compile_rule_base
from robot.models import Decision, RuleBaseVersion

# A call rule firing at least this strongly is evidence for calling, in the duration's count.
EVIDENCE_AT = 0.5
# Decisions read back at most for the duration: 5 minutes at 5 frames a second.
LOOKBACK = 1500
# Frames without evidence that do not end it (the appraisal integrates over noisy frames too),
# and a pause between two decisions that does (the robot went away).
NOISY_FRAMES = 2
PAUSE_S = 30.0
# Other call rules join the strongest one when they fire at least this share as strongly.
ALONGSIDE = 0.5
MOST_RULES = 3


@dataclass(frozen=True)
class Duration:
    seconds: float
    at_least: bool = False

    def __str__(self) -> str:
        amount = (
            f"{round(self.seconds)} s" if self.seconds < 90 else f"{round(self.seconds / 60)} min"
        )
        return f"over {amount}" if self.at_least else amount


@functools.lru_cache(maxsize=8)
def _compiled(fcl_text: str) -> CompiledRuleBase:
    return compile_rule_base(fcl_text)


def call_reasons(decision: Decision, fcl_text: str) -> list[dict]:
    """The rules that fired for calling, strongest first, each with its conditions and the
    degree its input met each: from the decision's rule base and memberships (a decision keeps
    the rules' numbers and strengths; some older ones kept the conditions too)."""
    kept = (decision.reasons or {}).get("call")
    if kept is not None and all("when" in reason for reason in kept):
        return kept
    strengths = [r["strength"] for r in sorted(decision.rule_strengths, key=lambda r: r["rule"])]
    return _compiled(fcl_text).reasons(decision.memberships, strengths)["call"]


def call_duration(decision: Decision) -> Duration | None:
    """How long the evidence for calling has lasted up to ``decision`` on its visit."""
    rows = (
        Decision.objects.filter(patient_id=decision.patient_id, ts__lte=decision.ts)
        .order_by("-ts")
        .annotate(evidence=Cast(KT("reasons__call__0__strength"), FloatField()))
        .values_list("ts", "visit_id", "evidence")[:LOOKBACK]
    )
    earliest, misses, previous, read = None, 0, decision.ts, 0
    for ts, visit_id, evidence in rows:
        read += 1
        if visit_id != decision.visit_id or (previous - ts).total_seconds() > PAUSE_S:
            break
        previous = ts
        if evidence is not None and evidence >= EVIDENCE_AT:
            earliest, misses = ts, 0
            continue
        misses += 1
        if misses > NOISY_FRAMES:
            break
    else:
        return _since(decision.ts, earliest, at_least=read == LOOKBACK)
    return _since(decision.ts, earliest)


def _since(now: datetime.datetime, earliest, at_least: bool = False) -> Duration | None:
    if earliest is None:
        return None
    seconds = (now - earliest).total_seconds()
    return Duration(seconds, at_least) if seconds >= 1 else None


def _number(value: float) -> str:
    return f"{value:.0f}" if abs(value) >= 10 else f"{value:.2g}"


def _adverb(degree: float) -> str:
    if degree >= 0.9:
        return "strongly"
    if degree >= 0.6:
        return "clearly"
    if degree >= 0.3:
        return "somewhat"
    return "slightly"


def _phrase(condition: dict, words: labels.Words) -> str:
    said = " ".join([*condition["hedges"], words.term(condition["variable"], condition["term"])])
    return f"not {said}" if condition["negated"] else said


def _joined(phrases: list[str]) -> str:
    return phrases[0] if len(phrases) == 1 else f"{', '.join(phrases[:-1])} and {phrases[-1]}"


def _reading(
    variable: str, inputs: dict, condition: dict | None, memberships: dict, words: labels.Words
) -> str:
    name = words.variable(variable)
    if variable in inputs.get("missing", []):
        return f"{name} not measured"
    unit = words.unit(variable)
    if unit:
        space = "" if unit[0] in "°%" else " "
        return f"{name} {_number(inputs['values'][variable])}{space}{unit}"
    if condition is None:
        degrees = memberships.get(variable) or {}
        if not degrees:
            return f"{name} {_number(inputs['values'][variable])}"
        term = max(degrees, key=degrees.get)
        condition = {"term": term, "degree": degrees[term], "negated": False}
    term = condition["term"].replace("_", " ")
    if condition["negated"]:
        return f"{name} not {term}"
    return f"{name} {_adverb(condition['degree'])} {term}"


def sentence(
    reasons: list[dict],
    inputs: dict,
    memberships: dict,
    words: labels.Words,
    duration: Duration | None = None,
) -> str:
    """The reason in words from the call's rules and the inputs' values (a pure function)."""
    strongest = reasons[0]["strength"] if reasons else 0.0
    chosen = [r for r in reasons if r["strength"] >= ALONGSIDE * strongest][:MOST_RULES]
    conditions: dict[tuple, dict] = {}
    for reason in chosen:
        for condition in reason["when"]:
            key = (condition["variable"], condition["term"], *condition["hedges"])
            conditions.setdefault(key + (condition["negated"],), condition)
    first_of: dict[str, dict] = {}
    for condition in conditions.values():
        first_of.setdefault(condition["variable"], condition)
    if conditions:
        headline = _joined([_phrase(c, words) for c in conditions.values()])
        shown = list(first_of)
    else:
        headline = "called on what the robot has seen over time"
        missing = inputs.get("missing", [])
        shown = [name for name in inputs["values"] if name not in missing]
    text = headline[0].upper() + headline[1:]
    if duration is not None:
        text += f" for {duration}"
    details = [_reading(v, inputs, first_of.get(v), memberships, words) for v in shown]
    return f"{text} ({', '.join(details)})" if details else text


def reason_for(decision: Decision) -> str:
    """Why ``decision`` called the nurses, as an alert shows it."""
    fcl = RuleBaseVersion.objects.values_list("fcl", flat=True).get(pk=decision.rule_base_id)
    return sentence(
        call_reasons(decision, fcl),
        decision.inputs,
        decision.memberships,
        labels.words_of(fcl),
        call_duration(decision),
    )
