"""Celery tasks of the robot app. Bodies stay short over plain functions that tests call."""

import logging
import socket

from celery import shared_task
from django.db import DatabaseError
from django.utils import timezone

from robot.approach import guide
from robot.perception.worker import perceive
from robot.recording import purge_expired
from robot.shedding import decide_unless_shed, reading

logger = logging.getLogger(__name__)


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
    """Perceive and decide on one stored observation; safe to run again (acks_late).

    A shed observation (robot.shedding) ends here at once, with no decision.
    """
    try:
        with reading(observation_id):
            guide(observation_id)
            decision = decide_unless_shed(observation_id, perceive(observation_id))
    except DatabaseError as error:
        # Nothing of the decision was kept (one transaction); the retry decides it afresh.
        logger.warning(
            "observation %s: the database failed (%s); the task is retried",
            observation_id,
            (str(error).strip() or type(error).__name__).splitlines()[0],
        )
        raise
    return decision.pk if decision else None


@shared_task(name="robot.purge_recordings")
def purge_recordings() -> int:
    """Delete recorded frames past the retention period (run daily, e.g. by celery beat)."""
    return purge_expired()
