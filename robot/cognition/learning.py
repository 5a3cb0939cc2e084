"""Learning from nurses' feedback: the weights move toward the units that agreed with them.

When a nurse says a call was needed (or reports a missed one) the right answer for that
decision was "call"; a false alarm says it was "don't call". Each unit's agreement is how
close its proposal came to that answer; weights step toward the units that agreed more
than average, stay within bounds, and are renormalised to sum to 1. Every change is stored
with its before and after, and can be reverted.

One nurse's answer about one patient moves that patient's own weights (or, with
``RNA_LEARNING_SCOPE=ward``, their ward's), never every ward's: the profile is made from the
weights in force for the patient when it does not exist yet.
"""

from django.conf import settings
from django.db import transaction

from robot.cognition.cognitive_appraisal import UNITS, Weights
from robot.models import WeightChange, WeightProfile

LEARNING_RATE = 0.05
LOWEST, HIGHEST = 0.05, 0.8
OUTCOME_TARGETS = {"needed": 1.0, "missed": 1.0, "false_alarm": 0.0}
OUTCOME_WORDS = {
    "needed": "the call was needed",
    "missed": "a missed call",
    "false_alarm": "false alarm",
}
SCOPES = ("patient", "ward")
UNIT_NAMES = {"ea": "W_EA", "fkbs": "W_FKBS", "p": "W_P"}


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


@transaction.atomic
def feedback_profile(patient, scope: str) -> WeightProfile:
    """The profile a nurse's answer about ``patient`` moves: the patient's own, or their
    ward's, made from the weights in force for the patient when there is none yet."""
    if scope not in SCOPES:
        raise ValueError(f"unknown learning scope {scope!r}: choose {', '.join(SCOPES)}")
    if scope == "patient":
        owner = {"patient": patient}
        in_force = WeightProfile.for_patient(patient)
    else:
        owner = {"ward_id": patient.ward_id}
        in_force = (
            WeightProfile.objects.filter(ward_id=patient.ward_id).first()
            or WeightProfile.objects.filter(ward__isnull=True, patient__isnull=True).first()
            or WeightProfile.objects.create()
        )
    weights = in_force.weights
    profile, _ = WeightProfile.objects.get_or_create(
        **owner, defaults={"w_ea": weights.ea, "w_fkbs": weights.fkbs, "w_p": weights.p}
    )
    return profile


def moved(before: dict, after: dict) -> str:
    """``W_EA 0.25 → 0.24, W_FKBS 0.50 → 0.52, W_P 0.25 → 0.24``: two decimals, as shown."""
    return ", ".join(
        f"{UNIT_NAMES[unit]} {before[unit]:.2f} → {after[unit]:.2f}" for unit in UNIT_NAMES
    )


def _who(person) -> str:
    if person is None:
        return "someone"
    return person.get_full_name() or person.get_username()


@transaction.atomic
def learn_from_feedback(decision, outcome: str, by, scope: str | None = None) -> WeightChange:
    """Adapt the weights of the decision's patient (or ward) to a nurse's verdict on its call.

    ``scope`` is ``"patient"`` or ``"ward"``; by default ``settings.LEARNING_SCOPE``.
    """
    if outcome not in OUTCOME_TARGETS:
        raise ValueError(f"unknown outcome {outcome!r}: choose {', '.join(OUTCOME_TARGETS)}")
    profile = feedback_profile(decision.patient, scope or settings.LEARNING_SCOPE)
    profile = WeightProfile.objects.select_for_update().get(pk=profile.pk)
    call = {unit: decision.proposals[unit]["call"] for unit in UNITS}
    weights = learned_weights(profile.weights, call, OUTCOME_TARGETS[outcome])
    answer = f"{_who(by)}'s answer “{OUTCOME_WORDS[outcome]}” on decision {decision.pk}"
    reason = f"{answer}: {moved(profile.weights.as_dict(), weights.as_dict())}"
    return change_weights(profile, weights, by, reason[:200])


def revert(change: WeightChange, by) -> WeightChange:
    return change_weights(
        change.profile,
        Weights(**change.before),
        by,
        f"revert of change {change.pk}",
        reverts=change,
    )
