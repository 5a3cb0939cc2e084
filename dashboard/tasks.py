from celery import shared_task

from dashboard.alerts import sweep


@shared_task(name="dashboard.sweep_alerts", acks_late=True)
def sweep_alerts() -> dict[str, int]:
    """Every few seconds from celery beat: fires the escalations whose due time has come."""
    return sweep()
