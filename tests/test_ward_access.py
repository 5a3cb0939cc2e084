"""Nurses see only the wards they belong to; experts and admins see every ward.

A record of another ward is not found (404) on every page, export and socket, so a nurse
cannot read or act on patients she does not care for; escalation reaches the charge nurse,
or every ward when the ward has none.
"""

import datetime

import pytest
from django.contrib.auth import get_user_model
from django.urls import reverse
from django.utils import timezone

from dashboard import alerts
from dashboard.consumers import CLOSE_FORBIDDEN
from dashboard.models import Alert, Survey, WardMembership
from dashboard.roles import NURSE, assign_role
from robot.models import Patient, Robot, Visit, Ward
from tests.cognition import stream
from tests.sockets import browser_socket

pytestmark = pytest.mark.django_db


@pytest.fixture
def other_ward(db):
    return Ward.objects.create(name="Ward 5", description="Cardiology")


@pytest.fixture
def stranger(other_ward):
    """A patient of the other ward, with a robot, a decision, a survey and an alert."""
    robot = Robot.objects.create(name="R5", serial="D2-0005", ward=other_ward)
    return Patient.objects.create(
        hospital_id="MRN-5005",
        full_name="Walter Stranger",
        date_of_birth="1950-01-01",
        ward=other_ward,
        room="501",
        assigned_robot=robot,
        consent_to_recording=True,
    )


@pytest.fixture
def strangers_alert(stranger, robot, baseline):
    visit = Visit.objects.create(robot=stranger.assigned_robot, patient=stranger)
    stream(visit, 0, 6, face="distressed")
    Survey.objects.create(
        patient=stranger,
        user_friendly=3,
        real_time=2,
        proper_results=3,
        recorded_by=get_user_model().objects.create_user("other-nurse"),
    )
    return Alert.objects.get(patient=stranger)


def _pages_of(patient, alert):
    return [
        reverse("dashboard-ward", args=[patient.ward_id]),
        reverse("dashboard-patient", args=[patient.pk]),
        reverse("dashboard-patient-edit", args=[patient.pk]),
        reverse("dashboard-timeline", args=[patient.pk]),
        reverse("dashboard-survey-new", args=[patient.pk]),
        reverse("dashboard-robot", args=[patient.assigned_robot_id]),
        reverse("dashboard-recording", args=[patient.pk, alert.decision.observation.visit_id]),
        reverse("dashboard-frame", args=[alert.decision.observation_id]),
    ]


def test_a_nurse_does_not_find_another_wards_patient_anywhere(
    client, nurse, patient, stranger, strangers_alert
):
    client.force_login(nurse)
    for url in _pages_of(stranger, strangers_alert):
        assert client.get(url).status_code == 404, url
    for url in (
        reverse("dashboard-alert-ack", args=[strangers_alert.pk]),
        reverse("dashboard-missed-call", args=[stranger.pk]),
    ):
        assert client.post(url).status_code == 404, url
    strangers_alert.refresh_from_db()
    assert strangers_alert.state == "active"


def test_lists_and_exports_show_a_nurse_only_her_wards(
    client, nurse, ward, patient, stranger, strangers_alert
):
    client.force_login(nurse)
    wards = client.get(reverse("dashboard-wards")).content.decode()
    assert ward.name in wards and "Ward 5" not in wards
    patients = client.get(reverse("dashboard-patients")).content.decode()
    assert patient.full_name in patients and stranger.full_name not in patients
    robots = client.get(reverse("dashboard-robots")).content.decode()
    assert "R1" in robots and "R5" not in robots
    surveys = client.get(reverse("dashboard-surveys-csv")).content.decode()
    assert stranger.hospital_id not in surveys
    summary = client.get(reverse("dashboard-surveys")).content.decode()
    assert stranger.full_name not in summary


def test_an_expert_sees_every_ward(client, expert, patient, stranger, strangers_alert):
    client.force_login(expert)
    assert client.get(reverse("dashboard-ward", args=[stranger.ward_id])).status_code == 200
    assert client.get(reverse("dashboard-patient", args=[stranger.pk])).status_code == 200
    patients = client.get(reverse("dashboard-patients")).content.decode()
    assert patient.full_name in patients and stranger.full_name in patients


def test_a_nurse_cannot_admit_a_patient_to_a_ward_she_does_not_belong_to(client, nurse, other_ward):
    client.force_login(nurse)
    response = client.post(
        reverse("dashboard-patient-new"),
        {
            "hospital_id": "MRN-7",
            "full_name": "New Patient",
            "date_of_birth": "1960-01-01",
            "ward": other_ward.pk,
            "room": "7",
        },
    )
    assert response.status_code == 200
    assert "Select a valid choice" in response.context["form"].errors["ward"][0]
    assert not Patient.objects.filter(hospital_id="MRN-7").exists()


@pytest.mark.django_db(transaction=True)
async def test_the_ward_socket_refuses_a_nurse_of_another_ward(nurse, other_ward):
    socket = await browser_socket(f"/ws/wards/{other_ward.pk}/", nurse)
    connected, code = await socket.connect()
    assert not connected and code == CLOSE_FORBIDDEN


def _overdue(settings):
    return timezone.now() + datetime.timedelta(seconds=settings.ALERT_ESCALATE_AFTER_S + 1)


def test_an_unanswered_alert_escalates_to_the_wards_charge_nurse(settings, visit, nurse):
    nurse.first_name, nurse.last_name = "Nina", "Hart"
    nurse.save()
    WardMembership.objects.filter(user=nurse).update(is_charge_nurse=True)
    stream(visit, 0, 6, face="distressed")
    assert alerts.escalate_overdue(now=_overdue(settings)) == 1
    alert = Alert.objects.get()
    assert alert.escalated_to == "charge nurse Nina Hart"


def test_without_a_charge_nurse_it_escalates_to_every_ward_and_any_nurse_may_answer(
    client, settings, nurse, patient, stranger, strangers_alert
):
    assert alerts.escalate_overdue(now=_overdue(settings)) == 1
    strangers_alert.refresh_from_db()
    assert strangers_alert.escalated_to == alerts.ALL_WARDS
    client.force_login(nurse)
    # Shown on her own ward's page, with the ward it comes from.
    page = client.get(reverse("dashboard-ward", args=[patient.ward_id])).content.decode()
    assert "Walter Stranger" in page and "501, Ward 5" in page
    assert "escalated to all wards" in page
    response = client.post(reverse("dashboard-alert-ack", args=[strangers_alert.pk]), follow=True)
    assert b"You acknowledged the alert for Walter Stranger." in response.content


@pytest.mark.django_db(transaction=True)
async def test_the_charge_nurse_hears_the_escalation_on_whichever_ward_she_watches(
    settings, visit, nurse
):
    from channels.db import database_sync_to_async

    @database_sync_to_async
    def charge_nurse_also_on_another_ward():
        WardMembership.objects.filter(user=nurse).update(is_charge_nurse=True)
        elsewhere = Ward.objects.create(name="Ward 7")
        WardMembership.objects.create(user=nurse, ward=elsewhere)
        colleague = get_user_model().objects.create_user("colleague")
        assign_role(colleague, NURSE)
        WardMembership.objects.create(user=colleague, ward=elsewhere)
        return elsewhere, colleague

    elsewhere, colleague = await charge_nurse_also_on_another_ward()
    hers = await browser_socket(f"/ws/wards/{elsewhere.pk}/", nurse)
    theirs = await browser_socket(f"/ws/wards/{elsewhere.pk}/", colleague)
    assert (await hers.connect())[0] and (await theirs.connect())[0]
    await database_sync_to_async(stream)(visit, 0, 6, face="distressed")
    escalated = await database_sync_to_async(alerts.escalate_overdue)(now=_overdue(settings))
    assert escalated == 1
    kinds = []
    while not await hers.receive_nothing(timeout=0.3):
        message = await hers.receive_json_from()
        kinds.append(message["kind"])
    assert kinds == ["alert.escalated"]
    assert message["data"]["escalated_to"] == "charge nurse nina"
    assert await theirs.receive_nothing(timeout=0.3)
    await hers.disconnect()
    await theirs.disconnect()


def test_a_patient_name_with_markup_is_shown_as_text_on_every_page(client, nurse, visit):
    patient = visit.patient
    patient.full_name = '<script>alert("x")</script> Ellis'
    patient.clinical_notes = "<b>bold</b>"
    patient.save()
    stream(visit, 0, 6, face="distressed")
    client.force_login(nurse)
    pages = [
        reverse("dashboard-ward", args=[patient.ward_id]),
        reverse("dashboard-patients"),
        reverse("dashboard-patient", args=[patient.pk]),
        reverse("dashboard-patient-report", args=[patient.pk]) + "?from=2026-12-01",
    ]
    for url in pages:
        text = client.get(url).content.decode()
        assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt; Ellis" in text, url
        assert '<script>alert("x")' not in text and "<b>bold</b>" not in text, url
