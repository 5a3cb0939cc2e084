"""Celery tasks of the robot app. Bodies stay short over plain functions that tests call."""

import socket

from celery import shared_task
from django.db import DatabaseError
from django.utils import timezone

from robot.approach import guide
from robot.cognition.pipeline import decide
from robot.perception.worker import perceive
from robot.recording import purge_expired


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
    """Perceive and decide on one stored observation; safe to run again (acks_late)."""
    guide(observation_id)
    decision = decide(observation_id, perceive(observation_id))
    return decision.pk if decision else None


@shared_task(name="robot.purge_recordings")
def purge_recordings() -> int:
    """Delete recorded frames past the retention period (run daily, e.g. by celery beat)."""
    return purge_expired()
