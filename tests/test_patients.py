"""Nurses admit and update patients; a bad form says what is wrong and saves nothing."""

import datetime

import pytest
from django.urls import reverse
from django.utils import timezone

from dashboard.models import WardMembership
from robot.models import Patient, Robot, Ward

pytestmark = pytest.mark.django_db


def form_data(ward, **overrides):
    data = {
        "hospital_id": "mrn-2002",
        "full_name": "Joseph Okafor",
        "date_of_birth": "1952-11-02",
        "ward": ward.pk,
        "room": "14",
        "clinical_notes": "Post-operative, hip.",
        "consent_to_recording": "on",
    }
    data.update(overrides)
    return data


def test_a_nurse_adds_a_patient_and_lands_on_their_page(client, nurse, ward):
    client.force_login(nurse)
    response = client.post(reverse("dashboard-patient-new"), form_data(ward))
    patient = Patient.objects.get()
    assert response.status_code == 302
    assert response["Location"] == patient.get_absolute_url()
    assert patient.hospital_id == "MRN-2002"
    assert patient.consent_to_recording is True
    page = client.get(patient.get_absolute_url())
    assert b"Joseph Okafor" in page.content and b"MRN-2002" in page.content


def test_a_duplicate_hospital_identifier_is_a_form_error_and_nothing_is_saved(
    client, nurse, patient
):
    client.force_login(nurse)
    response = client.post(
        reverse("dashboard-patient-new"), form_data(patient.ward, hospital_id=" mrn-1001 ")
    )
    assert response.status_code == 200
    assert response.context["form"].errors["hospital_id"] == [
        "A patient with this hospital identifier already exists."
    ]
    assert b"A patient with this hospital identifier already exists." in response.content
    assert Patient.objects.count() == 1


def test_a_birth_date_in_the_future_is_refused(client, nurse, ward):
    client.force_login(nurse)
    tomorrow = timezone.localdate() + datetime.timedelta(days=1)
    response = client.post(
        reverse("dashboard-patient-new"), form_data(ward, date_of_birth=tomorrow.isoformat())
    )
    assert response.context["form"].errors["date_of_birth"] == [
        "The date of birth cannot be in the future."
    ]
    assert not Patient.objects.exists()


def test_missing_fields_are_named(client, nurse, ward):
    client.force_login(nurse)
    response = client.post(reverse("dashboard-patient-new"), form_data(ward, full_name="", room=""))
    errors = response.context["form"].errors
    assert errors["full_name"] == ["This field is required."]
    assert errors["room"] == ["This field is required."]
    assert not Patient.objects.exists()


def test_a_robot_from_another_ward_cannot_be_assigned(client, nurse, ward):
    other = Ward.objects.create(name="Ward 5")
    WardMembership.objects.create(user=nurse, ward=other)
    stranger = Robot.objects.create(name="R9", serial="D2-0009", ward=other)
    client.force_login(nurse)
    response = client.post(
        reverse("dashboard-patient-new"), form_data(ward, assigned_robot=stranger.pk)
    )
    assert response.context["form"].errors["assigned_robot"] == [
        "R9 serves Ward 5, not this patient's ward."
    ]
    assert not Patient.objects.exists()


def test_a_nurse_edits_a_patient(client, nurse, patient):
    client.force_login(nurse)
    url = reverse("dashboard-patient-edit", args=[patient.pk])
    data = form_data(patient.ward, hospital_id="MRN-1001", room="21", assigned_robot="")
    response = client.post(url, data)
    assert response.status_code == 302
    patient.refresh_from_db()
    assert (patient.room, patient.assigned_robot) == ("21", None)


def test_editing_keeps_the_identifier_unique(client, nurse, patient):
    other = Patient.objects.create(
        hospital_id="MRN-3003",
        full_name="Ana Ribeiro",
        date_of_birth="1967-06-23",
        ward=patient.ward,
        room="15",
    )
    client.force_login(nurse)
    url = reverse("dashboard-patient-edit", args=[other.pk])
    response = client.post(url, form_data(patient.ward, hospital_id="MRN-1001"))
    assert "hospital_id" in response.context["form"].errors
    other.refresh_from_db()
    assert other.hospital_id == "MRN-3003"


def test_an_expert_may_read_but_not_add_patients(client, expert, ward):
    client.force_login(expert)
    response = client.post(reverse("dashboard-patient-new"), form_data(ward))
    assert response.status_code == 403
    assert not Patient.objects.exists()


@pytest.mark.parametrize(
    ("query", "found"),
    [("ellis", True), ("mrn-1001", True), ("12", True), ("Okafor", False), ("99", False)],
)
def test_the_patient_list_searches_name_identifier_and_room(client, nurse, patient, query, found):
    client.force_login(nurse)
    response = client.get(reverse("dashboard-patients"), {"q": query})
    assert (patient in response.context["patients"]) is found


def test_the_patient_list_filters_by_ward(client, nurse, patient):
    other = Ward.objects.create(name="Ward 5")
    client.force_login(nurse)
    assert (
        patient
        in client.get(reverse("dashboard-patients"), {"ward": patient.ward_id}).context["patients"]
    )
    assert (
        patient
        not in client.get(reverse("dashboard-patients"), {"ward": other.pk}).context["patients"]
    )


def test_an_unknown_patient_is_a_404_page(client, nurse):
    client.force_login(nurse)
    response = client.get(reverse("dashboard-patient", args=[999]))
    assert response.status_code == 404


def test_a_nurse_of_one_ward_does_not_choose_it(client, nurse, ward):
    client.force_login(nurse)
    form = client.get(reverse("dashboard-patient-new")).context["form"]
    assert form["ward"].value() == ward.pk
    assert [str(value) for value, _ in form.fields["ward"].choices] == [str(ward.pk)]
    data = form_data(ward)
    data.pop("ward")
    data["ward"] = form["ward"].value()
    assert client.post(reverse("dashboard-patient-new"), data).status_code == 302


def test_a_nurse_of_two_wards_chooses(client, nurse, ward):
    WardMembership.objects.create(user=nurse, ward=Ward.objects.create(name="Ward 5"))
    client.force_login(nurse)
    form = client.get(reverse("dashboard-patient-new")).context["form"]
    assert form["ward"].value() is None


def test_the_consent_question_says_what_recording_keeps_as_the_recordings_page_does(
    client, nurse, visit
):
    from robot.models import RECORDING_WORDS

    field = Patient._meta.get_field("consent_to_recording")
    assert RECORDING_WORDS in field.help_text
    assert "sound is never kept" in RECORDING_WORDS and "frames" in RECORDING_WORDS
    client.force_login(nurse)
    form = client.get(reverse("dashboard-patient-new")).content.decode()
    assert RECORDING_WORDS in form
    patient_page = client.get(visit.patient.get_absolute_url()).content.decode()
    assert "frames and sound" not in form + patient_page
    assert "Only sound levels are kept" not in patient_page


def test_a_date_of_birth_reads_as_pages_write_it(client, nurse, ward):
    client.force_login(nurse)
    response = client.post(
        reverse("dashboard-patient-new"), form_data(ward, date_of_birth="2 Nov 1952")
    )
    assert response.status_code == 302
    patient = Patient.objects.get()
    assert patient.date_of_birth == datetime.date(1952, 11, 2)
    edit = client.get(reverse("dashboard-patient-edit", args=[patient.pk])).content.decode()
    assert 'value="2 Nov 1952"' in edit
