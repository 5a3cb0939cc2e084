"""The alert workflow: raised by the robot's call, answered by nurses, escalated when nobody does.

A call for a patient who already has an open alert updates that alert instead of adding one,
so a nurse sees one alert per patient however often the robot calls. An alert nobody has
acknowledged within ``ALERT_ESCALATE_AFTER_S`` escalates, once, to the ward's charge nurse
or, with none, to every ward: a locked, conditional read in the database decides, so a
delayed task and the periodic sweep can both try without a double.
"""

import datetime

from django.conf import settings
from django.db import transaction
from django.db.models import Q
from django.utils import timezone

from dashboard.access import wards_of
from dashboard.models import Alert, WardMembership
from dashboard.workbench.weights import learn_from_answer
from robot import events
from robot.knowledge.rule_bases import rule_texts
from robot.models import Decision, Ward
from robot.task_queue import enqueue_later

# High: the rules themselves call clearly (a distressed face); medium: the call comes from a
# state that persisted (a silent patient looking down), which the rules alone leave at 0.5.
HIGH_PRIORITY_RULES_AT = 0.7


class AlertError(ValueError):
    """An answer that does not fit the alert's state; the message says why."""


def reason_for(decision: Decision) -> str:
    """Why the robot called, in words, from the rules that fired for calling."""
    texts = rule_texts(decision.rule_base_id)
    because = "; ".join(
        f"{texts[r['rule'] - 1].split(' THEN ')[0].removeprefix('IF ')} ({r['strength']:.2f})"
        for r in decision.reasons.get("call", [])[:2]
        if 0 < r["rule"] <= len(texts)
    )
    valence = decision.perception.get("valence")
    felt = "emotion not read" if valence is None else f"emotion {valence:+.2f}"
    return f"The robot called the nurses: {because or 'its appraisal over time'} ({felt})."


def payload(alert: Alert) -> dict:
    return {
        "alert": alert.pk,
        "patient": alert.patient_id,
        "patient_name": alert.patient.full_name,
        "room": alert.room,
        "priority": alert.priority,
        "state": alert.state,
        "reason": alert.reason,
        "calls": alert.calls,
        "raised_at": alert.raised_at.isoformat(),
        "escalated": alert.escalated_at is not None,
        "escalated_to": alert.escalated_to,
        "ward": alert.ward_id,
        "ward_name": alert.ward.name,
    }


def _announce(alert: Alert, kind: str) -> None:
    data = payload(alert)
    transaction.on_commit(lambda: events.notify_ward(alert.ward_id, kind, data))


def raise_for_decision(decision: Decision) -> Alert:
    """Open an alert for the decision's call, or fold the call into the patient's open one."""
    patient = decision.patient
    priority = (
        Alert.Priority.HIGH
        if decision.proposals["fkbs"]["call"] >= HIGH_PRIORITY_RULES_AT
        else Alert.Priority.MEDIUM
    )
    now = timezone.now()
    alert = (
        Alert.objects.select_for_update()
        .filter(patient=patient)
        .exclude(state=Alert.State.RESOLVED)
        .first()
    )
    if alert is None:
        alert = Alert.objects.create(
            patient=patient,
            ward_id=patient.ward_id,
            room=patient.room,
            decision=decision,
            priority=priority,
            reason=reason_for(decision),
            raised_at=now,
            last_call_at=now,
        )
        _announce(alert, "alert.raised")
        transaction.on_commit(lambda: _schedule_escalation(alert.pk))
        return alert
    alert.calls += 1
    alert.decision = decision
    alert.last_call_at = now
    alert.reason = reason_for(decision)
    if priority == Alert.Priority.HIGH:
        alert.priority = priority
    alert.save(update_fields=["calls", "decision", "last_call_at", "reason", "priority"])
    _announce(alert, "alert.updated")
    return alert


def _schedule_escalation(alert_id: int) -> None:
    # Imported here: the task module imports this one.
    from dashboard.tasks import escalate_alert

    enqueue_later(escalate_alert, settings.ALERT_ESCALATE_AFTER_S, alert_id)


@transaction.atomic
def acknowledge(alert: Alert, nurse) -> Alert:
    alert = Alert.objects.select_for_update().get(pk=alert.pk)
    if alert.state != Alert.State.ACTIVE:
        raise AlertError(f"This alert is already {alert.state}.")
    alert.state = Alert.State.ACKNOWLEDGED
    alert.acknowledged_by, alert.acknowledged_at = nurse, timezone.now()
    alert.save(update_fields=["state", "acknowledged_by", "acknowledged_at"])
    _announce(alert, "alert.acknowledged")
    return alert


@transaction.atomic
def resolve(alert: Alert, nurse, outcome: str) -> Alert:
    """Close the alert with the nurse's verdict, which the robot's weights learn from."""
    if outcome not in (Alert.Outcome.NEEDED, Alert.Outcome.FALSE_ALARM):
        raise AlertError("Say whether the call was needed or a false alarm.")
    alert = Alert.objects.select_for_update().get(pk=alert.pk)
    if alert.state == Alert.State.RESOLVED:
        raise AlertError("This alert is already resolved.")
    now = timezone.now()
    if alert.acknowledged_at is None:
        alert.acknowledged_by, alert.acknowledged_at = nurse, now
    alert.state, alert.outcome = Alert.State.RESOLVED, outcome
    alert.resolved_by, alert.resolved_at = nurse, now
    alert.save()
    if alert.decision is not None:
        learn_from_answer(alert.decision, outcome, nurse)
    _announce(alert, "alert.resolved")
    return alert


@transaction.atomic
def report_missed_call(patient, nurse, at: datetime.datetime | None = None) -> Alert:
    """A nurse found the patient needed help the robot did not call for."""
    at = at or timezone.now()
    decision = Decision.objects.filter(patient=patient, ts__lte=at).order_by("-ts").first()
    alert = Alert.objects.create(
        patient=patient,
        ward_id=patient.ward_id,
        room=patient.room,
        decision=decision,
        priority=Alert.Priority.HIGH,
        state=Alert.State.RESOLVED,
        outcome=Alert.Outcome.MISSED,
        reason=f"Reported by {nurse.get_full_name() or nurse.username}: the robot did not call.",
        raised_at=at,
        last_call_at=at,
        acknowledged_by=nurse,
        acknowledged_at=at,
        resolved_by=nurse,
        resolved_at=timezone.now(),
    )
    if decision is not None:
        learn_from_answer(decision, Alert.Outcome.MISSED, nurse)
    return alert


ALL_WARDS = "all wards"


def escalation_target(ward_id: int) -> tuple[str, list[int], list[int]]:
    """Whom an unanswered alert reaches: the ward's charge nurse, else every ward.

    Returns the words shown on the alert, the people and the wards to notify.
    """
    charge = (
        WardMembership.objects.filter(ward_id=ward_id, is_charge_nurse=True, user__is_active=True)
        .select_related("user")
        .first()
    )
    if charge is not None:
        name = charge.user.get_full_name() or charge.user.username
        return f"charge nurse {name}", [charge.user_id], [ward_id]
    # No charge nurse on duty: every ward hears of it, someone free elsewhere can go.
    return ALL_WARDS, [], list(Ward.objects.values_list("pk", flat=True))


def escalate(alert_id: int, now: datetime.datetime | None = None) -> bool:
    """Escalate the alert if nobody acknowledged it in time; True only for the one call that did."""
    now = now or timezone.now()
    overdue = now - datetime.timedelta(seconds=settings.ALERT_ESCALATE_AFTER_S)
    with transaction.atomic():
        alert = (
            Alert.objects.select_for_update()
            .filter(
                pk=alert_id,
                state=Alert.State.ACTIVE,
                escalated_at__isnull=True,
                raised_at__lte=overdue,
            )
            .first()
        )
        if alert is None:
            return False
        alert.escalated_to, people, ward_ids = escalation_target(alert.ward_id)
        alert.escalated_at = now
        alert.save(update_fields=["escalated_at", "escalated_to"])
        data = payload(alert)
        transaction.on_commit(lambda: _tell_escalation(data, people, ward_ids))
    return True


def _tell_escalation(data: dict, people: list[int], ward_ids: list[int]) -> None:
    for ward_id in ward_ids:
        events.notify_ward(ward_id, "alert.escalated", data)
    for user_id in people:
        events.notify_person(user_id, "alert.escalated", data)


def answerable_by(user):
    """The alerts a person may answer: their wards', and any escalated to every ward."""
    return Alert.objects.filter(Q(ward__in=wards_of(user)) | Q(escalated_to=ALL_WARDS))


def escalate_overdue(now: datetime.datetime | None = None) -> int:
    """The sweep: escalate every overdue active alert (after a restart, a lost timer...)."""
    now = now or timezone.now()
    overdue = now - datetime.timedelta(seconds=settings.ALERT_ESCALATE_AFTER_S)
    candidates = Alert.objects.filter(
        state=Alert.State.ACTIVE, escalated_at__isnull=True, raised_at__lte=overdue
    ).values_list("pk", flat=True)
    return sum(escalate(alert_id, now) for alert_id in list(candidates))


def open_alerts(ward_id: int):
    """The ward's open alerts, and those of other wards escalated to every ward."""
    return (
        Alert.objects.filter(Q(ward_id=ward_id) | Q(escalated_to=ALL_WARDS))
        .exclude(state=Alert.State.RESOLVED)
        .select_related("patient", "ward")
    )
