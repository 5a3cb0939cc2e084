"""A patient's report for a period, and the exports that leave RNA: CSV and FHIR R5."""

import csv
import datetime
import io
import json

import pytest
from django.urls import reverse
from fhir.resources.bundle import Bundle

from dashboard import alerts, reports
from dashboard.models import Alert, Survey
from robot.events import mood_of
from robot.models import Decision, Episode, Patient, Robot, Visit, Ward
from tests.cognition import START, stream

pytestmark = pytest.mark.django_db

PERIOD = {"from": "2026-12-01", "to": "2026-12-02"}


@pytest.fixture
def history(visit, nurse):
    """A calm minute on 1 December, a distress that called the nurses, and a calm day after."""
    stream(visit, 0, 10, face="calm")
    stream(visit, 10, 16, face="distressed")
    stream(visit, 86_400, 86_404, face="happy")
    alert = Alert.objects.get()
    Alert.objects.filter(pk=alert.pk).update(
        raised_at=START + datetime.timedelta(seconds=16),
        last_call_at=START + datetime.timedelta(seconds=16),
    )
    alerts.acknowledge(alert, nurse)
    Alert.objects.filter(pk=alert.pk).update(acknowledged_at=START + datetime.timedelta(seconds=61))
    alerts.resolve(Alert.objects.get(), nurse, "needed")
    Survey.objects.create(
        patient=visit.patient,
        user_friendly=3,
        real_time=1,
        proper_results=2,
        comment='=HYPERLINK("x") <script>alert(1)</script>',
        recorded_by=nurse,
        recorded_at=START + datetime.timedelta(hours=2),
    )
    return visit.patient


def _moods_by_day(patient) -> dict:
    counted: dict = {}
    for decision in Decision.objects.filter(patient=patient):
        key = (decision.ts.date(), mood_of(decision.perception.get("valence")))
        counted[key] = counted.get(key, 0) + 1
    return counted


def test_the_report_counts_each_days_emotion_states_as_the_ward_shows_them(history):
    period = reports.parse_period(PERIOD)
    report = reports.patient_report(history, period)
    expected = _moods_by_day(history)
    for mood, counts in report.mood_by_day.items():
        for day, count in zip(period.days, counts, strict=True):
            assert count == expected.get((day, mood), 0), (day, mood)
    assert report.decisions == Decision.objects.filter(patient=history).count() == 50 + 30 + 20
    assert report.mood_by_day["distressed"][0] > 0 and report.mood_by_day["content"][1] == 20
    assert report.actions["call_nurses"] > 0
    assert report.median_response_s == 45.0
    assert report.outcomes["the call was needed"] == 1
    assert [survey.real_time for survey in report.surveys] == [1]


def test_the_report_page_shows_alerts_response_times_and_the_export_links(client, nurse, history):
    client.force_login(nurse)
    page = client.get(reverse("dashboard-patient-report", args=[history.pk]), PERIOD)
    text = page.content.decode()
    assert page.status_code == 200
    assert "median time to acknowledge 45 s" in text
    assert "the call was needed: 1" in text
    assert f"?patient={history.pk}&amp;from=2026-12-01&amp;to=2026-12-02" in text
    # The survey comment is shown as text, never run.
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in text and "<script>alert(1)" not in text


def test_a_period_that_cannot_be_read_is_explained_and_the_last_week_shown(client, nurse, patient):
    client.force_login(nurse)
    page = client.get(
        reverse("dashboard-patient-report", args=[patient.pk]), {"from": "yesterday"}, follow=True
    )
    assert "“from” must be a date like 31 Dec 2026, not &#x27;yesterday&#x27;." in (
        page.content.decode()
    )
    assert page.context["report"].period.last_day - page.context["report"].period.first_day == (
        datetime.timedelta(days=6)
    )
    with pytest.raises(reports.PeriodError, match="starts after it ends"):
        reports.parse_period({"from": "2026-12-05", "to": "2026-12-01"})
    with pytest.raises(reports.PeriodError, match="at most 366 days"):
        reports.parse_period({"from": "2020-01-01", "to": "2026-12-01"})


def _body(response) -> bytes:
    """What the browser receives, streamed or not."""
    if response.streaming:
        return b"".join(response.streaming_content)
    return response.content


def _csv(response) -> list[dict]:
    assert response["Content-Type"] == "text/csv; charset=utf-8"
    return list(csv.DictReader(io.StringIO(_body(response).decode())))


def _another_wards_decision(baseline):
    ward = Ward.objects.create(name="Ward 9")
    robot = Robot.objects.create(name="R9", serial="D2-0009", ward=ward)
    other = Patient.objects.create(
        hospital_id="MRN-9", full_name="Other", date_of_birth="1950-01-01", ward=ward, room="9"
    )
    stream(Visit.objects.create(robot=robot, patient=other), 0, 1, face="calm")
    return other


def test_the_decisions_csv_holds_every_decision_of_the_nurses_wards_in_the_period(
    client, nurse, history, baseline
):
    other = _another_wards_decision(baseline)
    client.force_login(nurse)
    rows = _csv(client.get(reverse("dashboard-decisions-csv"), PERIOD))
    assert len(rows) == Decision.objects.filter(patient=history).count()
    assert {row["hospital_id"] for row in rows} == {history.hospital_id} != {other.hospital_id}
    first = Decision.objects.filter(patient=history).order_by("ts").first()
    assert rows[0]["decision"] == str(first.pk)
    assert rows[0]["ts"] == first.ts.isoformat()
    assert float(rows[0]["call"]) == pytest.approx(first.appraisal["call"], abs=1e-4)
    assert rows[0]["mood"] == mood_of(first.perception["valence"])
    calls = [row for row in rows if row["call_raised"] == "yes"]
    assert len(calls) == 1 and "call_nurses" in calls[0]["actions"]
    one_day = _csv(
        client.get(reverse("dashboard-decisions-csv"), {"from": "2026-12-02", "to": "2026-12-02"})
    )
    assert len(one_day) == 20


def test_the_alerts_csv_gives_response_times_and_quotes_formulas(client, nurse, history):
    Patient.objects.filter(pk=history.pk).update(full_name="=cmd|' /C calc'!A0")
    client.force_login(nurse)
    (row,) = _csv(client.get(reverse("dashboard-alerts-csv"), PERIOD))
    assert row["response_s"] == "45.0"
    assert row["outcome"] == "needed" and row["acknowledged_by"] == "nina"
    assert row["patient"] == "'=cmd|' /C calc'!A0"


def test_an_export_with_a_bad_filter_says_what_is_wrong(client, nurse, patient):
    client.force_login(nurse)
    response = client.get(reverse("dashboard-alerts-csv"), {"ward": "three"})
    assert response.status_code == 400
    assert _body(response).decode() == "“ward” must be a number, not 'three'."


def test_the_fhir_bundle_parses_back_with_every_episode_and_survey(client, nurse, history):
    client.force_login(nurse)
    response = client.get(reverse("dashboard-patient-fhir", args=[history.pk]), PERIOD)
    assert response["Content-Type"] == "application/fhir+json"
    assert response.streaming
    content = _body(response)
    bundle = Bundle.model_validate_json(content)
    resources = [entry.resource for entry in bundle.entry]
    by_url = {entry.fullUrl: entry.resource for entry in bundle.entry}
    observations = [r for r in resources if r.get_resource_type() == "Observation"]
    # The emotion state per episode, not per frame.
    episodes = list(Episode.objects.filter(patient=history).order_by("started_at"))
    assert len(observations) == len(episodes) < Decision.objects.filter(patient=history).count()
    reading, first = observations[0], episodes[0]
    assert (reading.effectivePeriod.start, reading.effectivePeriod.end) == (
        first.started_at,
        first.ended_at,
    )
    assert reading.valueCodeableConcept.text == first.mood
    components = {c.code.coding[0].code: c.valueQuantity.value for c in reading.component}
    assert float(components["valence-mean"]) == pytest.approx(first.valence_mean, abs=1e-6)
    assert int(components["frames"]) == first.frames
    assert by_url[reading.subject.reference].identifier[0].value == history.hospital_id
    assert by_url[reading.device.reference].serialNumber == "D2-0001"
    (answers,) = [r for r in resources if r.get_resource_type() == "QuestionnaireResponse"]
    rated = {item.linkId: item.answer[0] for item in answers.item}
    assert (rated["real_time"].valueCoding.code, rated["real_time"].valueCoding.display) == (
        "1",
        "poor",
    )
    assert rated["comment"].valueString.startswith("=HYPERLINK")
    assert json.loads(content)["type"] == "collection"


def test_nobody_exports_another_wards_patient(client, nurse, baseline):
    other = _another_wards_decision(baseline)
    client.force_login(nurse)
    assert client.get(reverse("dashboard-patient-fhir", args=[other.pk])).status_code == 404
    assert client.get(reverse("dashboard-patient-report", args=[other.pk])).status_code == 404
    assert _csv(client.get(reverse("dashboard-decisions-csv"), {"patient": other.pk})) == []


def test_an_export_streams_from_its_first_line_a_row_at_a_time(
    client, nurse, history, django_assert_max_num_queries
):
    client.force_login(nurse)
    response = client.get(reverse("dashboard-decisions-csv"), PERIOD)
    assert response.streaming
    chunks = iter(response.streaming_content)
    # The browser has the header before a single decision is read...
    with django_assert_max_num_queries(0):
        header = next(chunks).decode()
    assert header.startswith("decision,ts,")
    # ...then each decision as it is read, not the whole file at the end.
    rows = [chunk.decode() for chunk in chunks]
    assert len(rows) == Decision.objects.filter(patient=history).count() > 1
    assert all(row.count("\n") == 1 for row in rows)


def test_the_fhir_bundle_streams_its_envelope_first_then_an_entry_at_a_time(client, nurse, history):
    client.force_login(nurse)
    response = client.get(reverse("dashboard-patient-fhir", args=[history.pk]), PERIOD)
    assert response.streaming
    chunks = [chunk.decode() for chunk in response.streaming_content]
    assert chunks[0].startswith('{"resourceType": "Bundle"') and chunks[0].endswith("[")
    assert chunks[-1] == "]}"
    entries = chunks[1:-1]
    assert len(entries) == len(json.loads("".join(chunks))["entry"]) > 2
