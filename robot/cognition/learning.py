"""Learning from nurses' feedback: the weights move toward the units that agreed with them.

When a nurse says a call was needed (or reports a missed one) the right answer for that
decision was "call"; a false alarm says it was "don't call". Each unit's agreement is how
close its proposal came to that answer; weights step toward the units that agreed more
than average, stay within bounds, and are renormalised to sum to 1. Every change is stored
with its before and after, and can be reverted.
"""

from django.db import transaction

from robot.cognition.cognitive_appraisal import UNITS, Weights
from robot.models import WeightChange, WeightProfile

LEARNING_RATE = 0.05
LOWEST, HIGHEST = 0.05, 0.8
OUTCOME_TARGETS = {"needed": 1.0, "missed": 1.0, "false_alarm": 0.0}


def learned_weights(weights: Weights, call_proposals: dict[str, float], target: float) -> Weights:
    agreement = {unit: 1.0 - abs(target - call_proposals[unit]) for unit in UNITS}
    mean = sum(agreement.values()) / len(UNITS)
    stepped = {
        unit: getattr(weights, unit) + LEARNING_RATE * (agreement[unit] - mean) for unit in UNITS
    }
    return Weights(**_within_bounds(stepped))


def _within_bounds(values: dict[str, float]) -> dict[str, float]:
    """The nearest weights in [LOWEST, HIGHEST] that sum to 1 (clip, then share the rest)."""
    values = {unit: min(HIGHEST, max(LOWEST, value)) for unit, value in values.items()}
    for _ in range(len(values)):
        excess = sum(values.values()) - 1.0
        free = [u for u, v in values.items() if (v > LOWEST if excess > 0 else v < HIGHEST)]
        if abs(excess) < 1e-15 or not free:
            break
        share = excess / len(free)
        for unit in free:
            values[unit] = min(HIGHEST, max(LOWEST, values[unit] - share))
    # Absorb the last rounding error in the largest weight, well inside its bounds.
    largest = max(values, key=lambda unit: values[unit])
    values[largest] += 1.0 - sum(values.values())
    return values


@transaction.atomic
def change_weights(profile: WeightProfile, weights: Weights, by, reason: str, reverts=None):
    profile = WeightProfile.objects.select_for_update().get(pk=profile.pk)
    before = profile.weights.as_dict()
    profile.set_weights(weights)
    profile.revision += 1
    profile.save()
    return WeightChange.objects.create(
        profile=profile,
        changed_by=by,
        reason=reason,
        before=before,
        after=weights.as_dict(),
        reverts=reverts,
    )


def learn_from_feedback(decision, outcome: str, by) -> WeightChange:
    """Adapt the weights that made ``decision`` to a nurse's verdict on its call."""
    if outcome not in OUTCOME_TARGETS:
        raise ValueError(f"unknown outcome {outcome!r}: choose {', '.join(OUTCOME_TARGETS)}")
    profile = decision.weight_profile
    if profile is None:
        raise ValueError(f"decision {decision.pk} has no weight profile to learn into")
    call = {unit: decision.proposals[unit]["call"] for unit in UNITS}
    weights = learned_weights(profile.weights, call, OUTCOME_TARGETS[outcome])
    words = outcome.replace("_", " ")
    return change_weights(profile, weights, by, f"feedback on decision {decision.pk}: {words}")


def revert(change: WeightChange, by) -> WeightChange:
    return change_weights(
        change.profile,
        Weights(**change.before),
        by,
        f"revert of change {change.pk}",
        reverts=change,
    )
