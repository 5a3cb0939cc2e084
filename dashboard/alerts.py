"""The alert workflow: raised by the robot's call, answered by nurses, escalated when nobody does.

A call for a patient who already has an open alert updates that alert instead of adding one,
so a nurse sees one alert per patient however often the robot calls. An alert nobody has
acknowledged by its due time (``escalate_at``: ``ALERT_ESCALATE_AFTER_S`` after it was raised)
escalates, once, to the ward's charge nurse or, with none, to every ward. The due time lives in
the database and the periodic sweep fires it; no worker holds a countdown that a broker restart
or a dead worker could lose. A locked, conditional read decides, so sweeps running side by side
(two beats, a late one) escalate it once.
"""

import datetime

from django.conf import settings
from django.db import transaction
from django.db.models import Q
from django.utils import timezone

from dashboard.access import wards_of
from dashboard.models import Alert, WardMembership
from robot import events
from robot.cognition.learning import learn_from_feedback
from robot.models import Decision, Ward

# High: the rules themselves call clearly (a distressed face); medium: the call comes from a
# state that persisted (a silent patient looking down), which the rules alone leave at 0.5.
HIGH_PRIORITY_RULES_AT = 0.7


class AlertError(ValueError):
    """An answer that does not fit the alert's state; the message says why."""


def reason_for(decision: Decision) -> str:
    """Why the robot called, in words, from the rules that fired for calling."""
    calling = sorted(
        (
            r
            for r in decision.rule_strengths
            if r["strength"] > 0 and "nurse_call IS yes" in r["text"]
        ),
        key=lambda r: -r["strength"],
    )
    because = "; ".join(
        f"{r['text'].split(' THEN ')[0].removeprefix('IF ')} ({r['strength']:.2f})"
        for r in calling[:2]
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
            escalate_at=now + datetime.timedelta(seconds=settings.ALERT_ESCALATE_AFTER_S),
        )
        _announce(alert, "alert.raised")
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


@transaction.atomic
def acknowledge(alert: Alert, nurse) -> Alert:
    alert = Alert.objects.select_for_update().get(pk=alert.pk)
    if alert.state != Alert.State.ACTIVE:
        raise AlertError(f"This alert is already {alert.state}.")
    alert.state = Alert.State.ACKNOWLEDGED
    alert.acknowledged_by, alert.acknowledged_at = nurse, timezone.now()
    alert.escalate_at = None
    alert.save(update_fields=["state", "acknowledged_by", "acknowledged_at", "escalate_at"])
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
    alert.escalate_at = None
    alert.save()
    if alert.decision is not None:
        learn_from_feedback(alert.decision, outcome, nurse)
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
        learn_from_feedback(decision, Alert.Outcome.MISSED, nurse)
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
    """Escalate the alert if its due time has come unanswered; True only for the one call that
    did (the due time is cleared in the same transaction)."""
    now = now or timezone.now()
    with transaction.atomic():
        alert = (
            Alert.objects.select_for_update()
            .filter(pk=alert_id, state=Alert.State.ACTIVE, escalate_at__lte=now)
            .first()
        )
        if alert is None:
            return False
        alert.escalated_to, people, ward_ids = escalation_target(alert.ward_id)
        alert.escalated_at, alert.escalate_at = now, None
        alert.save(update_fields=["escalated_at", "escalate_at", "escalated_to"])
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


# Most alerts one sweep fires; any left over are the next sweep's (seconds later).
SWEEP_BATCH = 200


def escalate_overdue(now: datetime.datetime | None = None) -> int:
    """Escalate every unanswered alert whose due time has come; how many this call escalated."""
    now = now or timezone.now()
    due = Alert.objects.filter(state=Alert.State.ACTIVE, escalate_at__lte=now)
    candidates = list(due.order_by("escalate_at").values_list("pk", flat=True)[:SWEEP_BATCH])
    return sum(escalate(alert_id, now) for alert_id in candidates)


def sweep(now: datetime.datetime | None = None) -> dict[str, int]:
    """What is due: the periodic task's body (celery beat, or the server itself in process)."""
    return {"escalated": escalate_overdue(now)}


def open_alerts(ward_id: int):
    """The ward's open alerts, and those of other wards escalated to every ward."""
    return (
        Alert.objects.filter(Q(ward_id=ward_id) | Q(escalated_to=ALL_WARDS))
        .exclude(state=Alert.State.RESOLVED)
        .select_related("patient", "ward")
    )
