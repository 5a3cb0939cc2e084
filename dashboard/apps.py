from django.apps import AppConfig
from django.db.models.signals import post_migrate


class DashboardConfig(AppConfig):
    name = "dashboard"
    verbose_name = "Nurse and expert dashboard"

    def ready(self) -> None:
        from dashboard import receivers  # noqa: F401  (connects the alert receiver)
        from dashboard.roles import sync_roles_after_migrate

        post_migrate.connect(sync_roles_after_migrate, dispatch_uid="dashboard-sync-roles")
