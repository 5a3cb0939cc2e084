"""What leaves RNA for other systems: CSV of decisions, episodes, minutes and alerts, FHIR R5 of
a patient's emotion episodes and survey answers.

Every export is written row by row as it is read (``rows`` generators, streamed by the views),
so a month of a ward's history starts arriving at once and never sits whole in the server's
memory. CSV cells that a spreadsheet would run as a formula are quoted. FHIR resources are
built as plain JSON and each is validated by ``fhir.resources`` before it leaves, so a
hospital's FHIR server is never handed a resource it would reject: a Bundle for one patient
and a bounded period, or, for large data, NDJSON files per resource type in the manner of FHIR
Bulk Data. The emotion state is exported per episode (a span of one state and one behaviour),
not per frame: that is what a clinician reads, and what history keeps for good.
"""

import csv
import datetime
import json
import uuid
from collections.abc import Iterable, Iterator

from django.conf import settings
from django.utils import timezone
from fhir.resources.bundle import Bundle
from fhir.resources.device import Device
from fhir.resources.observation import Observation as FhirObservation
from fhir.resources.patient import Patient as FhirPatient
from fhir.resources.questionnaireresponse import QuestionnaireResponse

from dashboard.models import Alert, Survey
from robot.events import mood_of
from robot.models import Episode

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


class _Line:
    """A file-like sink that hands back what the csv writer wrote, a row at a time."""

    def write(self, text: str) -> str:
        return text


def csv_rows(header: list[str], rows: Iterable[list]) -> Iterator[str]:
    """CSV text, a row at a time."""
    writer = csv.writer(_Line())
    yield writer.writerow(header)
    for row in rows:
        yield writer.writerow(row)


def write_csv(out, lines: Iterable[str]) -> None:
    for line in lines:
        out.write(line)


# What a decision's row shows: the trace's other fields are most of a decision's bytes, and a
# month's export reads hundreds of thousands of decisions.
DECISION_EXPORT_FIELDS = (
    "ts",
    "perception",
    "appraisal",
    "actions",
    "expression",
    "call_raised",
    "rule_base",
    "patient__ward__name",
    "patient__hospital_id",
    "patient__full_name",
    "patient__room",
    "robot__name",
)


# A month's decisions are read a slice of time at a time: each query sorts at most a slice's
# decisions (no index gives a ward's decisions in time order), and is bounded by its slice
# alone (given the period's bounds too, SQLite ranges its index over the whole period), so the
# first rows come at once whatever the period's length.
EXPORT_SLICE = datetime.timedelta(minutes=15)


def in_time_order(decisions, start=None, end=None, chunk: int = 2000) -> Iterator:
    """The decisions in [start, end) (from the first to the last when not given) in time
    order, ties by id, one slice of ``EXPORT_SLICE`` a query."""
    bounded = decisions
    if start is not None:
        bounded = bounded.filter(ts__gte=start)
    if end is not None:
        bounded = bounded.filter(ts__lt=end)
    times = bounded.values_list("ts", flat=True)
    at, last = times.order_by("ts").first(), times.order_by("-ts").first()
    while at is not None and at <= last:
        until = at + EXPORT_SLICE if end is None else min(at + EXPORT_SLICE, end)
        window = decisions.filter(ts__gte=at, ts__lt=until).order_by("ts", "pk")
        yield from window.iterator(chunk_size=chunk)
        at += EXPORT_SLICE


def decision_rows(decisions, start=None, end=None) -> Iterator[str]:
    """The decisions' CSV, in time order; over [start, end) when given."""
    rows = decisions.select_related("patient__ward", "robot").only(*DECISION_EXPORT_FIELDS)

    def values():
        for decision in in_time_order(rows, start, end):
            patient, valence = decision.patient, decision.perception.get("valence")
            yield [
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

    return csv_rows(DECISION_COLUMNS, values())


def write_decisions(out, decisions) -> None:
    write_csv(out, decision_rows(decisions))


EPISODE_COLUMNS = [
    "episode",
    "start",
    "end",
    "seconds",
    "ward",
    "hospital_id",
    "patient",
    "visit",
    "mood",
    "actions",
    "expression",
    "frames",
    "valence_mean",
    "valence_min",
    "valence_max",
    "call_max",
    "calls",
    "rules_calling",
]


def episode_rows(episodes) -> Iterator[str]:
    rows = episodes.select_related("patient__ward").order_by("started_at", "pk")

    def values():
        for episode in rows.iterator(chunk_size=2000):
            patient = episode.patient
            yield [
                episode.pk,
                _iso(episode.started_at),
                _iso(episode.ended_at),
                f"{(episode.ended_at - episode.started_at).total_seconds():.1f}",
                safe_cell(patient.ward.name),
                safe_cell(patient.hospital_id),
                safe_cell(patient.full_name),
                episode.visit_id,
                episode.mood,
                ";".join(episode.actions),
                episode.expression,
                episode.frames,
                _number(episode.valence_mean),
                _number(episode.valence_min),
                _number(episode.valence_max),
                _number(episode.call_max),
                episode.calls,
                ";".join(f"{rule}:{n}" for rule, n in sorted(episode.reasons.items())),
            ]

    return csv_rows(EPISODE_COLUMNS, values())


MINUTE_COLUMNS = [
    "minute",
    "ward",
    "hospital_id",
    "patient",
    "frames",
    "distressed",
    "calm",
    "content",
    "not_read",
    "valence_mean",
    "valence_min",
    "valence_max",
    "sound_mean",
    "head_mean",
    "call_mean",
    "call_max",
    "calls",
]


def minute_rows(minutes) -> Iterator[str]:
    rows = minutes.select_related("patient__ward").order_by("minute", "patient_id")

    def values():
        for row in rows.iterator(chunk_size=2000):
            patient, moods = row.patient, row.moods
            yield [
                _iso(row.minute),
                safe_cell(patient.ward.name),
                safe_cell(patient.hospital_id),
                safe_cell(patient.full_name),
                row.frames,
                *(moods.get(mood, 0) for mood in ("distressed", "calm", "content", "not read")),
                _number(row.valence_mean),
                _number(row.valence_min),
                _number(row.valence_max),
                _number(row.readings.get("sound", [None])[0]),
                _number(row.readings.get("head", [None])[0]),
                _number(row.call_mean),
                _number(row.call_max),
                row.calls,
            ]

    return csv_rows(MINUTE_COLUMNS, values())


def _person(user) -> str:
    return safe_cell(user.get_username()) if user else ""


def alert_rows(alerts) -> Iterator[str]:
    rows = alerts.select_related("ward", "patient", "acknowledged_by", "resolved_by")

    def values():
        for alert in rows.order_by("raised_at", "pk").iterator(chunk_size=2000):
            response = (
                (alert.acknowledged_at - alert.raised_at).total_seconds()
                if alert.acknowledged_at and alert.outcome != Alert.Outcome.MISSED
                else None
            )
            yield [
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

    return csv_rows(ALERT_COLUMNS, values())


def write_alerts(out, alerts) -> None:
    write_csv(out, alert_rows(alerts))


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


def emotion_observation(episode: Episode, patient_ref: str, device_ref: str | None) -> dict:
    """The emotion state the robot read over one episode: its span, the state in words, its
    valence (mean, lowest, highest), how strongly it called and how often."""
    components = [_ratio("frames", "Frames read", episode.frames)]
    for code, display, value in (
        ("valence-mean", "Mean emotional valence (-1 negative … 1 positive)", episode.valence_mean),
        ("valence-min", "Lowest emotional valence", episode.valence_min),
        ("valence-max", "Highest emotional valence", episode.valence_max),
        ("call-max", "Highest appraisal for calling the nurses (0 … 1)", episode.call_max),
        ("calls", "Calls to the nurses", episode.calls),
    ):
        if value is not None:
            components.append(_ratio(code, display, value))
    resource = {
        "resourceType": "Observation",
        "status": "final",
        "category": [{"coding": [{"system": OBSERVATION_CATEGORY, "code": "exam"}]}],
        "code": _code("emotion-state", "Emotional state read by the robot"),
        "subject": {"reference": patient_ref},
        "effectivePeriod": {
            "start": episode.started_at.isoformat(),
            "end": episode.ended_at.isoformat(),
        },
        "valueCodeableConcept": {
            **_code(f"mood-{episode.mood.replace(' ', '-')}", episode.mood),
            "text": episode.mood,
        },
        "component": components,
    }
    if device_ref:
        resource["device"] = {"reference": device_ref}
    return resource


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


def _validated(model, resource: dict) -> dict:
    """The resource, once ``fhir.resources`` has accepted it (a ValidationError otherwise)."""
    model.model_validate(resource)
    return resource


def _episodes(patient, start, end):
    return (
        Episode.objects.filter(patient=patient, ended_at__gte=start, started_at__lt=end)
        .select_related("visit__robot")
        .order_by("started_at", "pk")
    )


def patient_entries(patient, start, end) -> Iterator[dict]:
    """The patient's FHIR entries over [start, end), each validated, one at a time."""
    patient_ref = _urn("patient", patient.pk)
    yield {"fullUrl": patient_ref, "resource": _validated(FhirPatient, patient_resource(patient))}
    devices: set[int] = set()
    for episode in _episodes(patient, start, end).iterator(chunk_size=500):
        robot = episode.visit.robot
        device_ref = _urn("robot", robot.pk)
        if robot.pk not in devices:
            devices.add(robot.pk)
            yield {"fullUrl": device_ref, "resource": _validated(Device, device_resource(robot))}
        yield {
            "fullUrl": _urn("episode", episode.pk),
            "resource": _validated(
                FhirObservation, emotion_observation(episode, patient_ref, device_ref)
            ),
        }
    surveys = patient.surveys.filter(recorded_at__gte=start, recorded_at__lt=end)
    for survey in surveys.select_related("recorded_by").order_by("recorded_at").iterator():
        yield {
            "fullUrl": _urn("survey", survey.pk),
            "resource": _validated(QuestionnaireResponse, survey_response(survey, patient_ref)),
        }


def fhir_bundle_chunks(patient, start, end) -> Iterator[str]:
    """A FHIR R5 collection Bundle (JSON) of the patient's episodes and surveys, written entry
    by entry: every entry is validated as it is written, and the envelope is a valid Bundle."""
    envelope = {
        "resourceType": "Bundle",
        "type": "collection",
        "timestamp": timezone.now().isoformat(),
        "entry": [],
    }
    Bundle.model_validate(envelope)
    head = json.dumps(envelope)
    yield head[: head.rindex("[") + 1]
    for number, entry in enumerate(patient_entries(patient, start, end)):
        yield ("," if number else "") + json.dumps(entry)
    yield "]}"


def fhir_bundle(patient, start, end) -> str:
    return "".join(fhir_bundle_chunks(patient, start, end))


# FHIR Bulk Data: one NDJSON file per resource type, each line one validated resource.
BULK_TYPES = ("Patient", "Device", "Observation", "QuestionnaireResponse")


def bulk_lines(resource_type: str, patients, start, end) -> Iterator[str]:
    """NDJSON of one resource type over the patients' [start, end)."""
    if resource_type not in BULK_TYPES:
        raise ValueError(f"unknown resource type {resource_type!r}; choose {', '.join(BULK_TYPES)}")
    written: set[str] = set()
    for patient in patients.order_by("pk").iterator():
        for entry in patient_entries(patient, start, end):
            resource, url = entry["resource"], entry["fullUrl"]
            # A robot that visited several patients is one Device.
            if resource["resourceType"] == resource_type and url not in written:
                written.add(url)
                yield json.dumps({**resource, "id": url.rsplit(":", 1)[1]}) + "\n"


def bulk_manifest(request_url: str, output_url, at) -> dict:
    """The Bulk Data export's completion manifest: where each resource type's file is."""
    return {
        "transactionTime": at.isoformat(),
        "request": request_url,
        "requiresAccessToken": True,
        "output": [{"type": kind, "url": output_url(kind)} for kind in BULK_TYPES],
        "error": [],
    }
