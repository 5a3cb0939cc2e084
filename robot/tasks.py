"""Celery tasks of the robot app. Bodies stay short over plain functions that tests call."""

import logging
import socket

from celery import shared_task
from django.db import DatabaseError
from django.utils import timezone

from robot.batching import BeingRead, read_and_decide
from robot.behaviour.recording import purge_expired
from robot.recovery import requeue_stranded

logger = logging.getLogger(__name__)

# A batch is read and decided in well under a second; its frames' own tasks look again then.
BEING_READ_RETRY_S = 1.0
BEING_READ_RETRIES = 10


@shared_task(name="robot.ping")
def ping() -> dict:
    """Answer from whichever worker takes it: the round trip an operator's health check makes."""
    return {"worker": socket.gethostname(), "at": timezone.now().isoformat()}


@shared_task(
    name="robot.perception.process_observation",
    bind=True,
    acks_late=True,
    reject_on_worker_lost=True,
    autoretry_for=(DatabaseError,),
    max_retries=5,
    retry_backoff=0.5,
    retry_backoff_max=10,
    retry_jitter=True,
)
def process_observation(self, observation_id: int) -> int | None:
    """Perceive and decide one stored observation, with other robots' waiting frames beside it
    (robot.batching); safe to run again (acks_late).

    A shed observation (robot.shedding) ends here at once, with no decision.
    """
    try:
        decision = read_and_decide(observation_id)
    except BeingRead as busy:
        # Another worker's batch is deciding it: look again once that batch is done.
        raise self.retry(
            exc=busy, countdown=BEING_READ_RETRY_S, max_retries=BEING_READ_RETRIES
        ) from busy
    except DatabaseError as error:
        # Nothing of the decision was kept (one transaction); the retry decides it afresh.
        logger.warning(
            "observation %s: the database failed (%s); the task is retried",
            observation_id,
            (str(error).strip() or type(error).__name__).splitlines()[0],
        )
        raise
    return decision.pk if decision else None


@shared_task(name="robot.requeue_stranded_observations")
def requeue_stranded_observations() -> int:
    """Send observations left waiting with no task to the workers again (run by celery beat)."""
    return requeue_stranded(process_observation)


@shared_task(name="robot.purge_recordings")
def purge_recordings() -> int:
    """Delete recorded frames past the retention period (run daily, e.g. by celery beat)."""
    return purge_expired()
