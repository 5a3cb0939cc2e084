"""Celery tasks of the robot app. Bodies stay short over plain functions that tests call."""

import logging
import socket

from celery import shared_task
from django.db import DatabaseError
from django.utils import timezone

from robot import history, pipeline
from robot.behaviour.recording import purge_expired
from robot.recovery import requeue_stranded
from robot.task_queue import enqueue

logger = logging.getLogger(__name__)

KEEP_HISTORY_BUDGET_S = 3.0


@shared_task(name="robot.ping")
def ping() -> dict:
    """Answer from whichever worker takes it: the round trip an operator's health check makes."""
    return {"worker": socket.gethostname(), "at": timezone.now().isoformat()}


@shared_task(
    name="robot.perception.process_observation",
    acks_late=True,
    reject_on_worker_lost=True,
    autoretry_for=(DatabaseError,),
    max_retries=5,
    retry_backoff=0.5,
    retry_backoff_max=10,
    retry_jitter=True,
)
def process_observation(observation_id: int) -> int | None:
    """Serve a round of the visits' turns while the observation waits (robot.pipeline); safe to
    run again (acks_late). Runs again itself, behind the others, while its observation waits.

    A shed or decided observation ends here at once.
    """
    try:
        decision, waiting = pipeline.run(observation_id)
    except DatabaseError as error:
        # Nothing of the decision was kept (one transaction); the retry decides it afresh.
        logger.warning(
            "observation %s: the database failed (%s); the task is retried",
            observation_id,
            (str(error).strip() or type(error).__name__).splitlines()[0],
        )
        raise
    if waiting:
        enqueue(process_observation, observation_id)
        # In process the next run may already have decided it.
        decision = pipeline.decision_of(observation_id)
    return decision.pk if decision else None


@shared_task(name="robot.requeue_stranded_observations")
def requeue_stranded_observations() -> int:
    """Send observations left waiting with no task to the workers again (run by celery beat)."""
    return requeue_stranded(process_observation)


@shared_task(name="robot.purge_recordings")
def purge_recordings() -> int:
    """Delete recorded frames past the retention period (run daily, e.g. by celery beat)."""
    return purge_expired()


@shared_task(name="robot.keep_history")
def keep_history() -> dict:
    """Roll the settled minutes up and remove raw records past retention (celery beat)."""
    # Short runs: in process the alert sweep waits behind it on the same thread.
    return history.keep_history(budget_s=KEEP_HISTORY_BUDGET_S)
