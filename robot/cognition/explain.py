"""A decision in words, from its record alone (so old decisions explain themselves too)."""

from robot.knowledge.rule_bases import rule_texts
from robot.link.clock import describe

BEHAVIOUR_WORDS = {"call": "Call the nurses", "record": "Record the data", "smile": "Smile"}
ACTION_WORDS = {"call_nurses": "call the nurses", "record_data": "record the data"}


def explain(decision) -> list[str]:
    lines = [_inputs_line(decision.inputs)]
    fired = [r for r in decision.rule_strengths if r["strength"] > 0]
    if fired:
        texts = rule_texts(decision.rule_base_id)
        for rule in sorted(fired, key=lambda r: -r["strength"]):
            # Decisions stored before the texts were left to the rule base carry their own.
            text = rule.get("text") or _nth(texts, rule["rule"])
            lines.append(f"Rule {rule['rule']} fired at {rule['strength']:.2f}: {text}")
    else:
        lines.append("No rule fired; the fuzzy outputs took their defaults.")
    weights = decision.weights
    for behaviour, words in BEHAVIOUR_WORDS.items():
        p = decision.proposals
        lines.append(
            f"{words}: C = {weights['ea']:.2f}×{p['ea'][behaviour]:.2f} (emotion appraisal)"
            f" + {weights['fkbs']:.2f}×{p['fkbs'][behaviour]:.2f} (rules)"
            f" + {weights['p']:.2f}×{p['p'][behaviour]:.2f} (perception)"
            f" = {decision.appraisal[behaviour]:.2f}"
        )
    lines.append(_decided_line(decision))
    clock = _clock_line(decision)
    if clock:
        lines.append(clock)
    return lines


def _nth(texts: list[str], number: int) -> str:
    return texts[number - 1] if 0 < number <= len(texts) else f"rule {number}"


def _clock_line(decision) -> str | None:
    """When the observation's time is not the robot's, why (robot.link.clock)."""
    note = getattr(getattr(decision, "observation", None), "clock", None)
    if not note:
        return None
    return f"Time: {describe(note)}."


def _inputs_line(inputs: dict) -> str:
    values = inputs["values"]
    parts = []
    for name, value in values.items():
        unit = {"sound": " dB", "head": "°"}.get(name, "")
        parts.append(
            f"{name} {value:+.2f}{unit}" if name == "emotion" else f"{name} {value:g}{unit}"
        )
    line = "Inputs: " + ", ".join(parts)
    if inputs.get("missing"):
        line += f" (not measured, resting value used: {', '.join(inputs['missing'])})"
    return line


def _decided_line(decision) -> str:
    actions = [ACTION_WORDS[a] for a in decision.actions]
    if decision.call_raised:
        actions = [a + " (starting now)" if a == "call the nurses" else a for a in actions]
    said = ", ".join(actions) if actions else "no action"
    return f"Decided: {said}; expression {decision.expression}."
