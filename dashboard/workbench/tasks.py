"""The workbench's Celery task: a replay, long enough that the page must not wait for it."""

from celery import shared_task

from dashboard.workbench.replay import fail_abandoned, run


@shared_task(name="dashboard.workbench.replay")
def replay_draft(run_id: int) -> str | None:
    """Replay one stored run; its progress and result are kept on the run."""
    return run(run_id)


@shared_task(name="dashboard.workbench.fail_abandoned_replays")
def fail_abandoned_replays() -> int:
    """Every minute from celery beat: a replay whose worker died is marked failed."""
    return fail_abandoned()
