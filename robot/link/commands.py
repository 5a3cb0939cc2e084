"""Commands to robots: validated, stored, sent once committed, and acknowledged by the robot."""

import datetime

from django.db import transaction
from django.utils import timezone

from robot import events
from robot.link.protocol import COMMAND_TTL_S, DEFAULT_COMMAND_TTL_S, command_args, new_message_id
from robot.models import Robot, RobotCommand, Visit

MAX_DRIVE_HOLD_S = 5.0


class NotSent(Exception):
    """The robot link could not take the command (its channel layer, Redis, is down)."""


def issue(
    robot,
    name: str,
    args: dict | None = None,
    *,
    hold_s: float | None = None,
    decision=None,
    by=None,
    send: bool = True,
) -> RobotCommand:
    """Store a command for ``robot`` and send it when the transaction commits.

    ``hold_s`` keeps a drive command in force (resent about 5 times a second) for that long.
    Raises ``ValueError`` naming the problem for an unknown command or bad arguments.
    ``send=False`` leaves sending to the caller (``issue_now``).
    """
    clean = command_args(name, args or {})
    now = timezone.now()
    ttl = COMMAND_TTL_S.get(name, DEFAULT_COMMAND_TTL_S)
    hold_until = None
    if name == "drive":
        hold = min(MAX_DRIVE_HOLD_S, max(0.0, hold_s or 0.0))
        hold_until = now + datetime.timedelta(seconds=hold)
    command = RobotCommand.objects.create(
        key=new_message_id(),
        robot=robot,
        name=name,
        args=clean,
        created_at=now,
        expires_at=now + datetime.timedelta(seconds=ttl),
        hold_until=hold_until,
        decision=decision,
        issued_by=by,
    )
    if name == "approach":
        # The server steers the approach frame by frame (robot.behaviour.approach) until it
        # stands in the band.
        Robot.objects.filter(pk=robot.pk).update(approach_target_cm=clean["distance_cm"])
    elif name == "stop" and by is not None:
        # A person's stop ends an approach; the approach's own stops (no face in view) do not.
        Robot.objects.filter(pk=robot.pk).update(approach_target_cm=None)
    if name == "record" and decision is None:
        # An operator's record command holds for the visit, whatever cognition decides.
        Visit.objects.filter(robot=robot, ended_at__isnull=True).update(
            recording_requested=clean["action"] == "start"
        )
    if send:
        transaction.on_commit(lambda: events.send_robot_command(robot.pk, command.key))
    return command


def issue_now(robot, name: str, args: dict | None = None, *, by) -> RobotCommand:
    """A person's command, for the page they wait on: stored only if the robot link takes it.

    ``NotSent`` when the channel layer cannot be reached: then nothing is stored. Should it
    fail between that check and the send, the command is kept as expired, so that it is
    never sent late. ``ValueError`` for a bad command, as ``issue``.
    """
    command_args(name, args or {})
    try:
        events.check_robot_link()
    except Exception as error:
        raise NotSent(f"the robot link cannot be reached ({error})") from error
    with transaction.atomic():
        command = issue(robot, name, args, by=by, send=False)
    try:
        events.send_robot_command(robot.pk, command.key)
    except Exception as error:
        RobotCommand.objects.filter(pk=command.pk).update(expires_at=command.created_at)
        raise NotSent(f"the robot link failed while sending ({error})") from error
    return command


def pending_for(robot) -> list[RobotCommand]:
    """Unacknowledged commands still in force, oldest first: resent when a robot reconnects."""
    return list(
        RobotCommand.objects.filter(
            robot=robot, acked_at__isnull=True, expires_at__gt=timezone.now()
        ).order_by("created_at")
    )


def acknowledge(robot, key: str) -> bool:
    """Record the robot's ack (a repeated one changes nothing); False for a command never sent."""
    sent = RobotCommand.objects.filter(robot=robot, key=key)
    sent.filter(acked_at__isnull=True).update(acked_at=timezone.now())
    return sent.exists()
