from django.urls import include, path
from django.views.generic import RedirectView

from dashboard import views
from dashboard.model_quality import model_activate, model_detail, model_list

urlpatterns = [
    path("", RedirectView.as_view(pattern_name="dashboard-wards"), name="dashboard-home"),
    path("favicon.ico", views.favicon, name="favicon"),
    path("wards/", views.ward_list, name="dashboard-wards"),
    path("wards/<int:pk>/", views.ward_detail, name="dashboard-ward"),
    path("wards/<int:pk>/alarms/", views.ward_alarms, name="dashboard-ward-alarms"),
    path("patients/", views.patient_list, name="dashboard-patients"),
    path("patients/new/", views.patient_create, name="dashboard-patient-new"),
    path("patients/<int:pk>/", views.patient_detail, name="dashboard-patient"),
    path("patients/<int:pk>/edit/", views.patient_edit, name="dashboard-patient-edit"),
    path("patients/<int:pk>/timeline.json", views.patient_timeline, name="dashboard-timeline"),
    path("patients/<int:pk>/moment.json", views.patient_moment, name="dashboard-moment"),
    path(
        "patients/<int:pk>/visits/<int:visit_id>/recording/",
        views.recording,
        name="dashboard-recording",
    ),
    path("frames/<int:observation_id>.jpg", views.recorded_frame, name="dashboard-frame"),
    path("alerts/<int:pk>/acknowledge/", views.alert_acknowledge, name="dashboard-alert-ack"),
    path("alerts/<int:pk>/resolve/", views.alert_resolve, name="dashboard-alert-resolve"),
    path("patients/<int:pk>/missed-call/", views.missed_call, name="dashboard-missed-call"),
    path("patients/<int:pk>/surveys/new/", views.survey_create, name="dashboard-survey-new"),
    path("patients/<int:pk>/report/", views.patient_report, name="dashboard-patient-report"),
    path("patients/<int:pk>/fhir.json", views.patient_fhir, name="dashboard-patient-fhir"),
    path(
        "patients/<int:pk>/episodes/<int:episode>/",
        views.patient_episode,
        name="dashboard-episode",
    ),
    path("exports/decisions.csv", views.decisions_csv, name="dashboard-decisions-csv"),
    path("exports/alerts.csv", views.alerts_csv, name="dashboard-alerts-csv"),
    path("exports/episodes.csv", views.episodes_csv, name="dashboard-episodes-csv"),
    path("exports/minutes.csv", views.minutes_csv, name="dashboard-minutes-csv"),
    path("exports/fhir/$export", views.fhir_bulk_manifest, name="dashboard-fhir-bulk"),
    path("exports/fhir/<str:kind>.ndjson", views.fhir_bulk_file, name="dashboard-fhir-bulk-file"),
    path("surveys/", views.survey_summary, name="dashboard-surveys"),
    path("surveys.csv", views.survey_csv, name="dashboard-surveys-csv"),
    path("robots/", views.robot_list, name="dashboard-robots"),
    path("robots/<int:pk>/", views.robot_detail, name="dashboard-robot"),
    path("robots/<int:pk>/command/", views.robot_command, name="dashboard-robot-command"),
    path("robots/<int:pk>/token/", views.robot_token_new, name="dashboard-robot-token-new"),
    path(
        "robots/<int:pk>/token/revoke/",
        views.robot_token_revoke,
        name="dashboard-robot-token-revoke",
    ),
    path("workbench/", include("dashboard.workbench.urls")),
    path("models/", model_list, name="dashboard-models"),
    path("models/<int:pk>/", model_detail, name="dashboard-model"),
    path("models/<int:pk>/activate/", model_activate, name="dashboard-model-activate"),
]
