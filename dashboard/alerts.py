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
from django.db.models import Case, Q, When
from django.utils import timezone

from dashboard.access import wards_of
from dashboard.models import Alert, AlertEvent, WardMembership
from dashboard.reasons import reason_for
from dashboard.workbench.weights import learn_from_answer
from robot import events
from robot.models import Decision, Ward

# High: the rules themselves call clearly (a distressed face); medium: the call comes from a
# state that persisted (a silent patient looking down), which the rules alone leave at 0.5.
HIGH_PRIORITY_RULES_AT = 0.7


class AlertError(ValueError):
    """An answer that does not fit the alert's state; the message says why."""


# IEC 60601-1-8's signs for alarm priorities: shown with the words, never colour alone.
PRIORITY_SIGNS = {Alert.Priority.HIGH: "!!!", Alert.Priority.MEDIUM: "!!"}
# The history a nurse reads; each call folded in is counted in the status instead.
HISTORY_KINDS = [kind for kind in AlertEvent.Kind if kind != AlertEvent.Kind.CALLED]


def person_name(user) -> str:
    return user.get_full_name() or user.username


def clock(at: datetime.datetime) -> str:
    return timezone.localtime(at).strftime("%H:%M:%S")


def history(alert: Alert) -> list[str]:
    """Who did what to the alert and when, in words: "09:31:02 acknowledged by Nina Hart"."""
    lines = []
    # all(): pages that list alerts prefetch their events with who did them.
    for event in alert.events.all():
        if event.kind not in HISTORY_KINDS:
            continue
        line = f"{clock(event.at)} {event.get_kind_display()}"
        if event.by is not None:
            line += f" by {person_name(event.by)}"
        if event.note:
            line += f": {event.note}"
        lines.append(line)
    return lines


def status(alert: Alert) -> str:
    """The alert's state in words: "acknowledged · still calling (2 calls since) · 3 calls"."""
    words = [alert.state]
    if alert.state == Alert.State.ACTIVE and alert.realerts:
        words.append("re-alerted: still calling after it was acknowledged")
    if alert.state == Alert.State.ACKNOWLEDGED and alert.calls_since_acknowledged:
        since = alert.calls_since_acknowledged
        words.append(f"still calling ({since} call{'s' if since > 1 else ''} since)")
    if alert.escalated_at:
        words.append(f"escalated to {alert.escalated_to}")
    if alert.calls > 1:
        words.append(f"{alert.calls} calls")
    return " · ".join(words)


def payload(alert: Alert) -> dict:
    return {
        "alert": alert.pk,
        "patient": alert.patient_id,
        "patient_name": alert.patient.full_name,
        "room": alert.room,
        "priority": alert.priority,
        "priority_label": f"{alert.get_priority_display().capitalize()} priority",
        "sign": PRIORITY_SIGNS[Alert.Priority(alert.priority)],
        "state": alert.state,
        "status": status(alert),
        "history": history(alert),
        "reason": alert.reason,
        "calls": alert.calls,
        "realerts": alert.realerts,
        "raised_at": alert.raised_at.isoformat(),
        "escalated": alert.escalated_at is not None,
        "escalated_to": alert.escalated_to,
        "ward": alert.ward_id,
        "ward_name": alert.ward.name,
    }


def _announce(alert: Alert, kind: str) -> None:
    data = payload(alert)
    transaction.on_commit(lambda: events.notify_ward(alert.ward_id, kind, data))


def _record(alert: Alert, kind: str, at: datetime.datetime, by=None, note: str = "") -> None:
    AlertEvent.objects.create(alert=alert, kind=kind, at=at, by=by, note=note[:200])


def _seconds(name: str) -> datetime.timedelta:
    return datetime.timedelta(seconds=getattr(settings, name))


def raise_for_decision(decision: Decision) -> Alert:
    """Open an alert for the decision's call, or fold the call into the patient's open one.

    A call while the alert is acknowledged folds in visibly ("still calling") until its
    re-alert time; a call after that time announces the alert again as unanswered. A call
    after the alert was resolved opens a new alert.
    """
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
            escalate_at=now + _seconds("ALERT_ESCALATE_AFTER_S"),
        )
        _record(alert, AlertEvent.Kind.RAISED, now)
        _announce(alert, "alert.raised")
        return alert
    alert.calls += 1
    alert.decision = decision
    alert.last_call_at = now
    alert.reason = reason_for(decision)
    if priority == Alert.Priority.HIGH:
        alert.priority = priority
    alert.save(update_fields=["calls", "decision", "last_call_at", "reason", "priority"])
    if alert.state == Alert.State.ACKNOWLEDGED:
        if alert.realert_at is None or alert.realert_at <= now:
            _realert(alert, now, "called again after it was acknowledged")
            return alert
        alert.calls_since_acknowledged += 1
        alert.save(update_fields=["calls_since_acknowledged"])
        _record(alert, AlertEvent.Kind.CALLED, now, note="still calling")
    else:
        _record(alert, AlertEvent.Kind.CALLED, now)
    _announce(alert, "alert.updated")
    return alert


def _realert(alert: Alert, now: datetime.datetime, why: str) -> None:
    """Announce the acknowledged alert again as unanswered; it escalates again if nobody comes."""
    alert.state = Alert.State.ACTIVE
    alert.realerts += 1
    alert.realerted_at, alert.realert_at = now, None
    alert.escalate_at = now + _seconds("ALERT_ESCALATE_AFTER_S")
    alert.save(update_fields=["state", "realerts", "realerted_at", "realert_at", "escalate_at"])
    _record(alert, AlertEvent.Kind.REALERTED, now, note=why)
    _announce(alert, "alert.realerted")


def still_calling(alert: Alert) -> bool:
    """Whether the robot has called for the patient since the alert was last acknowledged: its
    latest decision for them (one indexed row) calls the nurses and came after it."""
    acknowledged = (
        alert.events.filter(kind=AlertEvent.Kind.ACKNOWLEDGED)
        .order_by("-at")
        .values_list("at", flat=True)
        .first()
    ) or alert.acknowledged_at
    latest = (
        Decision.objects.filter(patient_id=alert.patient_id)
        .order_by("-ts")
        .values("actions", "decided_at")
        .first()
    )
    return (
        latest is not None
        and "call_nurses" in latest["actions"]
        and (acknowledged is None or latest["decided_at"] >= acknowledged)
    )


def realert(alert_id: int, now: datetime.datetime | None = None) -> bool:
    """At an acknowledged alert's re-alert time: announce it again if the patient is still
    calling; True only for the one call that did. Otherwise it waits, acknowledged, and a
    new call re-alerts it at once."""
    now = now or timezone.now()
    with transaction.atomic():
        alert = (
            Alert.objects.select_for_update()
            .filter(pk=alert_id, state=Alert.State.ACKNOWLEDGED, realert_at__lte=now)
            .select_related("patient", "ward")
            .first()
        )
        if alert is None:
            return False
        if not still_calling(alert):
            alert.realert_at = None
            alert.save(update_fields=["realert_at"])
            return False
        after = settings.ALERT_REALERT_AFTER_S
        _realert(alert, now, f"still calling {after:g} s after it was acknowledged")
    return True


@transaction.atomic
def acknowledge(alert: Alert, nurse) -> Alert:
    """A nurse is on the way: the alarm stops, and comes back if the patient keeps calling."""
    alert = Alert.objects.select_for_update().get(pk=alert.pk)
    if alert.state != Alert.State.ACTIVE:
        raise AlertError(f"This alert is already {alert.state}.")
    now = timezone.now()
    alert.state = Alert.State.ACKNOWLEDGED
    if alert.acknowledged_at is None:
        # The first answer: what the reports' response times measure.
        alert.acknowledged_by, alert.acknowledged_at = nurse, now
    alert.escalate_at = None
    alert.realert_at = now + _seconds("ALERT_REALERT_AFTER_S")
    alert.calls_since_acknowledged = 0
    alert.save(
        update_fields=[
            "state",
            "acknowledged_by",
            "acknowledged_at",
            "escalate_at",
            "realert_at",
            "calls_since_acknowledged",
        ]
    )
    _record(alert, AlertEvent.Kind.ACKNOWLEDGED, now, by=nurse)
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
    alert.escalate_at = alert.realert_at = None
    alert.save()
    _record(alert, AlertEvent.Kind.RESOLVED, now, by=nurse, note=alert.get_outcome_display())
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
        reason=f"Reported by {person_name(nurse)}: the robot did not call.",
        raised_at=at,
        last_call_at=at,
        acknowledged_by=nurse,
        acknowledged_at=at,
        resolved_by=nurse,
        resolved_at=timezone.now(),
    )
    _record(alert, AlertEvent.Kind.REPORTED, at, by=nurse)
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
        return f"charge nurse {person_name(charge.user)}", [charge.user_id], [ward_id]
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
        alert.escalated_to_person_id = people[0] if people else None
        alert.escalated_at, alert.escalate_at = now, None
        alert.save(
            update_fields=["escalated_at", "escalate_at", "escalated_to", "escalated_to_person"]
        )
        _record(alert, AlertEvent.Kind.ESCALATED, now, note=f"to {alert.escalated_to}")
        data = payload(alert)
        transaction.on_commit(lambda: _tell_escalation(data, people, ward_ids))
    return True


def _tell_escalation(data: dict, people: list[int], ward_ids: list[int]) -> None:
    for ward_id in ward_ids:
        events.notify_ward(ward_id, "alert.escalated", data)
    for user_id in people:
        events.notify_person(user_id, "alert.escalated", data)


def answerable_by(user):
    """The alerts a person may answer: their wards', and any escalated to every ward or them."""
    return Alert.objects.filter(
        Q(ward__in=wards_of(user)) | Q(escalated_to=ALL_WARDS) | Q(escalated_to_person=user)
    )


# Most alerts one sweep fires; any left over are the next sweep's (seconds later).
SWEEP_BATCH = 200


def escalate_overdue(now: datetime.datetime | None = None) -> int:
    """Escalate every unanswered alert whose due time has come; how many this call escalated."""
    now = now or timezone.now()
    due = Alert.objects.filter(state=Alert.State.ACTIVE, escalate_at__lte=now)
    candidates = list(due.order_by("escalate_at").values_list("pk", flat=True)[:SWEEP_BATCH])
    return sum(escalate(alert_id, now) for alert_id in candidates)


def realert_due(now: datetime.datetime | None = None) -> int:
    """Re-alert every acknowledged alert whose patient is still calling at its re-alert time."""
    now = now or timezone.now()
    due = Alert.objects.filter(state=Alert.State.ACKNOWLEDGED, realert_at__lte=now)
    candidates = list(due.order_by("realert_at").values_list("pk", flat=True)[:SWEEP_BATCH])
    return sum(realert(alert_id, now) for alert_id in candidates)


def sweep(now: datetime.datetime | None = None) -> dict[str, int]:
    """What is due: the periodic task's body (celery beat, or the server itself in process)."""
    now = now or timezone.now()
    return {"escalated": escalate_overdue(now), "realerted": realert_due(now)}


def _seen_on_ward(ward_id: int, user=None) -> Q:
    """A ward page's alerts: the ward's own, those of any ward escalated to every ward, and
    those escalated to the person looking."""
    seen = Q(ward_id=ward_id) | Q(escalated_to=ALL_WARDS)
    if user is not None and user.is_authenticated:
        seen |= Q(escalated_to_person=user)
    return seen


def open_alerts(ward_id: int, user=None):
    """The alerts not yet resolved that a ward page lists."""
    return (
        Alert.objects.filter(_seen_on_ward(ward_id, user))
        .exclude(state=Alert.State.RESOLVED)
        .select_related("patient", "ward")
    )


def unanswered(ward_id: int, user=None):
    """The alarms a ward page annunciates: every alert nobody has acknowledged (or that
    re-alerted), high priority first, then the oldest."""
    first = Case(When(priority=Alert.Priority.HIGH, then=0), default=1)
    return (
        Alert.objects.filter(_seen_on_ward(ward_id, user), state=Alert.State.ACTIVE)
        .select_related("patient", "ward")
        .order_by(first, "raised_at")
    )


def alarm_context(ward, request, buttons: bool, next_url: str) -> dict:
    """What a page's alarm banner shows: the ward's unanswered alerts (and those escalated
    here), with Acknowledge buttons that come back to ``next_url`` when ``buttons``."""
    return {
        "ward": ward,
        "alarms": unanswered(ward.pk, request.user),
        "buttons": buttons,
        "next_url": next_url,
        "request": request,
    }
