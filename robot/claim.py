"""Which frames a worker reads next: the visits' turns, shared fairly, and overload shed.

A frame takes tens of milliseconds to read and decide. When robots send more than the workers
can read, two policies decide what happens, here and only here:

- **Fairness.** The visits with frames waiting take turns: the one served longest ago goes
  first, so every robot's patient gets an equal share of the workers whatever the timing of
  its frames (``VisitState.served_at``). A turn takes one frame of the visit, its oldest, so
  a visit's frames are decided in the robot's order.
- **Latest wins.** A visit keeps at most ``WAITING_FRAMES_PER_ROBOT`` frames waiting: when
  its turn comes with more, the oldest are shed first. Each shed frame keeps its readings and
  the reason, gets no decision, and its task ends at once; cognition goes on from the newer
  ones (its appraisal integrates over the robots' own timestamps, so fewer frames read means a
  coarser, not a wrong, state). What was decided, a nurse call among it, is never shed.

On PostgreSQL a turn holds its visit's memory row until the worker's decisions commit: other
workers pass over it (SKIP LOCKED) and serve other visits, so one visit is read by one worker
at a time and no worker waits while another has work it could take. On SQLite tasks run one
at a time in process, and a transaction held over the reading would stop every robot's frames
from being stored meanwhile: there a turn takes no lock.
"""

import logging
from dataclasses import dataclass
from functools import partial

from django.db import connection, transaction
from django.db.models import F
from django.utils import timezone

from robot import events
from robot.behaviour.recording import is_recording
from robot.models import Observation, VisitState

logger = logging.getLogger(__name__)

# A second of frames at the usual 5 fps: a worker that stalls for up to a second (one starting
# cold, loading its models) sheds nothing; a lasting overload keeps each robot a second behind.
WAITING_FRAMES_PER_ROBOT = 5


@dataclass
class Turn:
    """One visit's turn: its memory row and the frame to read and decide now."""

    state: VisitState
    observation: Observation


def locks_rows() -> bool:
    return connection.features.has_select_for_update_skip_locked


def take_turns(limit: int, own_visit_id: int | None = None) -> list[Turn]:
    """Up to ``limit`` turns, one per visit with a frame waiting, served longest ago first.

    Call it inside a transaction on PostgreSQL: the turns' rows stay locked until it ends.
    When nothing else can be taken and another worker holds ``own_visit_id``, wait for it:
    that worker is deciding an earlier frame of the visit.
    """
    waiting = Observation.objects.filter(status=Observation.Status.PENDING).values("visit_id")
    states = (
        VisitState.objects.select_related("episode")
        .filter(visit_id__in=waiting)
        .order_by(F("served_at").asc(nulls_first=True), "pk")
    )
    if locks_rows():
        states = states.select_for_update(skip_locked=True, of=("self",))
    chosen = list(states[:limit])
    if not chosen and own_visit_id is not None and locks_rows():
        own = VisitState.objects.select_related("episode").select_for_update(of=("self",))
        chosen = list(own.filter(visit_id=own_visit_id))
    turns = []
    for state in chosen:
        observation = next_frame(state)
        if observation is not None:
            turns.append(Turn(state, observation))
    return turns


def next_frame(state: VisitState) -> Observation | None:
    """The visit's oldest frame still waiting, once those beyond the newest few are shed."""
    newest = list(
        Observation.objects.select_related("visit__patient", "robot", "session")
        .filter(visit_id=state.visit_id, status=Observation.Status.PENDING)
        .order_by("-ts", "-pk")[: WAITING_FRAMES_PER_ROBOT + 1]
    )
    # One query when the visit keeps up; the backlog is counted and shed only when it does not.
    if len(newest) > WAITING_FRAMES_PER_ROBOT:
        shed_backlog(state.visit_id)
        newest = newest[:WAITING_FRAMES_PER_ROBOT]
    return newest[-1] if newest else None


def shed_backlog(visit_id: int, keep: int = WAITING_FRAMES_PER_ROBOT) -> list[int]:
    """Shed the visit's waiting observations beyond the newest ``keep``; their ids."""
    waiting = Observation.objects.filter(visit_id=visit_id, status=Observation.Status.PENDING)
    newest = waiting.order_by("-ts", "-pk").values_list("pk", flat=True)[:keep]
    shed = list(
        waiting.exclude(pk__in=list(newest)).values_list("pk", "frame", "audio", "robot_id")
    )
    if not shed:
        return []
    reason = f"shed under load: {keep} newer frames of the robot were waiting"
    ids = [pk for pk, *_ in shed]
    Observation.objects.filter(pk__in=ids).update(status=Observation.Status.SHED, refusal=reason)
    # The robot hears which of its observations were shed once that is committed.
    for pk, _, _, robot_id in shed:
        notice = partial(events.notify_robot, robot_id, "shed", reason, pk)
        transaction.on_commit(notice, robust=True)
    # A frame is kept only in a consenting patient's recording; a shed one is never read, and
    # the sound is never kept.
    keep_frames = is_recording(visit_id)
    names = [audio for _, _, audio, _ in shed if audio]
    cleared = {"audio": ""}
    if not keep_frames:
        names += [frame for _, frame, _, _ in shed if frame]
        cleared["frame"] = ""
    if names:
        Observation.objects.filter(pk__in=ids).update(**cleared)
        transaction.on_commit(lambda: _delete_files(names))
    logger.debug("visit %s: %d waiting observations shed", visit_id, len(shed))
    return ids


def served(state: VisitState) -> None:
    """Note that the visit has had its turn: it goes to the back of the line."""
    VisitState.objects.filter(pk=state.pk).update(served_at=timezone.now())


def _delete_files(names: list[str]) -> None:
    storage = Observation._meta.get_field("frame").storage
    for name in names:
        storage.delete(name)
