"""Celery tasks of the robot app. Bodies stay short over plain functions that tests call."""

import socket

from celery import shared_task
from django.utils import timezone


@shared_task(name="robot.ping")
def ping() -> dict:
    """Answer from whichever worker takes it: the round trip an operator's health check makes."""
    return {"worker": socket.gethostname(), "at": timezone.now().isoformat()}
