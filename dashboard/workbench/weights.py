"""The weights editor: W_EA, W_FKBS and W_P globally, per ward or per patient.

Changes go through ``robot.cognition.learning.change_weights`` like the learned ones, so
the profile's history holds both and every change can be reverted.
"""

from django.db import transaction

from dashboard.workbench import audit
from robot.cognition import learning
from robot.cognition.cognitive_appraisal import Weights, WeightsError
from robot.models import WeightChange, WeightProfile


def shown(weights: Weights) -> dict[str, float]:
    """The weights to two decimals, as every page shows them, still summing to exactly 1:
    the hundredths lost to rounding go to the weights that lost most."""
    exact = {unit: value * 100 for unit, value in weights.as_dict().items()}
    cents = {unit: int(value) for unit, value in exact.items()}
    short = 100 - sum(cents.values())
    for unit in sorted(exact, key=lambda u: exact[u] - cents[u], reverse=True)[:short]:
        cents[unit] += 1
    return {unit: cents[unit] / 100 for unit in cents}


def global_profile() -> WeightProfile:
    return (
        WeightProfile.objects.filter(ward__isnull=True, patient__isnull=True).first()
        or WeightProfile.objects.create()
    )


def profiles() -> list[WeightProfile]:
    """The global profile first, then the wards', then the patients'."""
    global_profile()
    every = WeightProfile.objects.select_related("ward", "patient")
    return sorted(
        every,
        key=lambda p: (bool(p.patient_id), bool(p.ward_id), str(p.ward or p.patient or "")),
    )


@transaction.atomic
def profile_for(by, ward=None, patient=None) -> WeightProfile:
    """The ward's or patient's own profile, made from the weights they use now if new."""
    existing = WeightProfile.objects.filter(ward=ward, patient=patient).first()
    if existing:
        return existing
    if patient is not None:
        current = WeightProfile.for_patient(patient).weights
    else:
        current = global_profile().weights
    profile = WeightProfile(ward=ward, patient=patient)
    profile.set_weights(current)
    profile.save()
    audit.record(
        by,
        audit.Action.WEIGHTS_CHANGED,
        f"gave {profile.scope} its own weights",
        after=current.as_dict(),
    )
    return profile


def set_weights(profile: WeightProfile, ea, fkbs, p, by, reason: str = "") -> WeightChange:
    """Raises ``WeightsError`` unless each is in [0, 1] and they sum to 1."""
    try:
        weights = Weights(ea=float(ea), fkbs=float(fkbs), p=float(p))
    except (TypeError, ValueError) as error:
        raise WeightsError(str(error)) from None
    with transaction.atomic():
        change = learning.change_weights(
            profile, weights, by, (reason or "set in the workbench")[:200]
        )
        audit.record(
            by,
            audit.Action.WEIGHTS_CHANGED,
            f"changed the weights of {change.profile.scope}: {change.reason}",
            before=change.before,
            after=change.after,
            weight_change=change,
        )
    return change


@transaction.atomic
def learn_from_answer(decision, outcome: str, nurse) -> WeightChange:
    """A nurse's answer on a call moves the patient's (or ward's) weights; the audit log
    says whose answer moved which weights, from what to what."""
    change = learning.learn_from_feedback(decision, outcome, nurse)
    audit.record(
        nurse,
        audit.Action.WEIGHTS_LEARNED,
        f"{change.reason} (weights of {change.profile.scope})",
        before=change.before,
        after=change.after,
        weight_change=change,
    )
    return change


@transaction.atomic
def revert(change: WeightChange, by) -> WeightChange:
    undo = learning.revert(change, by)
    audit.record(
        by,
        audit.Action.WEIGHTS_REVERTED,
        f"reverted change {change.pk} of {change.profile.scope} ({change.reason})",
        before=undo.before,
        after=undo.after,
        weight_change=undo,
    )
    return undo
