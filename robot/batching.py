"""Several robots' frames read together, their faces through the expression network at once.

A worker that takes a robot's frame also takes the frame that each other robot has waiting
next, when there is one, up to ``settings.PERCEPTION_BATCH`` frames in all. The network reads
a batch of faces for less per face than one at a time (``bench_perception`` prints both), so
one reader serving a busy ward keeps up with more robots. A quiet ward has nothing waiting:
each frame is read alone and at once, and nothing ever waits for a batch to fill.

Only each robot's *next* frame joins: cognition decides a visit's frames in the robot's order
(it refuses an older frame after a newer one), and a robot's later frames need what its
earlier ones perceived. A frame that another worker is reading is passed over.

The worker decides the frames it took; their own tasks, when a worker takes them, find them
decided and end. On PostgreSQL each frame of a batch holds two locks until the batch's
decisions commit: its row lock, which shedding passes over (robot.shedding), and an advisory
lock that says "being read". A worker that takes such a frame's own task meanwhile does not
wait for the batch: the task is retried a little later, and finds the frame decided or, had
the batch's worker died, still waiting, and reads it. A worker that takes a robot's later
frame waits for the batch holding its earlier one. The advisory locks' keys are observation
ids; RNA takes no other advisory locks.

Several worker processes on one machine's CPUs already read frames in parallel, and a batch
taken by one leaves the others less to do: there ``PERCEPTION_BATCH`` defaults to 1. In
process (one task thread) it defaults to 8. On SQLite, where tasks run one at a time in
process, there are no locks to take.
"""

import logging
from contextlib import contextmanager

from django.conf import settings
from django.db import DatabaseError, connection, transaction
from django.db.models import OuterRef, Subquery

from robot.behaviour.approach import guide
from robot.models import Decision, Observation
from robot.perception.worker import perceive_together
from robot.shedding import decide_unless_shed, reading

logger = logging.getLogger(__name__)


class BeingRead(Exception):
    """Another worker is reading the observation with its batch; try again a little later."""


def read_and_decide(observation_id: int, batch_size: int | None = None) -> Decision | None:
    """Perceive and decide the observation, and the other robots' next waiting frames with it.

    Returns the observation's own decision: None when it was shed or has nothing to decide.
    Raises ``BeingRead`` when another worker's batch holds it.
    """
    batch_size = settings.PERCEPTION_BATCH if batch_size is None else batch_size
    status = Observation.objects.filter(pk=observation_id).values_list("status", flat=True).first()
    if status != Observation.Status.PENDING:
        # Shed, refused, or decided in another's batch: under overload most tasks end here,
        # so they end at the cost of one query.
        return Decision.objects.filter(observation_id=observation_id).first()
    with reading_together(observation_id, batch_size) as batch:
        for each in batch:
            guide(each)
        perceived = perceive_together(batch)
        decision = decide_unless_shed(observation_id, perceived.get(observation_id))
        for companion in batch[1:]:
            _decide_companion(companion, perceived.get(companion))
    return decision


def _decide_companion(observation_id: int, perceived) -> None:
    """A frame that joined the batch fails alone: it stays waiting for its own task, which
    meets the fault again and reports it; the batch's other decisions stand."""
    try:
        decide_unless_shed(observation_id, perceived)
    except DatabaseError:
        # The database, not the frame: the whole task is retried (nothing was committed).
        raise
    except Exception:
        logger.exception(
            "observation %s, read in a batch, could not be decided; left to its own task",
            observation_id,
        )


@contextmanager
def reading_together(observation_id: int, batch_size: int):
    """Hold the observation and up to ``batch_size - 1`` others to read and decide; yields
    their ids, ``observation_id`` first."""
    observation = Observation.objects.filter(pk=observation_id).values("robot_id", "ts").first()
    if observation is None:
        yield [observation_id]
        return
    robot_id, ts = observation["robot_id"], observation["ts"]
    if not connection.features.has_select_for_update_skip_locked:
        yield [observation_id, *_next_frames_of_other_robots(robot_id, batch_size - 1)]
        return
    with transaction.atomic():
        if not _claim(observation_id):
            raise BeingRead(f"observation {observation_id} is being read by another worker")
        _wait_for_earlier_frames(robot_id, ts)
        with reading(observation_id):
            yield [observation_id, *_next_frames_of_other_robots(robot_id, batch_size - 1)]


def _wait_for_earlier_frames(robot_id: int, ts) -> None:
    """Wait while another worker reads a frame of the robot from before ``ts``.

    A worker passes quickly over the frames another one batched (their tasks are retried),
    and can then take the robot's next frame while its earlier one is still being read:
    decided first, the later frame would make cognition refuse the earlier one. Their row
    locks are released when the other batch commits. A worker only ever waits for an older
    frame of its own frame's robot, so no two workers can wait for each other in a circle.
    """
    list(
        Observation.objects.select_for_update()
        .filter(robot_id=robot_id, status=Observation.Status.PENDING, ts__lt=ts)
        .values_list("pk")
    )


def _next_frames_of_other_robots(robot_id: int, limit: int) -> list[int]:
    """Each other robot's next waiting frame, oldest first, that no other worker is reading."""
    if limit < 1:
        return []
    next_of_its_robot = (
        Observation.objects.filter(robot_id=OuterRef("robot_id"), status=Observation.Status.PENDING)
        .order_by("ts", "pk")
        .values("pk")[:1]
    )
    waiting = (
        Observation.objects.filter(
            status=Observation.Status.PENDING, pk=Subquery(next_of_its_robot)
        )
        .exclude(robot_id=robot_id)
        .exclude(frame="")
        .order_by("ts", "pk")
    )
    if not connection.features.has_select_for_update_skip_locked:
        return list(waiting.values_list("pk", flat=True)[:limit])
    # A frame another worker holds is passed over (row lock), and so is one whose own task a
    # worker has just taken (advisory lock).
    locked = waiting.select_for_update(skip_locked=True)
    return [pk for pk in locked.values_list("pk", flat=True)[:limit] if _claim(pk)]


def _claim(observation_id: int) -> bool:
    """Mark the observation as being read, until the transaction ends; False when it is."""
    with connection.cursor() as cursor:
        cursor.execute("SELECT pg_try_advisory_xact_lock(%s)", [observation_id])
        return bool(cursor.fetchone()[0])
