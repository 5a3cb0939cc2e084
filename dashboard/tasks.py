from celery import shared_task

from dashboard.alerts import sweep


# Not acks_late: a sweep lost with its worker is the next sweep's work, seconds later, and a
# worker holds no unacknowledged message for it while it waits for the next task.
@shared_task(name="dashboard.sweep_alerts")
def sweep_alerts() -> dict[str, int]:
    """Every few seconds from celery beat: fires the escalations and re-alerts that are due."""
    return sweep()
