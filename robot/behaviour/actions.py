"""What the robot does because of a decision: change its face, record, reassure the patient,
and tell the people listening."""

import math

from django.db import transaction

from robot import events
from robot.link.commands import issue
from robot.models import Decision, RobotCommand

CALL_MESSAGE = "I have asked a nurse to come and see you."
# What a patient's timeline on the ward's pages draws: two points a second is smooth at the
# pages' widths, and a tenth of what ten robots at 5 frames a second would otherwise send.
TIMELINE_POINTS_PER_S = 2


def commands_for_decision(decision) -> list[RobotCommand]:
    """What the robot must do because of a decision: change face, record, reassure."""
    changes = decision.changes
    robot = decision.robot
    issued = []
    if "smile" in changes:
        issued.append(
            issue(robot, "express", {"expression": decision.expression}, decision=decision)
        )
    if "record" in changes:
        action = "start" if changes["record"] == "started" else "stop"
        issued.append(issue(robot, "record", {"action": action}, decision=decision))
    if changes.get("call") == "started":
        # The robot stays still while the nurses come; it tells the patient they are coming.
        issued.append(issue(robot, "speak", {"text": CALL_MESSAGE}, decision=decision))
    return issued


def act(decision: Decision, announce: bool = True) -> None:
    """Inside the decision's transaction: command the robot and tell the ward (the dashboard
    turns a call into an alert in the same transaction; with ``announce`` the ward's pages get
    the decision's timeline point once it is committed)."""
    commands_for_decision(decision)
    events.decision_made.send(sender=Decision, decision=decision)
    if announce:
        transaction.on_commit(lambda: events.announce_decision(decision))


def worth_drawing(decision: Decision, applied_before, episode_began_with: int | None) -> bool:
    """Whether the ward's pages should hear of the decision: each patient's timeline gets at
    most ``TIMELINE_POINTS_PER_S`` points a second of the robot's time, so a ward of robots
    at 5 frames a second does not flood every nurse's browser; a decision that changes what the
    robot does, or begins a new episode of the patient's state, is always sent."""
    if decision.changes or episode_began_with == decision.pk or applied_before is None:
        return True
    return _slot(decision.ts) != _slot(applied_before)


def _slot(ts) -> int:
    return math.floor(ts.timestamp() * TIMELINE_POINTS_PER_S)
