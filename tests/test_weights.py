"""Weights of the cognitive appraisal: validated, learned from nurses, every change reversible."""

import pytest
from django.core.exceptions import ValidationError
from hypothesis import given
from hypothesis import strategies as st

from robot.cognition.cognitive_appraisal import Weights, WeightsError
from robot.cognition.learning import (
    HIGHEST,
    LOWEST,
    learn_from_feedback,
    learned_weights,
    revert,
)
from robot.models import WeightChange, WeightProfile
from robot.pipeline import decide
from tests.cognition import observe


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ((0.5, 0.5, 0.5), "W_EA \\+ W_FKBS \\+ W_P must be 1, not 1.5"),
        ((1.2, -0.1, -0.1), "W_EA = 1.2 is outside \\[0, 1\\]"),
        ((0.25, float("nan"), 0.25), "W_FKBS must be a number"),
        ((0.25, 0.5, "0.25"), "W_P must be a number"),
        ((0.25, 0.5, 0.25 + 2e-9), "must be 1"),
    ],
)
def test_weights_that_are_not_each_in_0_1_and_summing_to_1_are_refused(values, message):
    with pytest.raises(WeightsError, match=message):
        Weights(*values)


def test_weights_within_a_billionth_of_one_are_accepted():
    assert Weights(0.25, 0.5, 0.25 + 5e-10).p == pytest.approx(0.25)


def test_the_default_weights_are_the_researchs():
    assert Weights().as_dict() == {"ea": 0.25, "fkbs": 0.5, "p": 0.25}


@pytest.mark.django_db
def test_a_bad_profile_is_a_clear_error_and_nothing_is_saved(ward):
    with pytest.raises(ValidationError, match="must be 1, not 1.1"):
        WeightProfile.objects.create(ward=ward, w_ea=0.3, w_fkbs=0.5, w_p=0.3)
    assert not WeightProfile.objects.filter(ward=ward).exists()


@pytest.mark.django_db
def test_the_patients_weights_win_over_the_wards_and_the_wards_over_the_global(visit):
    global_profile = WeightProfile.objects.get(ward__isnull=True, patient__isnull=True)
    assert decide(observe(visit, 0).pk).weight_profile == global_profile
    ward_profile = WeightProfile.objects.create(
        ward=visit.patient.ward, w_ea=0.2, w_fkbs=0.6, w_p=0.2
    )
    assert decide(observe(visit, 1).pk).weight_profile == ward_profile
    own = WeightProfile.objects.create(patient=visit.patient, w_ea=0.1, w_fkbs=0.8, w_p=0.1)
    decision = decide(observe(visit, 2).pk)
    assert decision.weight_profile == own
    assert decision.weights == {"ea": 0.1, "fkbs": 0.8, "p": 0.1}


def test_a_needed_call_moves_weight_toward_the_units_that_proposed_calling():
    before = Weights()
    after = learned_weights(before, {"ea": 0.9, "fkbs": 0.5, "p": 0.1}, target=1.0)
    assert after.ea > before.ea
    assert after.p < before.p
    assert after.ea + after.fkbs + after.p == pytest.approx(1.0, abs=1e-12)


def test_a_false_alarm_moves_weight_away_from_the_units_that_proposed_calling():
    before = Weights()
    after = learned_weights(before, {"ea": 0.9, "fkbs": 0.5, "p": 0.1}, target=0.0)
    assert after.ea < before.ea
    assert after.p > before.p


@given(
    st.lists(
        st.tuples(st.floats(0, 1), st.floats(0, 1), st.floats(0, 1), st.sampled_from([0.0, 1.0])),
        min_size=1,
        max_size=200,
    )
)
def test_learning_keeps_the_weights_within_bounds_and_summing_to_one(feedback):
    weights = Weights()
    for ea, fkbs, p, target in feedback:
        weights = learned_weights(weights, {"ea": ea, "fkbs": fkbs, "p": p}, target)
        for unit in ("ea", "fkbs", "p"):
            assert LOWEST - 1e-12 <= getattr(weights, unit) <= HIGHEST + 1e-12
        assert abs(weights.ea + weights.fkbs + weights.p - 1.0) <= 1e-9


@pytest.mark.django_db
def test_feedback_moves_the_patients_own_weights_and_says_whose_answer_moved_what(visit, nurse):
    decision = decide(observe(visit, 0, face="distressed").pk)
    global_profile = decision.weight_profile
    change = learn_from_feedback(decision, "false_alarm", nurse)
    global_profile.refresh_from_db()
    # Every ward's weights stay; the patient has their own now, moved by the answer.
    assert global_profile.weights.as_dict() == {"ea": 0.25, "fkbs": 0.5, "p": 0.25}
    assert global_profile.revision == 1
    own = WeightProfile.objects.get(patient=visit.patient)
    assert change.profile == own and change.changed_by == nurse
    assert change.before == {"ea": 0.25, "fkbs": 0.5, "p": 0.25}
    assert change.after == own.weights.as_dict() != change.before
    after = change.after
    assert change.reason == (
        f"nina's answer “false alarm” on decision {decision.pk}: W_EA 0.25 → {after['ea']:.2f}, "
        f"W_FKBS 0.50 → {after['fkbs']:.2f}, W_P 0.25 → {after['p']:.2f}"
    )
    assert own.revision == 2
    assert decide(observe(visit, 1).pk).weight_profile == own

    undo = revert(change, nurse)
    own.refresh_from_db()
    assert own.weights.as_dict() == {"ea": 0.25, "fkbs": 0.5, "p": 0.25}
    assert undo.reverts == change
    assert WeightChange.objects.filter(profile=own).count() == 2


@pytest.mark.django_db
def test_a_patients_new_weights_start_from_their_wards_and_leave_the_ward_alone(visit, nurse):
    ward_profile = WeightProfile.objects.create(
        ward=visit.patient.ward, w_ea=0.2, w_fkbs=0.6, w_p=0.2
    )
    decision = decide(observe(visit, 0, face="distressed").pk)
    change = learn_from_feedback(decision, "needed", nurse)
    assert change.before == {"ea": 0.2, "fkbs": 0.6, "p": 0.2}
    assert change.profile.patient == visit.patient
    ward_profile.refresh_from_db()
    assert ward_profile.weights.as_dict() == {"ea": 0.2, "fkbs": 0.6, "p": 0.2}


@pytest.mark.django_db
def test_with_the_ward_scope_feedback_moves_the_wards_weights_only(visit, nurse, settings):
    settings.LEARNING_SCOPE = "ward"
    decision = decide(observe(visit, 0, face="distressed").pk)
    change = learn_from_feedback(decision, "needed", nurse)
    assert change.profile.ward == visit.patient.ward and change.profile.patient is None
    assert not WeightProfile.objects.filter(patient=visit.patient).exists()
    untouched = WeightProfile.objects.get(ward__isnull=True, patient__isnull=True)
    assert untouched.weights.as_dict() == {"ea": 0.25, "fkbs": 0.5, "p": 0.25}
    # A second answer moves the same ward profile again.
    again = learn_from_feedback(decision, "needed", nurse)
    assert again.profile == change.profile and again.before == change.after


@pytest.mark.django_db
def test_an_unknown_outcome_changes_nothing(visit, nurse):
    decision = decide(observe(visit, 0).pk)
    with pytest.raises(ValueError, match="unknown outcome 'maybe'"):
        learn_from_feedback(decision, "maybe", nurse)
    assert not WeightChange.objects.exists()
