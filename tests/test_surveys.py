"""Patients rate the robot on three questions; nurses record it, experts read the summary."""

import csv
import io

import pytest
from django.urls import reverse

from dashboard.models import Survey
from robot.models import Patient

pytestmark = pytest.mark.django_db


def answers(**overrides):
    data = {"user_friendly": "3", "real_time": "1", "proper_results": "2", "comment": "Kind robot."}
    data.update(overrides)
    return data


def test_a_nurse_records_a_patients_survey(client, nurse, patient):
    client.force_login(nurse)
    response = client.post(reverse("dashboard-survey-new", args=[patient.pk]), answers())
    assert response.status_code == 302
    survey = Survey.objects.get()
    assert (survey.user_friendly, survey.real_time, survey.proper_results) == (3, 1, 2)
    assert survey.recorded_by == nurse
    page = client.get(patient.get_absolute_url()).content.decode()
    assert "3 (very good)" in page and "1 (poor)" in page and "Kind robot." in page


@pytest.mark.parametrize("bad", ["4", "0", "", "good"])
def test_a_rating_outside_1_to_3_is_refused_with_a_message(client, nurse, patient, bad):
    client.force_login(nurse)
    response = client.post(
        reverse("dashboard-survey-new", args=[patient.pk]), answers(real_time=bad)
    )
    assert response.status_code == 200
    assert response.context["form"].errors["real_time"] == [
        "Choose a rating from 1 (poor) to 3 (very good)."
    ]
    assert not Survey.objects.exists()


def test_the_summary_averages_each_question_per_patient_and_overall(client, nurse, expert, patient):
    other = Patient.objects.create(
        hospital_id="MRN-2",
        full_name="Joseph Okafor",
        date_of_birth="1952-11-02",
        ward=patient.ward,
        room="14",
    )
    for who, ratings in [(patient, (3, 1, 2)), (patient, (2, 2, 2)), (other, (1, 1, 3))]:
        Survey.objects.create(
            patient=who,
            user_friendly=ratings[0],
            real_time=ratings[1],
            proper_results=ratings[2],
            recorded_by=nurse,
        )
    client.force_login(expert)
    response = client.get(reverse("dashboard-surveys"))
    rows = {row.full_name: row for row in response.context["rows"]}
    assert rows["Margaret Ellis"].answers == 2
    assert rows["Margaret Ellis"].user_friendly == pytest.approx(2.5)
    assert rows["Joseph Okafor"].proper_results == pytest.approx(3.0)
    assert response.context["overall"]["real_time"] == pytest.approx(4 / 3)
    assert "vendor/plotly.min.js" in response.content.decode()


def test_experts_read_surveys_but_do_not_record_them(client, expert, patient):
    client.force_login(expert)
    url = reverse("dashboard-survey-new", args=[patient.pk])
    assert client.post(url, answers()).status_code == 403
    assert not Survey.objects.exists()


def test_the_csv_export_has_every_answer_and_no_spreadsheet_formulas(client, nurse, patient):
    Survey.objects.create(
        patient=patient,
        user_friendly=3,
        real_time=2,
        proper_results=1,
        comment='=HYPERLINK("http://x")',
        recorded_by=nurse,
    )
    client.force_login(nurse)
    response = client.get(reverse("dashboard-surveys-csv"))
    assert response["Content-Type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(response.content.decode())))
    assert rows[0] == [
        "hospital_id",
        "patient",
        "recorded_at",
        "recorded_by",
        "user_friendly",
        "real_time",
        "proper_results",
        "comment",
    ]
    assert rows[1][0:2] == ["MRN-1001", "Margaret Ellis"]
    assert rows[1][4:7] == ["3", "2", "1"]
    assert rows[1][7].startswith("'=HYPERLINK")
