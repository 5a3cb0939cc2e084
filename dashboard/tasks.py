from celery import shared_task

from dashboard.alerts import escalate, escalate_overdue


@shared_task(name="dashboard.escalate_alert", acks_late=True)
def escalate_alert(alert_id: int) -> bool:
    """Escalate one alert if still unacknowledged; running it twice escalates it once."""
    return escalate(alert_id)


@shared_task(name="dashboard.escalate_overdue_alerts", acks_late=True)
def escalate_overdue_alerts() -> int:
    """Every few seconds from celery beat: catches alerts whose own timer was lost."""
    return escalate_overdue()
