"""The one place that announces what happened to the people and robots listening.

Groups: ``ward-<id>`` for every nurse's browser on a ward, ``person-<id>`` for every page
one person has open, ``robot-<id>`` for a robot's own connection. Callers pass ids and
JSON-ready data; this module builds the messages.
"""

from asgiref.sync import async_to_sync
from channels.layers import get_channel_layer
from django.dispatch import Signal

from robot.perception.fusion import negative_share
from robot.vocabulary import MODALITIES


def ward_group(ward_id: int) -> str:
    return f"ward-{ward_id}"


def person_group(user_id: int) -> str:
    """Every browser a person has open on the dashboard, whichever ward it shows."""
    return f"person-{user_id}"


def robot_group(robot_id: int) -> str:
    return f"robot-{robot_id}"


def ward_message(kind: str, data: dict) -> dict:
    return {"type": "ward.update", "payload": {"kind": kind, "data": data}}


async def notify_ward_async(ward_id: int, kind: str, data: dict) -> None:
    await get_channel_layer().group_send(ward_group(ward_id), ward_message(kind, data))


def notify_ward(ward_id: int, kind: str, data: dict) -> None:
    """Tell every browser watching the ward, e.g. ``notify_ward(3, "robot.online", {...})``."""
    async_to_sync(notify_ward_async)(ward_id, kind, data)


def notify_person(user_id: int, kind: str, data: dict) -> None:
    """Tell one person on every dashboard page they have open (an escalation to them)."""
    async_to_sync(get_channel_layer().group_send)(person_group(user_id), ward_message(kind, data))


# Sent inside the transaction that stores a decision, so a receiver (the dashboard's alerts)
# commits or rolls back with it: no call is lost between the robot and the nurses.
decision_made = Signal()


def mood_of(valence: float | None) -> str:
    """The patient's emotion state in words, for the ward's cards (never colour alone)."""
    if valence is None:
        return "not read"
    if valence <= -0.3:
        return "distressed"
    if valence >= 0.3:
        return "content"
    return "calm"


def decision_summary(decision) -> dict:
    return {
        "mood": mood_of(decision.perception.get("valence")),
        "decision": decision.pk,
        "patient": decision.patient_id,
        "robot": decision.robot_id,
        "ts": decision.ts.isoformat(),
        "valence": decision.perception.get("valence"),
        "appraisal": decision.appraisal,
        "actions": decision.actions,
        "expression": decision.expression,
        "call_raised": decision.call_raised,
        "changes": decision.changes,
        # Each modality's own reading, for the timeline's per-modality curves.
        "negative": {
            modality: negative_share(decision.observation.emotions.get(modality))
            for modality in MODALITIES
        },
    }


def announce_decision(decision) -> None:
    """After commit: the ward's browsers get the new timeline point."""
    notify_ward(decision.patient.ward_id, "decision", decision_summary(decision))


def robot_command_message(command_key: str) -> dict:
    return {"type": "robot.command", "command": command_key}


def send_robot_command(robot_id: int, command_key: str) -> None:
    """Tell the robot's connection (wherever it is served) to send this stored command."""
    async_to_sync(get_channel_layer().group_send)(
        robot_group(robot_id), robot_command_message(command_key)
    )


def notify_robot(robot_id: int, code: str, message: str, observation_id: int) -> None:
    """Tell the robot what became of one of its observations (a ``notice``, PROTOCOL.md):
    e.g. ``notify_robot(7, "shed", "shed under load: ...", 1234)``."""
    async_to_sync(get_channel_layer().group_send)(
        robot_group(robot_id),
        {"type": "robot.notice", "code": code, "message": message, "observation": observation_id},
    )


def check_robot_link() -> None:
    """Raise when the channel layer cannot be reached (Redis down): a message to a group that
    no socket is in, so nothing is delivered anywhere."""
    async_to_sync(get_channel_layer().group_send)("robot-link-check", {"type": "link.check"})


def revoke_robot(robot_id: int) -> None:
    """The robot's token changed: its open sockets signed in with the old one close."""
    async_to_sync(get_channel_layer().group_send)(robot_group(robot_id), {"type": "robot.revoked"})


async def announce_presence(ward_id: int, robot_id: int, name: str, online: bool) -> None:
    kind = "robot.online" if online else "robot.offline"
    await notify_ward_async(ward_id, kind, {"robot": robot_id, "name": name})
