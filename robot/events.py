"""The one place that announces what happened to the people and robots listening.

Groups: ``ward-<id>`` for every nurse's browser on a ward, ``robot-<id>`` for a robot's
own connection. Callers pass ids and JSON-ready data; this module builds the messages.
"""

from asgiref.sync import async_to_sync
from channels.layers import get_channel_layer


def ward_group(ward_id: int) -> str:
    return f"ward-{ward_id}"


def robot_group(robot_id: int) -> str:
    return f"robot-{robot_id}"


def ward_message(kind: str, data: dict) -> dict:
    return {"type": "ward.update", "payload": {"kind": kind, "data": data}}


async def notify_ward_async(ward_id: int, kind: str, data: dict) -> None:
    await get_channel_layer().group_send(ward_group(ward_id), ward_message(kind, data))


def notify_ward(ward_id: int, kind: str, data: dict) -> None:
    """Tell every browser watching the ward, e.g. ``notify_ward(3, "robot.online", {...})``."""
    async_to_sync(notify_ward_async)(ward_id, kind, data)
