"""What leaves RNA for other systems: CSV of decisions and alerts, FHIR R5 of a patient's
emotion observations and survey answers.

CSV cells that a spreadsheet would run as a formula are quoted. The FHIR bundle is built as
plain JSON and validated by ``fhir.resources`` before it is served, so a hospital's FHIR
server is never handed a resource it would reject.
"""

import csv
import uuid

from django.conf import settings
from django.utils import timezone
from fhir.resources.bundle import Bundle

from dashboard.models import Alert, Survey
from robot.events import mood_of
from robot.models import Decision
from robot.vocabulary import EMOTIONS

OBSERVATION_CATEGORY = "http://terminology.hl7.org/CodeSystem/observation-category"
UCUM = "http://unitsofmeasure.org"

DECISION_COLUMNS = [
    "decision",
    "ts",
    "ward",
    "hospital_id",
    "patient",
    "room",
    "robot",
    "mood",
    "valence",
    "confidence",
    "call",
    "smile",
    "record",
    "actions",
    "expression",
    "call_raised",
    "rule_base",
]
ALERT_COLUMNS = [
    "alert",
    "ward",
    "hospital_id",
    "patient",
    "room",
    "priority",
    "state",
    "calls",
    "raised_at",
    "acknowledged_at",
    "acknowledged_by",
    "response_s",
    "resolved_at",
    "resolved_by",
    "outcome",
    "escalated_at",
    "escalated_to",
    "reason",
]


def safe_cell(value):
    """A CSV cell that a spreadsheet will not run as a formula."""
    text = str(value)
    return "'" + text if text[:1] in ("=", "+", "-", "@", "\t", "\r") else value


def _iso(moment) -> str:
    return moment.isoformat() if moment else ""


def _number(value) -> str:
    return "" if value is None else f"{value:.4f}"


def write_decisions(out, decisions) -> None:
    writer = csv.writer(out)
    writer.writerow(DECISION_COLUMNS)
    rows = decisions.select_related("patient__ward", "robot").order_by("ts", "pk")
    for decision in rows.iterator(chunk_size=2000):
        patient, valence = decision.patient, decision.perception.get("valence")
        writer.writerow(
            [
                decision.pk,
                _iso(decision.ts),
                safe_cell(patient.ward.name),
                safe_cell(patient.hospital_id),
                safe_cell(patient.full_name),
                safe_cell(patient.room),
                safe_cell(decision.robot.name),
                mood_of(valence),
                _number(valence),
                _number(decision.perception.get("confidence")),
                *(_number(decision.appraisal.get(name)) for name in ("call", "smile", "record")),
                ";".join(decision.actions),
                decision.expression,
                "yes" if decision.call_raised else "no",
                decision.rule_base_id,
            ]
        )


def _person(user) -> str:
    return safe_cell(user.get_username()) if user else ""


def write_alerts(out, alerts) -> None:
    writer = csv.writer(out)
    writer.writerow(ALERT_COLUMNS)
    rows = alerts.select_related("ward", "patient", "acknowledged_by", "resolved_by")
    for alert in rows.order_by("raised_at", "pk").iterator(chunk_size=2000):
        response = (
            (alert.acknowledged_at - alert.raised_at).total_seconds()
            if alert.acknowledged_at and alert.outcome != Alert.Outcome.MISSED
            else None
        )
        writer.writerow(
            [
                alert.pk,
                safe_cell(alert.ward.name),
                safe_cell(alert.patient.hospital_id),
                safe_cell(alert.patient.full_name),
                safe_cell(alert.room),
                alert.priority,
                alert.state,
                alert.calls,
                _iso(alert.raised_at),
                _iso(alert.acknowledged_at),
                _person(alert.acknowledged_by),
                "" if response is None else f"{response:.1f}",
                _iso(alert.resolved_at),
                _person(alert.resolved_by),
                alert.outcome,
                _iso(alert.escalated_at),
                safe_cell(alert.escalated_to),
                safe_cell(alert.reason),
            ]
        )


# FHIR -------------------------------------------------------------------------------------


def _urn(kind: str, pk: int) -> str:
    # Stable across exports: the same decision is the same resource in every bundle.
    return f"urn:uuid:{uuid.uuid5(uuid.NAMESPACE_URL, f'{settings.FHIR_SYSTEM}/{kind}/{pk}')}"


def _code(code: str, display: str) -> dict:
    return {"coding": [{"system": settings.FHIR_SYSTEM, "code": code, "display": display}]}


def _ratio(code: str, display: str, value) -> dict:
    return {
        "code": _code(code, display),
        "valueQuantity": {
            "value": round(float(value), 6),
            "unit": "1",
            "system": UCUM,
            "code": "1",
        },
    }


def patient_resource(patient) -> dict:
    return {
        "resourceType": "Patient",
        "identifier": [{"system": settings.FHIR_HOSPITAL_ID_SYSTEM, "value": patient.hospital_id}],
        "name": [{"text": patient.full_name}],
        "birthDate": patient.date_of_birth.isoformat(),
    }


def device_resource(robot) -> dict:
    return {
        "resourceType": "Device",
        "serialNumber": robot.serial,
        "name": [{"value": robot.name, "type": "user-friendly-name"}],
    }


def emotion_observation(decision: Decision, patient_ref: str, device_ref: str) -> dict:
    """The emotion state the robot read at one moment, with each emotion's probability."""
    perception = decision.perception
    valence = perception.get("valence")
    components = []
    if valence is not None:
        components.append(
            _ratio("valence", "Emotional valence (-1 negative … 1 positive)", valence)
        )
    components.append(_ratio("confidence", "Confidence of the reading", perception["confidence"]))
    for emotion in EMOTIONS:
        probability = perception.get("distribution", {}).get(emotion)
        if probability is not None:
            components.append(_ratio(f"p-{emotion}", f"Probability of {emotion}", probability))
    return {
        "resourceType": "Observation",
        "status": "final",
        "category": [{"coding": [{"system": OBSERVATION_CATEGORY, "code": "exam"}]}],
        "code": _code("emotion-state", "Emotional state read by the robot"),
        "subject": {"reference": patient_ref},
        "device": {"reference": device_ref},
        "effectiveDateTime": decision.ts.isoformat(),
        "valueCodeableConcept": {
            **_code(f"mood-{mood_of(valence).replace(' ', '-')}", mood_of(valence)),
            "text": mood_of(valence),
        },
        "component": components,
    }


def survey_response(survey: Survey, patient_ref: str) -> dict:
    """The patient's answers to the research's three questions (1 poor … 3 very good)."""
    labels = dict(Survey.Rating.choices)
    items = [
        {
            "linkId": question,
            "text": text,
            "answer": [
                {
                    "valueCoding": {
                        "system": f"{settings.FHIR_SYSTEM}/survey-rating",
                        "code": str(getattr(survey, question)),
                        "display": labels[getattr(survey, question)],
                    }
                }
            ],
        }
        for question, text in Survey.QUESTIONS.items()
    ]
    if survey.comment:
        items.append(
            {"linkId": "comment", "text": "Comment", "answer": [{"valueString": survey.comment}]}
        )
    return {
        "resourceType": "QuestionnaireResponse",
        "status": "completed",
        "questionnaire": f"{settings.FHIR_SYSTEM}/Questionnaire/robot-survey",
        "subject": {"reference": patient_ref},
        "authored": survey.recorded_at.isoformat(),
        "author": {"display": survey.recorded_by.get_username()},
        "item": items,
    }


def fhir_bundle(patient, start, end) -> str:
    """A validated FHIR R5 collection Bundle (JSON) of the patient's readings and surveys."""
    patient_ref = _urn("patient", patient.pk)
    entries = [{"fullUrl": patient_ref, "resource": patient_resource(patient)}]
    devices: dict[int, str] = {}
    decisions = (
        Decision.objects.filter(patient=patient, ts__gte=start, ts__lt=end)
        .select_related("robot")
        .order_by("ts", "pk")
    )
    for decision in decisions.iterator(chunk_size=2000):
        if decision.robot_id not in devices:
            devices[decision.robot_id] = _urn("robot", decision.robot_id)
            entries.append(
                {"fullUrl": devices[decision.robot_id], "resource": device_resource(decision.robot)}
            )
        entries.append(
            {
                "fullUrl": _urn("decision", decision.pk),
                "resource": emotion_observation(decision, patient_ref, devices[decision.robot_id]),
            }
        )
    surveys = patient.surveys.filter(recorded_at__gte=start, recorded_at__lt=end)
    for survey in surveys.select_related("recorded_by").order_by("recorded_at"):
        entries.append(
            {"fullUrl": _urn("survey", survey.pk), "resource": survey_response(survey, patient_ref)}
        )
    bundle = {
        "resourceType": "Bundle",
        "type": "collection",
        "timestamp": timezone.now().isoformat(),
        "entry": entries,
    }
    return Bundle.model_validate(bundle).model_dump_json()
