from django.urls import path

from dashboard.workbench import views

urlpatterns = [
    path("", views.home, name="workbench-home"),
    path("drafts/new/", views.draft_new, name="workbench-draft-new"),
    path("drafts/<int:pk>/", views.draft_page, name="workbench-draft"),
    path("drafts/<int:pk>/state.json", views.draft_state, name="workbench-draft-state"),
    path("drafts/<int:pk>/validate/", views.draft_validate, name="workbench-draft-validate"),
    path("drafts/<int:pk>/rules/", views.draft_rules, name="workbench-draft-rules"),
    path("drafts/<int:pk>/terms/", views.draft_terms, name="workbench-draft-terms"),
    path("drafts/<int:pk>/variables/", views.draft_variables, name="workbench-draft-variables"),
    path("drafts/<int:pk>/labels/", views.draft_labels, name="workbench-draft-labels"),
    path("drafts/<int:pk>/sandbox/", views.draft_sandbox, name="workbench-draft-sandbox"),
    path("drafts/<int:pk>/surface.json", views.draft_surface, name="workbench-draft-surface"),
    path("drafts/<int:pk>/save/", views.draft_save, name="workbench-draft-save"),
    path(
        "drafts/<int:pk>/export.<str:fmt>",
        views.draft_export,
        name="workbench-draft-export",
    ),
    path("drafts/<int:pk>/replay/", views.replay_new, name="workbench-replay-new"),
    path("replays/<int:pk>/", views.replay_page, name="workbench-replay"),
    path("replays/<int:pk>.json", views.replay_status, name="workbench-replay-status"),
    path("import/", views.import_file, name="workbench-import"),
    path("versions/diff/", views.version_diff, name="workbench-diff"),
    path(
        "versions/<int:pk>/export.<str:fmt>",
        views.version_export,
        name="workbench-version-export",
    ),
    path("versions/<int:pk>/activate/", views.version_activate, name="workbench-version-activate"),
    path("weights/", views.weights_page, name="workbench-weights"),
    path("weights/<int:pk>/", views.weight_profile, name="workbench-weight-profile"),
    path("weights/changes/<int:pk>/revert/", views.weight_revert, name="workbench-weight-revert"),
    path("audit/", views.audit_log, name="workbench-audit"),
]
