"""The weights editor: W_EA + W_FKBS + W_P = 1, per ward or patient, history and revert."""

import pytest
from django.urls import reverse

from dashboard.models import AuditEntry
from dashboard.workbench import weights
from robot.cognition.learning import learn_from_feedback
from robot.models import WeightChange, WeightProfile
from robot.pipeline import decide
from tests.cognition import observe

pytestmark = pytest.mark.django_db


def test_an_expert_sets_a_wards_weights_and_the_next_decision_uses_them(
    client, expert, visit, ward
):
    client.force_login(expert)
    response = client.post(reverse("workbench-weights"), {"ward": ward.pk})
    profile = WeightProfile.objects.get(ward=ward)
    assert response["Location"] == reverse("workbench-weight-profile", args=[profile.pk])
    client.post(
        response["Location"], {"ea": "0.2", "fkbs": "0.7", "p": "0.1", "reason": "trust rules"}
    )
    profile.refresh_from_db()
    assert profile.weights.as_dict() == {"ea": 0.2, "fkbs": 0.7, "p": 0.1}
    decision = decide(observe(visit, 0).pk)
    assert decision.weights == {"ea": 0.2, "fkbs": 0.7, "p": 0.1}
    change = profile.changes.get()
    assert (change.changed_by, change.reason) == (expert, "trust rules")
    entry = AuditEntry.objects.get(weight_change=change)
    assert (entry.before, entry.after) == (
        {"ea": 0.25, "fkbs": 0.5, "p": 0.25},
        {"ea": 0.2, "fkbs": 0.7, "p": 0.1},
    )


def test_weights_that_do_not_sum_to_1_are_refused_on_the_page(client, expert, db):
    profile = weights.global_profile()
    client.force_login(expert)
    url = reverse("workbench-weight-profile", args=[profile.pk])
    page = client.post(url, {"ea": "0.5", "fkbs": "0.5", "p": "0.5"}).content.decode()
    assert "W_EA + W_FKBS + W_P must be 1, not 1.5" in page
    profile.refresh_from_db()
    assert profile.weights.as_dict() == {"ea": 0.25, "fkbs": 0.5, "p": 0.25}
    assert not WeightChange.objects.exists()


def test_a_patient_gets_own_weights_starting_from_those_in_force(client, expert, patient):
    ward_profile = WeightProfile.objects.create(ward=patient.ward, w_ea=0.3, w_fkbs=0.4, w_p=0.3)
    profile = weights.profile_for(expert, patient=patient)
    assert profile.weights == ward_profile.weights
    assert weights.profile_for(expert, patient=patient) == profile


def test_the_history_shows_learned_changes_and_any_change_can_be_reverted(
    client, expert, nurse, visit
):
    decision = decide(observe(visit, 0, face="distressed").pk)
    learned = learn_from_feedback(decision, "false_alarm", nurse)
    profile = learned.profile
    client.force_login(expert)
    url = reverse("workbench-weight-profile", args=[profile.pk])
    page = client.get(url).content.decode()
    assert f"feedback on decision {decision.pk}: false alarm" in page
    assert "nina" in page
    client.post(reverse("workbench-weight-revert", args=[learned.pk]))
    profile.refresh_from_db()
    assert profile.weights.as_dict() == learned.before
    undo = profile.changes.latest("pk")
    assert undo.reverts == learned
    assert AuditEntry.objects.get(action="weights.reverted").weight_change == undo
    # The audit log shows the learned change and the revert.
    log = client.get(reverse("workbench-audit")).content.decode()
    assert "false alarm" in log and f"reverted change {learned.pk}" in log
