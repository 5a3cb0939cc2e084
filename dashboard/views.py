import csv
import datetime

from django.conf import settings
from django.contrib import messages
from django.db.models import Avg, Count, Exists, OuterRef, Q
from django.http import FileResponse, Http404, HttpResponse, JsonResponse, StreamingHttpResponse
from django.shortcuts import get_object_or_404, redirect, render
from django.templatetags.static import static
from django.urls import reverse
from django.utils import timezone
from django.utils.dateparse import parse_datetime
from django.utils.http import url_has_allowed_host_and_scheme
from django.views.decorators.cache import never_cache
from django.views.decorators.http import require_POST

from dashboard import alerts, board, reports
from dashboard.access import patients_of, requires, robots_of, wards_of
from dashboard.episode_log import driving_rules, episode_decisions, episode_log, retained_from
from dashboard.exports import (
    BULK_TYPES,
    alert_rows,
    bulk_lines,
    bulk_manifest,
    decision_rows,
    episode_rows,
    fhir_bundle_chunks,
    minute_rows,
    safe_cell,
)
from dashboard.forms import PatientForm, SurveyForm
from dashboard.models import Alert, Survey
from dashboard.timeline import moment, recorded_visits, timeline
from robot.link import commands
from robot.models import (
    CLINICAL_NOTES_MAX,
    RECORDING_WORDS,
    Decision,
    Episode,
    MinuteRollup,
    Observation,
    RobotSession,
    Visit,
)


def favicon(request):
    """Browsers ask for /favicon.ico whatever the page links; the icon is a static file."""
    return redirect(static("favicon.svg"))


@requires("robot.view_ward")
def ward_list(request):
    wards = wards_of(request.user).annotate(
        patient_count=Count("patients", distinct=True), robot_count=Count("robots", distinct=True)
    )
    return render(request, "dashboard/ward_list.html", {"wards": wards})


@requires("robot.view_ward")
def ward_detail(request, pk):
    """The ward board: a tile per patient, most in need first, kept live over the socket."""
    ward = get_object_or_404(wards_of(request.user), pk=pk)
    tiles = board.ward_board(ward)
    return render(
        request,
        "dashboard/ward_detail.html",
        {
            "ward": ward,
            "tiles": tiles,
            "sparks": {str(tile.patient.pk): tile.spark_points for tile in tiles},
            "spark_window_ms": int(board.SPARK_WINDOW.total_seconds() * 1000),
            "wall": request.GET.get("wall") == "1",
            "robots": _robots(request.user).filter(ward=ward),
            "alerts": alerts.open_alerts(ward.pk, request.user).prefetch_related("events__by"),
        },
    )


@never_cache
@requires("robot.view_ward")
def ward_alarms(request, pk):
    """The ward's alarm banner alone: the alarm component refreshes itself from it."""
    ward = get_object_or_404(wards_of(request.user), pk=pk)
    next_url = _next_page(request, ward.get_absolute_url())
    buttons = request.GET.get("buttons") != "0"
    context = alerts.alarm_context(ward, request, buttons, next_url)
    return render(request, "dashboard/_alarm_list.html", context)


def _answer_alert(request, pk, answer, done: str):
    alert = get_object_or_404(alerts.answerable_by(request.user), pk=pk)
    try:
        answer(alert)
    except alerts.AlertError as error:
        messages.error(request, str(error))
    else:
        messages.success(request, f"{done} the alert for {alert.patient.full_name}.")
    return redirect(_next_page(request, reverse("dashboard-ward", args=[alert.ward_id])))


def _next_page(request, default: str) -> str:
    """The page a form asks to go back to (``next``), when it is on this site; else ``default``."""
    page = request.POST.get("next") or request.GET.get("next") or ""
    safe = url_has_allowed_host_and_scheme(
        page, allowed_hosts={request.get_host()}, require_https=request.is_secure()
    )
    return page if safe else default


@require_POST
@requires("dashboard.answer_alert")
def alert_acknowledge(request, pk):
    return _answer_alert(
        request, pk, lambda alert: alerts.acknowledge(alert, request.user), "You acknowledged"
    )


@require_POST
@requires("dashboard.answer_alert")
def alert_resolve(request, pk):
    outcome = request.POST.get("outcome", "")
    return _answer_alert(
        request, pk, lambda alert: alerts.resolve(alert, request.user, outcome), "Resolved"
    )


@require_POST
@requires("dashboard.answer_alert")
def missed_call(request, pk):
    patient = get_object_or_404(patients_of(request.user), pk=pk)
    alerts.report_missed_call(patient, request.user)
    messages.success(
        request, f"Recorded a missed call for {patient.full_name}; the robot will learn from it."
    )
    return redirect(patient)


@requires("robot.view_patient")
def patient_list(request):
    query = request.GET.get("q", "").strip()
    patients = patients_of(request.user).select_related("ward", "assigned_robot")
    if query:
        patients = patients.filter(
            Q(full_name__icontains=query) | Q(hospital_id__icontains=query) | Q(room__iexact=query)
        )
    ward_id = request.GET.get("ward", "")
    if ward_id.isdigit():
        patients = patients.filter(ward_id=int(ward_id))
    return render(
        request,
        "dashboard/patient_list.html",
        {
            "patients": patients,
            "query": query,
            "wards": wards_of(request.user),
            "ward_id": ward_id,
        },
    )


# The recordings listed on a patient's page: their latest visits' with frames kept.
RECENT_VISITS = 20


@requires("robot.view_patient")
def patient_detail(request, pk):
    """The patient's state now and their timeline first, then the decisions, the profile folded."""
    patient = get_object_or_404(
        patients_of(request.user).select_related("ward", "assigned_robot"), pk=pk
    )
    recordings = None
    if request.user.has_perm("robot.view_recording"):
        recordings = recorded_visits(patient, RECENT_VISITS)
    return render(
        request,
        "dashboard/patient_detail.html",
        {
            "patient": patient,
            "now": board.patient_now(patient),
            "recordings": recordings,
            "episode_log": episode_log(patient),
            "timeline_windows": TIMELINE_WINDOWS,
            "surveys": patient.surveys.select_related("recorded_by")[:50],
            "notes_max": CLINICAL_NOTES_MAX,
            "recording_words": RECORDING_WORDS,
        },
    )


# The periods the patient's timeline offers (hours, words); any up to a month is answered.
TIMELINE_WINDOWS = [(1, "hour"), (24, "day"), (24 * 7, "week"), (24 * 30, "30 days")]


@requires("robot.view_patient")
def patient_episode(request, pk, episode):
    """One episode: what it was, what drove it, and its decisions while they are kept."""
    patient = get_object_or_404(patients_of(request.user), pk=pk)
    episode = get_object_or_404(
        Episode.objects.select_related("visit__robot"), pk=episode, patient=patient
    )
    decisions = episode_decisions(episode)
    return render(
        request,
        "dashboard/episode_detail.html",
        {
            "patient": patient,
            "episode": episode,
            "rules": driving_rules(episode),
            "decisions": decisions,
            "retained": episode.ended_at >= retained_from(),
            "retention_hours": settings.RAW_RETENTION_HOURS,
        },
    )


@requires("robot.view_patient")
def patient_timeline(request, pk):
    patient = get_object_or_404(patients_of(request.user), pk=pk)
    try:
        hours = min(24 * 31, max(0.01, float(request.GET.get("hours", "24"))))
    except ValueError:
        return JsonResponse({"error": "hours must be a number"}, status=400)
    return JsonResponse({"patient": patient.pk, "points": timeline(patient, hours)})


@requires("robot.view_recording")
def patient_moment(request, pk):
    """The frame recorded nearest ``?at=`` (ISO time) and the decision made from it."""
    patient = get_object_or_404(patients_of(request.user), pk=pk)
    try:
        at = parse_datetime(request.GET.get("at", ""))
    except ValueError:
        at = None
    if at is None:
        return JsonResponse(
            {"error": "at must be a date and time like 2026-12-31T09:30:00Z"}, status=400
        )
    if timezone.is_naive(at):
        at = timezone.make_aware(at, datetime.UTC)
    return JsonResponse(moment(patient, at))


@requires("robot.view_recording")
def recording(request, pk, visit_id):
    visits = Visit.objects.filter(patient__in=patients_of(request.user))
    visit = get_object_or_404(visits.select_related("patient", "robot"), pk=visit_id, patient_id=pk)
    frames = []
    recorded = visit.observations.exclude(frame="").select_related("decision").order_by("ts")
    for observation in recorded:
        decision = getattr(observation, "decision", None)
        frames.append(
            {
                "observation": observation.pk,
                "url": reverse("dashboard-frame", args=[observation.pk]),
                "ts": observation.ts.timestamp(),
                "sound_db": observation.sound_db,
                "call": decision.appraisal["call"] if decision else None,
                "valence": decision.perception.get("valence") if decision else None,
                "actions": decision.actions if decision else [],
            }
        )
    return render(
        request,
        "dashboard/recording.html",
        {"visit": visit, "frames": frames, "recording_words": RECORDING_WORDS},
    )


@requires("robot.view_recording")
def recorded_frame(request, observation_id):
    recorded = Observation.objects.exclude(frame="").filter(
        visit__patient__in=patients_of(request.user)
    )
    observation = get_object_or_404(recorded, pk=observation_id)
    response = FileResponse(observation.frame.open("rb"), content_type="image/jpeg")
    response["Cache-Control"] = "private, no-store"
    return response


@requires("robot.add_patient")
def patient_create(request):
    form = PatientForm(
        request.POST or None, initial={"ward": request.GET.get("ward")}, user=request.user
    )
    if request.method == "POST" and form.is_valid():
        patient = form.save()
        messages.success(request, f"Added {patient}.")
        return redirect(patient)
    return render(request, "dashboard/patient_form.html", {"form": form, "patient": None})


@requires("robot.change_patient")
def patient_edit(request, pk):
    patient = get_object_or_404(patients_of(request.user), pk=pk)
    form = PatientForm(request.POST or None, instance=patient, user=request.user)
    if request.method == "POST" and form.is_valid():
        form.save()
        messages.success(request, f"Saved {patient}.")
        return redirect(patient)
    return render(request, "dashboard/patient_form.html", {"form": form, "patient": patient})


def _robots(user):
    open_sessions = RobotSession.objects.filter(robot=OuterRef("pk"), ended_at__isnull=True)
    return robots_of(user).select_related("ward").annotate(online=Exists(open_sessions))


@requires("robot.view_robot")
def robot_list(request):
    return render(request, "dashboard/robot_list.html", {"robots": _robots(request.user)})


@requires("robot.view_robot")
def robot_detail(request, pk):
    robot = get_object_or_404(_robots(request.user), pk=pk)
    commands = robot.commands.select_related("issued_by")[:50]
    unacknowledged = robot.commands.filter(acked_at__isnull=True).count()
    return render(
        request,
        "dashboard/robot_detail.html",
        {"robot": robot, "robots": [robot], "commands": commands, "unacknowledged": unacknowledged},
    )


# What a nurse or an operator can ask of a robot from its page.
ROBOT_ACTIONS = {
    "approach": ("approach", {"distance_cm": 60}),
    "stop": ("stop", {}),
    "record-start": ("record", {"action": "start"}),
    "record-stop": ("record", {"action": "stop"}),
    "smile": ("express", {"expression": "smile"}),
    "neutral": ("express", {"expression": "neutral"}),
    "kickstand-deploy": ("kickstand", {"action": "deploy"}),
    "kickstand-retract": ("kickstand", {"action": "retract"}),
}


@require_POST
@requires("robot.command_robot")
def robot_command(request, pk):
    robot = get_object_or_404(robots_of(request.user), pk=pk)
    action = request.POST.get("action", "")
    if action == "speak":
        name, args = "speak", {"text": request.POST.get("text", "").strip()}
    elif action in ROBOT_ACTIONS:
        name, args = ROBOT_ACTIONS[action]
    else:
        messages.error(request, f"Unknown action {action!r}.")
        return redirect("dashboard-robot", pk=robot.pk)
    try:
        commands.issue_now(robot, name, args, by=request.user)
    except ValueError as error:
        messages.error(request, f"Not sent: {error}")
    except commands.NotSent as error:
        messages.error(
            request,
            f"Not sent: {name} could not reach {robot.name}, because {error}. Nothing was "
            "stored; try again in a moment, and tell the ward's administrator if it goes on.",
        )
    else:
        messages.success(request, f"Sent {name} to {robot.name}.")
    return redirect("dashboard-robot", pk=robot.pk)


@require_POST
@never_cache
@requires("robot.change_robot")
def robot_token_new(request, pk):
    robot = get_object_or_404(robots_of(request.user), pk=pk)
    token = robot.issue_token()
    return render(request, "dashboard/robot_token.html", {"robot": robot, "token": token})


@require_POST
@requires("robot.change_robot")
def robot_token_revoke(request, pk):
    robot = get_object_or_404(robots_of(request.user), pk=pk)
    robot.revoke_token()
    messages.success(request, f"Revoked the token of {robot}: it can no longer connect.")
    return redirect("dashboard-robots")


@requires("dashboard.add_survey")
def survey_create(request, pk):
    patient = get_object_or_404(patients_of(request.user), pk=pk)
    form = SurveyForm(request.POST or None)
    if request.method == "POST" and form.is_valid():
        survey = form.save(commit=False)
        survey.patient, survey.recorded_by = patient, request.user
        survey.save()
        messages.success(request, f"Recorded {patient.full_name}'s survey.")
        return redirect(patient)
    return render(request, "dashboard/survey_form.html", {"patient": patient, "form": form})


def _survey_rows(user):
    return (
        patients_of(user)
        .filter(surveys__isnull=False)
        .annotate(
            answers=Count("surveys"),
            **{question: Avg(f"surveys__{question}") for question in Survey.QUESTIONS},
        )
        .order_by("full_name")
    )


def _surveys_of(user):
    return Survey.objects.filter(patient__in=patients_of(user))


@requires("dashboard.view_survey")
def survey_summary(request):
    rows = list(_survey_rows(request.user))
    overall = _surveys_of(request.user).aggregate(**{q: Avg(q) for q in Survey.QUESTIONS})
    return render(
        request,
        "dashboard/survey_summary.html",
        {"rows": rows, "overall": overall, "questions": Survey.QUESTIONS},
    )


@requires("dashboard.view_survey")
def survey_csv(request):
    response = HttpResponse(content_type="text/csv; charset=utf-8")
    response["Content-Disposition"] = 'attachment; filename="rna-surveys.csv"'
    writer = csv.writer(response)
    writer.writerow(
        ["hospital_id", "patient", "recorded_at", "recorded_by", *Survey.QUESTIONS, "comment"]
    )
    surveys = _surveys_of(request.user).select_related("patient", "recorded_by")
    surveys = surveys.order_by("recorded_at")
    for survey in surveys:
        writer.writerow(
            [
                safe_cell(survey.patient.hospital_id),
                safe_cell(survey.patient.full_name),
                survey.recorded_at.isoformat(),
                safe_cell(survey.recorded_by.username),
                *(getattr(survey, question) for question in Survey.QUESTIONS),
                safe_cell(survey.comment),
            ]
        )
    return response


# Reports and exports ----------------------------------------------------------------------


@requires("robot.view_patient")
def patient_report(request, pk):
    patient = get_object_or_404(patients_of(request.user).select_related("ward"), pk=pk)
    try:
        period = reports.parse_period(request.GET)
    except reports.PeriodError as error:
        messages.error(request, str(error))
        period = reports.parse_period({})
    report = reports.patient_report(patient, period)
    chart = {"days": [day.isoformat() for day in period.days], "moods": report.mood_by_day}
    return render(
        request,
        "dashboard/patient_report.html",
        {"report": report, "patient": patient, "chart": chart},
    )


def _patients_for_export(request):
    """The person's wards' patients, narrowed by ``ward`` and ``patient`` ids when given."""
    patients = patients_of(request.user)
    for name in ("ward", "patient"):
        value = request.GET.get(name, "")
        if value and not value.isdigit():
            raise reports.PeriodError(f"“{name}” must be a number, not {value!r}.")
        if value:
            patients = patients.filter(**{"ward_id" if name == "ward" else "pk": int(value)})
    return patients


def _export_filters(request, rows):
    """Rows of the person's wards, narrowed by ``ward`` and ``patient`` ids when given."""
    return rows.filter(patient__in=_patients_for_export(request))


def _csv_export(request, rows, time_field: str, name: str, lines, in_slices: bool = False):
    """Stream the rows of the period asked for as CSV: it starts at once, whatever its size.
    ``in_slices``: ``lines`` reads the period a slice at a time itself (it is given the
    period's bounds), so that each query is bounded by its slice alone."""
    try:
        period = reports.parse_period(request.GET, default_days=30)
        rows = _export_filters(request, rows)
    except reports.PeriodError as error:
        return HttpResponse(str(error), status=400, content_type="text/plain; charset=utf-8")
    if in_slices:
        content = lines(rows, period.start, period.end)
    else:
        rows = rows.filter(**{f"{time_field}__gte": period.start, f"{time_field}__lt": period.end})
        content = lines(rows)
    response = StreamingHttpResponse(content, content_type="text/csv; charset=utf-8")
    filename = f"rna-{name}-{period.first_day}-to-{period.last_day}.csv"
    response["Content-Disposition"] = f'attachment; filename="{filename}"'
    return response


@requires("robot.view_decision")
def decisions_csv(request):
    return _csv_export(
        request, Decision.objects.all(), "ts", "decisions", decision_rows, in_slices=True
    )


@requires("robot.view_decision")
def episodes_csv(request):
    return _csv_export(request, Episode.objects.all(), "started_at", "episodes", episode_rows)


@requires("robot.view_decision")
def minutes_csv(request):
    return _csv_export(request, MinuteRollup.objects.all(), "minute", "minutes", minute_rows)


@requires("dashboard.view_alert")
def alerts_csv(request):
    return _csv_export(request, Alert.objects.all(), "raised_at", "alerts", alert_rows)


@requires("robot.view_observation")
def patient_fhir(request, pk):
    patient = get_object_or_404(patients_of(request.user), pk=pk)
    try:
        period = reports.parse_period(request.GET, default_days=30)
    except reports.PeriodError as error:
        return JsonResponse({"error": str(error)}, status=400)
    response = StreamingHttpResponse(
        fhir_bundle_chunks(patient, period.start, period.end),
        content_type="application/fhir+json",
    )
    filename = f"rna-{patient.hospital_id}-{period.first_day}-to-{period.last_day}.fhir.json"
    response["Content-Disposition"] = f'attachment; filename="{filename}"'
    return response


@requires("robot.view_observation")
def fhir_bulk_manifest(request):
    """FHIR Bulk Data: where the export's NDJSON file of each resource type is, for the
    period and the wards or patient asked for (``from``, ``to``, ``ward``, ``patient``)."""
    try:
        reports.parse_period(request.GET, default_days=30)
        _patients_for_export(request)
    except reports.PeriodError as error:
        return JsonResponse({"error": str(error)}, status=400)
    query = request.GET.urlencode()

    def output_url(kind: str) -> str:
        url = reverse("dashboard-fhir-bulk-file", args=[kind])
        return request.build_absolute_uri(f"{url}?{query}" if query else url)

    return JsonResponse(bulk_manifest(request.build_absolute_uri(), output_url, timezone.now()))


@requires("robot.view_observation")
def fhir_bulk_file(request, kind):
    """One resource type's NDJSON, streamed, each line a validated FHIR R5 resource."""
    if kind not in BULK_TYPES:
        raise Http404(f"No such resource type in the export: {kind}")
    try:
        period = reports.parse_period(request.GET, default_days=30)
        patients = _patients_for_export(request)
    except reports.PeriodError as error:
        return HttpResponse(str(error), status=400, content_type="text/plain; charset=utf-8")
    lines = bulk_lines(kind, patients, period.start, period.end)
    response = StreamingHttpResponse(lines, content_type="application/fhir+ndjson")
    response["Content-Disposition"] = f'attachment; filename="{kind}.ndjson"'
    return response
