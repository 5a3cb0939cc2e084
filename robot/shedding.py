"""Overload: when a robot's frames arrive faster than the workers read them, latest wins.

A frame takes tens of milliseconds to read. A ward that fills up, or workers slow to start,
fall behind the robots, and a patient's state is then better read from the newest frames than
from the oldest. So when a robot's observation is stored while more than
``WAITING_FRAMES_PER_ROBOT`` of its observations are still waiting, the oldest waiting ones
are shed: each keeps its readings and the reason, gets no decision, and its queued task ends
at once. Each robot then has at most that many frames in front of the workers, whatever the
load, and cognition goes on from the newest (its appraisal integrates over the robot's own
timestamps, so fewer frames read means a coarser, not a wrong, state).

What is being decided is never shed: a decision holds its observation's row lock, and
shedding passes over locked rows (on SQLite, where a write locks the whole database, the two
take turns). What is decided, a nurse call among it, is no longer waiting, so it never is.
"""

import logging
from contextlib import contextmanager
from functools import partial

from django.db import connection, transaction

from robot import events
from robot.cognition.pipeline import decide
from robot.models import Decision, Observation, Visit

logger = logging.getLogger(__name__)

# A second of frames at the usual 5 fps: a worker that stalls for up to a second (one starting
# cold, loading its models) sheds nothing; a lasting overload keeps each robot a second behind.
WAITING_FRAMES_PER_ROBOT = 5


def shed_backlog(robot_id: int, keep: int | None = None) -> int:
    """Shed the robot's oldest waiting observations beyond the newest ``keep``; how many.

    Call it inside the transaction that stores a new observation of the robot.
    """
    keep = WAITING_FRAMES_PER_ROBOT if keep is None else keep
    waiting = list(
        Observation.objects.select_for_update(skip_locked=True)
        .filter(robot_id=robot_id, status=Observation.Status.PENDING)
        .order_by("-ts", "-pk")
        .values_list("pk", "visit_id", "frame")
    )
    shed = waiting[keep:]
    if not shed:
        return 0
    reason = f"shed under load: {keep} newer frames of the robot were waiting"
    Observation.objects.filter(
        pk__in=[pk for pk, _, _ in shed], status=Observation.Status.PENDING
    ).update(status=Observation.Status.SHED, refusal=reason)
    for pk, _, _ in shed:
        notice = partial(events.notify_robot, robot_id, "shed", reason, pk)
        transaction.on_commit(notice, robust=True)
    # A frame is kept only in a consenting patient's recording; a shed one is never read.
    recording = {visit_id: _recording(visit_id) for visit_id in {v for _, v, _ in shed}}
    discarded = [(pk, name) for pk, visit_id, name in shed if name and not recording[visit_id]]
    if discarded:
        Observation.objects.filter(pk__in=[pk for pk, _ in discarded]).update(frame="")
        names = [name for _, name in discarded]
        transaction.on_commit(lambda: _delete_files(names))
    logger.debug("robot %s: %d waiting observations shed", robot_id, len(shed))
    return len(shed)


def _recording(visit_id: int) -> bool:
    visit = Visit.objects.select_related("patient").get(pk=visit_id)
    if not visit.patient.consent_to_recording:
        return False
    if visit.recording_requested:
        return True
    last = (
        Decision.objects.filter(visit_id=visit_id)
        .order_by("-ts")
        .values_list("actions", flat=True)
        .first()
    )
    return "record_data" in (last or [])


def _delete_files(names: list[str]) -> None:
    storage = Observation._meta.get_field("frame").storage
    for name in names:
        storage.delete(name)


@contextmanager
def reading(observation_id: int):
    """While a worker reads and decides an observation, newer frames do not shed it.

    Workers take the oldest task first, which is the robot's oldest waiting frame, the next to
    be shed: without this, an overloaded worker would read frames only to see them shed. Its
    row lock, which shedding passes over, marks it; only where the database has row locks
    that others can pass over (PostgreSQL): on SQLite one transaction held over the reading
    would stop every robot's frames from being stored meanwhile.
    """
    if not connection.features.has_select_for_update_skip_locked:
        yield
        return
    with transaction.atomic():
        list(Observation.objects.select_for_update().filter(pk=observation_id).values_list("pk"))
        yield


def decide_unless_shed(observation_id: int, perceived=None) -> Decision | None:
    """The observation's decision, or None when it was shed (also while it was being read)."""
    with transaction.atomic():
        status = (
            Observation.objects.select_for_update()
            .filter(pk=observation_id)
            .values_list("status", flat=True)
            .first()
        )
        if status == Observation.Status.SHED:
            return None
        return decide(observation_id, perceived)
