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
    assert f"nina&#x27;s answer “false alarm” on decision {decision.pk}" in page
    client.post(reverse("workbench-weight-revert", args=[learned.pk]))
    profile.refresh_from_db()
    assert profile.weights.as_dict() == learned.before
    undo = profile.changes.latest("pk")
    assert undo.reverts == learned
    assert AuditEntry.objects.get(action="weights.reverted").weight_change == undo
    # The audit log shows the learned change and the revert.
    log = client.get(reverse("workbench-audit")).content.decode()
    assert "false alarm" in log and f"reverted change {learned.pk}" in log


def test_one_nurses_answer_moves_only_her_patients_weights_never_every_wards(
    client, nurse, visit, expert
):
    from dashboard.models import Alert
    from tests.cognition import stream

    stream(visit, 0, 6, face="distressed")
    alert = Alert.objects.get()
    client.force_login(nurse)
    client.post(reverse("dashboard-alert-resolve", args=[alert.pk]), {"outcome": "needed"})
    everyone = weights.global_profile()
    assert everyone.weights.as_dict() == {"ea": 0.25, "fkbs": 0.5, "p": 0.25}
    assert not everyone.changes.exists()
    own = WeightProfile.objects.get(patient=visit.patient)
    change = own.changes.get()
    # The audit log says whose answer moved which weights, from what to what.
    entry = AuditEntry.objects.get(weight_change=change)
    assert entry.actor == nurse and entry.action == "weights.learned"
    assert entry.summary.startswith(
        f"nina's answer “the call was needed” on decision {alert.decision_id}"
    )
    assert entry.summary.endswith(f"(weights of patient {visit.patient})")
    assert "W_EA 0.25 → " in entry.summary


def test_weights_are_shown_to_two_decimals_everywhere(client, nurse, expert, visit):
    decision = decide(observe(visit, 0, face="distressed").pk)
    learned = learn_from_feedback(decision, "needed", nurse)
    exact = repr(learned.after["ea"])
    assert len(exact) > 6  # a long float such as 0.23898480301187972
    client.force_login(expert)
    pages = [
        reverse("workbench-weights"),
        reverse("workbench-weight-profile", args=[learned.profile_id]),
        reverse("workbench-audit"),
    ]
    for url in pages:
        page = client.get(url).content.decode()
        assert exact not in page, url
        assert f"{learned.after['ea']:.2f}" in page, url


def test_the_weights_form_starts_from_values_that_sum_to_one_at_two_decimals(client, expert, db):
    profile = weights.global_profile()
    profile.w_ea, profile.w_fkbs, profile.w_p = 1 / 3, 1 / 3, 1 / 3
    profile.save()
    assert weights.shown(profile.weights) == {"ea": 0.34, "fkbs": 0.33, "p": 0.33}
    client.force_login(expert)
    form = client.get(reverse("workbench-weight-profile", args=[profile.pk])).context["form"]
    values = [float(form[name].value()) for name in ("ea", "fkbs", "p")]
    assert sum(values) == pytest.approx(1.0)
    # Saved as shown, the form is valid.
    response = client.post(
        reverse("workbench-weight-profile", args=[profile.pk]),
        {"ea": values[0], "fkbs": values[1], "p": values[2], "reason": "as shown"},
    )
    assert response.status_code == 302
