"""Observations left waiting with no task on its way to read them are sent to the workers again.

An observation is stored and its task sent in one step, but the task can still be lost: the
broker was down when the frame arrived (the robot got ``server_error``, and the observation
was kept), its retries ran out while the database kept failing, or a batch's worker died and
the frame's own task had used up its retries waiting for it. Without this the observation would
wait for ever and its patient's readings would never reach a decision.

The beat calls ``requeue_stranded`` every ``STRANDED_AFTER_S``: each observation still waiting
that long after it was stored gets a new task. A task sent twice is harmless: the second finds
the observation decided and ends (robot.pipeline). Shedding keeps at most a few observations
of each robot waiting, so the sweep stays small even after a long outage; and one older than
what its visit has already decided is refused by cognition, which says why.
"""

import datetime
import logging

from django.utils import timezone

from robot.models import Observation
from robot.task_queue import enqueue

logger = logging.getLogger(__name__)

# Far longer than a frame waits in a healthy queue (shedding keeps it under about a second).
STRANDED_AFTER_S = 30
# The most sent again in one sweep; the next sweep sends the rest.
MOST_PER_SWEEP = 500


def requeue_stranded(task, now: datetime.datetime | None = None) -> int:
    """Send ``task`` (robot.tasks.process_observation) for each observation waiting since
    ``STRANDED_AFTER_S`` ago; how many."""
    cutoff = (now or timezone.now()) - datetime.timedelta(seconds=STRANDED_AFTER_S)
    stranded = list(
        Observation.objects.filter(status=Observation.Status.PENDING, received_at__lt=cutoff)
        .order_by("ts", "pk")
        .values_list("pk", flat=True)[:MOST_PER_SWEEP]
    )
    for observation_id in stranded:
        enqueue(task, observation_id)
    if stranded:
        logger.warning(
            "%d observations had waited over %d s with no task; sent to the workers again",
            len(stranded),
            STRANDED_AFTER_S,
        )
    return len(stranded)
