"""Every free-text field people type has a limit that the form and the model both keep, with a
message that says what to do; notes written before the limits stay readable."""

import pytest
from django.core.exceptions import ValidationError
from django.db import connection
from django.db.migrations.executor import MigrationExecutor
from django.urls import reverse

from dashboard.models import SURVEY_COMMENT_MAX, Survey
from dashboard.workbench import drafts
from robot.models import CLINICAL_NOTES_MAX, Patient

pytestmark = pytest.mark.django_db

MEGABYTE = "x" * 1_000_000


def patient_form(ward, **overrides):
    data = {
        "hospital_id": "MRN-7007",
        "full_name": "Rosa Lind",
        "date_of_birth": "1950-02-03",
        "ward": ward.pk,
        "room": "7",
        "clinical_notes": "",
    }
    return {**data, **overrides}


def test_six_hundred_kilobytes_of_clinical_notes_are_refused_with_a_clear_message(
    client, nurse, ward
):
    client.force_login(nurse)
    response = client.post(
        reverse("dashboard-patient-new"), patient_form(ward, clinical_notes="n" * 600_000)
    )
    assert response.status_code == 200
    assert response.context["form"].errors["clinical_notes"] == [
        f"Keep the clinical notes to {CLINICAL_NOTES_MAX} characters (600000 now)."
    ]
    assert not Patient.objects.exists()
    page = client.get(reverse("dashboard-patient-new")).content.decode()
    assert f'maxlength="{CLINICAL_NOTES_MAX}"' in page


def test_a_megabyte_survey_comment_is_refused(client, nurse, patient):
    client.force_login(nurse)
    answers = {"user_friendly": 3, "real_time": 2, "proper_results": 3, "comment": MEGABYTE}
    response = client.post(reverse("dashboard-survey-new", args=[patient.pk]), answers)
    assert response.context["form"].errors["comment"] == [
        f"Keep the comment to {SURVEY_COMMENT_MAX} characters (1000000 now)."
    ]
    assert not Survey.objects.exists()


def test_the_models_keep_the_limits_too(patient, nurse):
    patient.clinical_notes = "n" * (CLINICAL_NOTES_MAX + 1)
    with pytest.raises(ValidationError, match="Keep the clinical notes to 4000 characters"):
        patient.full_clean()
    survey = Survey(
        patient=patient, user_friendly=1, real_time=1, proper_results=1, recorded_by=nurse
    )
    survey.comment = "c" * (SURVEY_COMMENT_MAX + 1)
    with pytest.raises(ValidationError, match="Keep the comment to 1000 characters"):
        survey.full_clean()


def test_a_rule_or_a_name_past_its_limit_is_refused(baseline, expert):
    draft = drafts.start_draft(baseline, expert)
    _, errors = drafts.validate_rules(draft.spec, [{"text": "IF " + "x" * 2000}])
    assert errors[0]["message"] == "keep a rule to 1000 characters (this has 2003)"
    with pytest.raises(drafts.DraftError, match="at most 64 characters"):
        drafts.add_variable(draft, "inputs", "v" * 65, 0, 1, expert)


def test_long_notes_written_before_the_limit_stay_and_the_page_stays_small(client, nurse, patient):
    Patient.objects.filter(pk=patient.pk).update(clinical_notes="n" * 600_000)
    client.force_login(nurse)
    page = client.get(patient.get_absolute_url())
    assert len(page.content) < 100_000
    assert "written before notes were limited to 4000 characters" in page.content.decode()


@pytest.mark.django_db(transaction=True)
def test_the_migration_keeps_longer_notes_written_before_it(ward):
    executor = MigrationExecutor(connection)
    before = [("robot", "0011_history_tiers"), ("dashboard", "0004_workbench")]
    latest = executor.loader.graph.leaf_nodes()
    executor.migrate(before)
    old = MigrationExecutor(connection).loader.project_state(before).apps
    OldWard, OldPatient = old.get_model("robot", "Ward"), old.get_model("robot", "Patient")
    long_notes = "n" * 600_000
    OldPatient.objects.create(
        hospital_id="MRN-8008",
        full_name="Old Notes",
        date_of_birth="1940-01-01",
        ward=OldWard.objects.get(pk=ward.pk),
        room="8",
        clinical_notes=long_notes,
    )
    MigrationExecutor(connection).migrate(latest)
    assert Patient.objects.get(hospital_id="MRN-8008").clinical_notes == long_notes
