"""Alerts: one per patient, pushed to the ward, answered by nurses, escalated once if not."""

import datetime

import pytest
from django.urls import reverse
from django.utils import timezone

from dashboard import alerts
from dashboard.models import Alert, WardMembership
from robot.models import WeightChange
from tests.cognition import stream
from tests.sockets import browser_socket

pytestmark = pytest.mark.django_db


def distress(visit, start=0.0, seconds=6.0):
    return stream(visit, start, start + seconds, face="distressed")


def test_a_persisting_distress_raises_one_high_priority_alert_with_its_reason(visit):
    decisions = distress(visit)
    alert = Alert.objects.get()
    assert alert.state == "active" and alert.priority == "high"
    assert alert.patient == visit.patient and alert.room == visit.patient.room
    assert alert.decision == next(d for d in decisions if d.call_raised)
    assert alert.reason == "Distressed for 2 s (face strongly negative)"


def test_a_new_call_while_the_alert_is_open_updates_it_instead_of_adding_one(visit):
    distress(visit)
    stream(visit, 6, 26, face="calm")
    distress(visit, start=26)
    alert = Alert.objects.get()
    assert alert.calls == 2


def calm_until_the_call_stops(visit, start: float):
    decisions = stream(visit, start, start + 20, face="calm")
    assert "call_nurses" not in decisions[-1].actions
    return start + 20


def test_a_call_while_acknowledged_folds_in_visibly_before_its_re_alert_time(
    visit, nurse, settings
):
    settings.ALERT_REALERT_AFTER_S = 120
    distress(visit)
    alert = alerts.acknowledge(Alert.objects.get(), nurse)
    distress(visit, start=calm_until_the_call_stops(visit, 6))
    alert.refresh_from_db()
    assert (alert.state, alert.calls, alert.calls_since_acknowledged) == ("acknowledged", 2, 1)
    assert alerts.status(alert) == "acknowledged · still calling (1 call since) · 2 calls"
    assert alerts.sweep()["realerted"] == 0


def test_an_acknowledged_patient_still_calling_past_the_re_alert_time_is_announced_again(
    visit, nurse, settings
):
    settings.ALERT_REALERT_AFTER_S = 1
    settings.ALERT_ESCALATE_AFTER_S = 120
    distress(visit)
    alert = alerts.acknowledge(Alert.objects.get(), nurse)
    still = distress(visit, start=6)
    assert "call_nurses" in still[-1].actions and not any(d.call_raised for d in still)
    assert alerts.sweep(now=alert.realert_at - datetime.timedelta(seconds=0.5))["realerted"] == 0
    assert alerts.sweep(now=alert.realert_at)["realerted"] == 1
    assert alerts.sweep(now=alert.realert_at)["realerted"] == 0
    realerted = Alert.objects.get()
    assert (realerted.state, realerted.realerts, realerted.realert_at) == ("active", 1, None)
    assert alerts.status(realerted).startswith("active · re-alerted: still calling")
    # Unanswered again, it escalates again.
    assert realerted.escalate_at == alert.realert_at + datetime.timedelta(seconds=120)
    assert alerts.sweep(now=realerted.escalate_at)["escalated"] == 1
    nurse_again = alerts.acknowledge(realerted, nurse)
    assert nurse_again.state == "acknowledged"
    # (In time order; the sweeps' times are simulated, so compare the lines as a set.)
    assert sorted(line.split(" ", 1)[1] for line in alerts.history(nurse_again)) == sorted(
        [
            "raised",
            "acknowledged by nina",
            "re-alerted: still calling 1 s after it was acknowledged",
            "escalated: to all wards",
            "acknowledged by nina",
        ]
    )


def test_an_acknowledged_patient_who_settled_is_not_re_alerted_but_a_relapse_is_at_once(
    visit, nurse, settings
):
    settings.ALERT_REALERT_AFTER_S = 1
    distress(visit)
    alert = alerts.acknowledge(Alert.objects.get(), nurse)
    relapse_at = calm_until_the_call_stops(visit, 6)
    assert alerts.sweep(now=alert.realert_at)["realerted"] == 0
    alert.refresh_from_db()
    assert (alert.state, alert.realert_at) == ("acknowledged", None)
    distress(visit, start=relapse_at)
    alert.refresh_from_db()
    assert (alert.state, alert.realerts, alert.calls) == ("active", 1, 2)
    assert alerts.history(alert)[-1].endswith("re-alerted: called again after it was acknowledged")


@pytest.mark.django_db(transaction=True)
async def test_a_re_alert_is_announced_on_the_ward_socket(visit, nurse, settings):
    from channels.db import database_sync_to_async

    settings.ALERT_REALERT_AFTER_S = 1
    here = await browser_socket(f"/ws/wards/{visit.patient.ward_id}/", nurse)
    assert (await here.connect())[0]

    @database_sync_to_async
    def acknowledged_and_still_calling():
        distress(visit)
        alert = alerts.acknowledge(Alert.objects.get(), nurse)
        distress(visit, start=6)
        return alert

    alert = await acknowledged_and_still_calling()
    while not await here.receive_nothing(timeout=0.3):
        await here.receive_json_from()
    assert (await database_sync_to_async(alerts.sweep)(now=alert.realert_at))["realerted"] == 1
    message = await here.receive_json_from(timeout=2)
    assert message["kind"] == "alert.realerted"
    assert message["data"]["state"] == "active" and message["data"]["realerts"] == 1
    assert message["data"]["status"].startswith("active · re-alerted: still calling")
    await here.disconnect()


def test_after_resolution_a_new_call_opens_a_new_alert(visit, nurse):
    distress(visit)
    alerts.resolve(Alert.objects.get(), nurse, "needed")
    stream(visit, 6, 26, face="calm")
    distress(visit, start=26)
    assert Alert.objects.count() == 2
    assert Alert.objects.filter(state="active").count() == 1


def test_a_nurse_acknowledges_then_resolves_and_the_weights_learn(client, visit, nurse):
    distress(visit)
    alert = Alert.objects.get()
    client.force_login(nurse)
    response = client.post(reverse("dashboard-alert-ack", args=[alert.pk]), follow=True)
    assert b"You acknowledged the alert for Margaret Ellis." in response.content
    alert.refresh_from_db()
    assert (alert.state, alert.acknowledged_by) == ("acknowledged", nurse)
    client.post(reverse("dashboard-alert-resolve", args=[alert.pk]), {"outcome": "false_alarm"})
    alert.refresh_from_db()
    assert (alert.state, alert.outcome, alert.resolved_by) == ("resolved", "false_alarm", nurse)
    change = WeightChange.objects.get()
    assert "answer “false alarm”" in change.reason and change.changed_by == nurse


def test_answering_an_alert_twice_says_why_it_cannot(client, visit, nurse):
    distress(visit)
    alert = Alert.objects.get()
    client.force_login(nurse)
    client.post(reverse("dashboard-alert-ack", args=[alert.pk]))
    response = client.post(reverse("dashboard-alert-ack", args=[alert.pk]), follow=True)
    assert b"This alert is already acknowledged." in response.content
    response = client.post(reverse("dashboard-alert-resolve", args=[alert.pk]), {}, follow=True)
    assert b"Say whether the call was needed or a false alarm." in response.content
    assert Alert.objects.get().state == "acknowledged"


def test_experts_see_alerts_but_do_not_answer_them(client, visit, expert):
    distress(visit)
    alert = Alert.objects.get()
    client.force_login(expert)
    page = client.get(reverse("dashboard-ward", args=[visit.patient.ward_id])).content.decode()
    assert "Margaret Ellis" in page and "Acknowledge" not in page
    assert client.post(reverse("dashboard-alert-ack", args=[alert.pk])).status_code == 403


def test_a_nurse_reports_a_missed_call_and_the_weights_move_toward_calling(client, visit, nurse):
    stream(visit, 0, 3, face="calm")
    client.force_login(nurse)
    response = client.post(reverse("dashboard-missed-call", args=[visit.patient.pk]), follow=True)
    assert b"Recorded a missed call for Margaret Ellis" in response.content
    missed = Alert.objects.get()
    assert (missed.state, missed.outcome) == ("resolved", "missed")
    assert "answer “a missed call”" in WeightChange.objects.get().reason


def test_an_unanswered_alert_escalates_once_when_its_time_is_up(visit, settings):
    settings.ALERT_ESCALATE_AFTER_S = 120
    distress(visit)
    alert = Alert.objects.get()
    soon = alert.raised_at + datetime.timedelta(seconds=60)
    later = alert.raised_at + datetime.timedelta(seconds=121)
    assert alerts.escalate(alert.pk, now=soon) is False
    assert alerts.escalate(alert.pk, now=later) is True
    assert alerts.escalate(alert.pk, now=later) is False
    assert alerts.escalate_overdue(now=later) == 0
    alert.refresh_from_db()
    assert alert.escalated_at == later


def test_an_acknowledged_alert_never_escalates(visit, nurse):
    distress(visit)
    alert = alerts.acknowledge(Alert.objects.get(), nurse)
    assert alerts.escalate_overdue(now=timezone.now() + datetime.timedelta(hours=1)) == 0
    alert.refresh_from_db()
    assert alert.escalated_at is None


def test_the_escalation_fires_from_its_due_time_exactly_once_however_often_the_sweep_runs(
    visit, settings
):
    settings.ALERT_ESCALATE_AFTER_S = 120
    distress(visit)
    alert = Alert.objects.get()
    assert alert.escalate_at == alert.raised_at + datetime.timedelta(seconds=120)
    just_before = alert.escalate_at - datetime.timedelta(seconds=1)
    assert alerts.sweep(now=just_before)["escalated"] == 0
    assert alerts.sweep(now=alert.escalate_at)["escalated"] == 1
    assert alerts.sweep(now=alert.escalate_at)["escalated"] == 0
    alert.refresh_from_db()
    assert (alert.escalated_at, alert.escalate_at) == (alert.escalated_at, None)
    assert alert.escalated_at == alert.raised_at + datetime.timedelta(seconds=120)


@pytest.mark.django_db(transaction=True)
async def test_the_alert_reaches_every_nurse_on_the_ward_and_no_other_ward(visit, nurse):
    from channels.db import database_sync_to_async

    from robot.models import Ward

    other_ward = await database_sync_to_async(Ward.objects.create)(name="Ward 5")
    await database_sync_to_async(WardMembership.objects.create)(user=nurse, ward=other_ward)
    here = await browser_socket(f"/ws/wards/{visit.patient.ward_id}/", nurse)
    elsewhere = await browser_socket(f"/ws/wards/{other_ward.pk}/", nurse)
    assert (await here.connect())[0] and (await elsewhere.connect())[0]
    await database_sync_to_async(distress)(visit)
    kinds = []
    while not await here.receive_nothing(timeout=0.3):
        kinds.append((await here.receive_json_from())["kind"])
    assert "alert.raised" in kinds and "decision" in kinds
    assert await elsewhere.receive_nothing(timeout=0.3)
    await here.disconnect()
    await elsewhere.disconnect()


@pytest.mark.django_db(transaction=True)
async def test_in_process_the_servers_own_sweep_escalates_and_the_ward_hears_it_once(
    settings, visit, nurse, monkeypatch
):
    import asyncio

    from celery import current_app
    from channels.db import database_sync_to_async

    from robot import task_queue

    settings.TASKS_IN_PROCESS = True
    settings.ALERT_ESCALATE_AFTER_S = 0.3
    sweep = {**current_app.conf.beat_schedule["sweep-alerts"], "schedule": 0.2}
    monkeypatch.setitem(current_app.conf.beat_schedule, "sweep-alerts", sweep)
    here = await browser_socket(f"/ws/wards/{visit.patient.ward_id}/", nurse)
    assert (await here.connect())[0]
    await database_sync_to_async(distress)(visit)
    task_queue.bind_server_loop(asyncio.get_running_loop())
    kinds = []
    while not await here.receive_nothing(timeout=1.0):
        kinds.append((await here.receive_json_from())["kind"])
    assert kinds.count("alert.escalated") == 1
    alert = await database_sync_to_async(Alert.objects.get)()
    assert alert.escalated_at is not None and alert.escalate_at is None
    await here.disconnect()
    task_queue.bind_server_loop(None)
