"""What the robot does because of a decision: change its face, record, reassure the patient."""

from robot.link.commands import issue
from robot.models import RobotCommand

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
