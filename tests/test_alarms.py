"""Alarms latch: every page that includes the alarm component announces each unanswered alert,
however long after the call it was opened, until a nurse acknowledges it; high and medium
priority read and look different; every alert says who answered it and when."""

import re

import pytest
from django.urls import reverse
from django.utils import timezone

from dashboard import alerts
from dashboard.models import Alert, WardMembership
from robot.models import Patient, Robot, Visit, Ward
from tests.cognition import stream

pytestmark = pytest.mark.django_db


def distress(visit, start=0.0):
    return stream(visit, start, start + 6, face="distressed")


def silent_looking_down(visit):
    """A calm face, a quiet voice and the head down, long enough for the appraisal to call."""
    return stream(visit, 0, 16, face="calm", sound=36, head=26)


@pytest.fixture
def second_visit(visit):
    patient = Patient.objects.create(
        hospital_id="MRN-1002",
        full_name="Tom Reid",
        date_of_birth="1938-07-02",
        ward=visit.patient.ward,
        room="14",
    )
    return Visit.objects.create(robot=visit.robot, patient=patient)


def banner(page: str) -> str:
    """The alarm banner of a page, as served."""
    match = re.search(r'<div id="banner" class="alarm-banner"[^>]*>.*?</ul>', page, re.S)
    assert match, "the page has no alarm banner"
    return match.group(0)


def text(html: str) -> str:
    return " ".join(re.sub(r"<[^>]+>", " ", html).split())


def ward_page(client, visit) -> str:
    return client.get(reverse("dashboard-ward", args=[visit.patient.ward_id])).content.decode()


def test_a_ward_page_opened_after_the_call_announces_the_unanswered_alert(client, nurse, visit):
    distress(visit)
    client.force_login(nurse)
    page = ward_page(client, visit)
    shown = banner(page)
    assert " hidden" not in shown.split(">", 1)[0]
    assert "Call from Margaret Ellis, room 12: Distressed for 2 s (face strongly negative)" in (
        text(shown)
    )
    assert "dashboard/alarms.js" in page
    # The ward page lists the alerts with their answers: its banner has no second button.
    assert "Acknowledge" not in shown


def test_once_acknowledged_the_alarm_is_no_longer_announced_but_the_alert_stays_listed(
    client, nurse, visit
):
    distress(visit)
    alerts.acknowledge(Alert.objects.get(), nurse)
    client.force_login(nurse)
    page = ward_page(client, visit)
    assert banner(page).startswith('<div id="banner" class="alarm-banner" role="alert" hidden>')
    assert "Call from" not in text(banner(page))
    listed = text(page.split('id="alerts"', 1)[1])
    assert "Margaret Ellis" in listed and "acknowledged by nina" in listed


def test_the_patient_page_announces_it_too_and_acknowledging_there_comes_back_there(
    client, nurse, visit
):
    distress(visit)
    client.force_login(nurse)
    url = visit.patient.get_absolute_url()
    shown = banner(client.get(url).content.decode())
    assert "Call from Margaret Ellis, room 12" in text(shown)
    assert f'name="next" value="{url}"' in shown
    alert = Alert.objects.get()
    response = client.post(reverse("dashboard-alert-ack", args=[alert.pk]), {"next": url})
    assert response["Location"] == url
    assert Alert.objects.get().state == "acknowledged"


def test_an_answer_never_redirects_off_the_site(client, nurse, visit):
    distress(visit)
    client.force_login(nurse)
    alert = Alert.objects.get()
    response = client.post(
        reverse("dashboard-alert-ack", args=[alert.pk]), {"next": "https://elsewhere.example/"}
    )
    assert response["Location"] == reverse("dashboard-ward", args=[alert.ward_id])


def test_the_alarm_list_refreshes_from_the_server_for_the_wards_own_nurses_only(
    client, nurse, visit
):
    distress(visit)
    client.force_login(nurse)
    url = reverse("dashboard-ward-alarms", args=[visit.patient.ward_id])
    response = client.get(url, {"next": visit.patient.get_absolute_url()})
    assert response["Cache-Control"].startswith("max-age=0")
    listed = response.content.decode()
    assert 'data-count="1"' in listed and "Call from Margaret Ellis" in text(listed)
    assert f'value="{visit.patient.get_absolute_url()}"' in listed
    elsewhere = Ward.objects.create(name="Ward 9")
    assert client.get(reverse("dashboard-ward-alarms", args=[elsewhere.pk])).status_code == 404


def test_high_and_medium_priority_read_differently_not_by_colour_alone(
    client, nurse, visit, second_visit
):
    silent_looking_down(second_visit)
    distress(visit)
    assert {a.patient.full_name: a.priority for a in Alert.objects.all()} == {
        "Margaret Ellis": "high",
        "Tom Reid": "medium",
    }
    client.force_login(nurse)
    page = ward_page(client, visit)
    shown = banner(page)
    high, medium = shown.index("alarm-high"), shown.index("alarm-medium")
    assert high < medium, "high priority is announced first"
    words = text(shown)
    assert "!!! High priority Call from Margaret Ellis" in words
    assert "!! Medium priority Call from Tom Reid" in words
    listed = text(page.split('id="alerts"', 1)[1])
    assert "!!! High priority" in listed and "!! Medium priority" in listed


def test_every_alert_says_who_acknowledged_and_resolved_it_and_when(client, nurse, visit):
    nurse.first_name, nurse.last_name = "Nina", "Hart"
    nurse.save()
    distress(visit)
    alert = alerts.acknowledge(Alert.objects.get(), nurse)
    acknowledged = timezone.localtime(alert.acknowledged_at).strftime("%H:%M:%S")
    client.force_login(nurse)
    assert f"{acknowledged} acknowledged by Nina Hart" in text(ward_page(client, visit))
    alert = alerts.resolve(alert, nurse, "needed")
    resolved = timezone.localtime(alert.resolved_at).strftime("%H:%M:%S")
    report = text(
        client.get(reverse("dashboard-patient-report", args=[visit.patient.pk])).content.decode()
    )
    assert f"{resolved} resolved by Nina Hart: the call was needed" in report
    assert f"Nina Hart, {resolved}" in report


def test_an_escalation_to_the_charge_nurse_is_announced_on_whichever_ward_page_she_opens(
    client, nurse, visit, settings
):
    WardMembership.objects.filter(user=nurse).update(is_charge_nurse=True)
    elsewhere = Ward.objects.create(name="Ward 7")
    Robot.objects.create(name="R7", serial="D2-0007", ward=elsewhere)
    WardMembership.objects.create(user=nurse, ward=elsewhere)
    distress(visit)
    alert = Alert.objects.get()
    assert alerts.escalate(alert.pk, now=alert.escalate_at)
    client.force_login(nurse)
    page = client.get(reverse("dashboard-ward", args=[elsewhere.pk])).content.decode()
    assert "Call from Margaret Ellis, room 12, Ward 3" in text(banner(page))
    assert "escalated to charge nurse nina" in text(banner(page))
