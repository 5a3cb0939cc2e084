"""What the robot does because of a decision: change its face, record, reassure the patient,
and tell the people listening."""

from django.db import transaction

from robot import events
from robot.behaviour.recording import keep_or_discard_frame
from robot.link.commands import issue
from robot.models import Decision, RobotCommand

CALL_MESSAGE = "I have asked a nurse to come and see you."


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


def act(decision: Decision) -> None:
    """Inside the decision's transaction: keep or drop its frame, command the robot, and
    announce it (the dashboard turns a call into an alert in the same transaction; the ward's
    browsers hear of the decision once it is committed)."""
    keep_or_discard_frame(decision.observation, decision)
    commands_for_decision(decision)
    events.decision_made.send(sender=Decision, decision=decision)
    transaction.on_commit(lambda: events.announce_decision(decision))
