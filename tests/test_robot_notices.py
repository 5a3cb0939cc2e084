"""What the robot is told: notices about its stored observations, and every code the server
can send documented in PROTOCOL.md (and every documented one real)."""

import re
from pathlib import Path

import pytest
from channels.db import database_sync_to_async
from django.conf import settings

from robot import events, pipeline
from robot.claim import WAITING_FRAMES_PER_ROBOT
from robot.link import consumer, intake, protocol
from robot.models import Observation
from tests.robots import RobotSocket

db = database_sync_to_async
ROBOT_PACKAGE = Path(settings.BASE_DIR) / "robot"
PROTOCOL_PAGE = (ROBOT_PACKAGE / "link" / "PROTOCOL.md").read_text()


def _table(heading: str) -> set[str]:
    """The first column of the table under ``heading`` in PROTOCOL.md."""
    section = PROTOCOL_PAGE.split(heading, 1)[1].split("\n#", 1)[0]
    return set(re.findall(r"^\| `?(\w+)`? \|", section, re.M)) - {"code"}


def _sources() -> str:
    return "\n".join(path.read_text() for path in ROBOT_PACKAGE.rglob("*.py"))


def test_every_error_code_is_documented_and_every_documented_one_is_sent():
    documented = _table("### `error`")
    assert documented == protocol.ERROR_CODES
    raised = set(re.findall(r'ProtocolError\(\s*"(\w+)"', _sources()))
    assert raised == protocol.ERROR_CODES


def test_every_notice_code_is_documented():
    assert _table("### `notice`") == protocol.NOTICE_CODES
    sent = set(re.findall(r'(?:notify_robot\(.*?|send_notice\(\s*)"(\w+)"', _sources()))
    assert sent <= protocol.NOTICE_CODES
    assert {"clock_rebased", "shed"} <= sent


def test_every_close_code_is_documented():
    assert {int(code) for code in _table("## Close codes")} == protocol.CLOSE_CODES


def test_an_unknown_code_is_a_mistake_in_the_server_not_a_message():
    with pytest.raises(ValueError):
        protocol.ProtocolError("oops", "no such code")


@pytest.mark.django_db(transaction=True)
async def test_a_robot_is_told_which_of_its_observations_were_shed(
    robot, patient, baseline, monkeypatch
):
    # No worker reads anything until the frames have piled up.
    monkeypatch.setattr(intake, "enqueue", lambda task, *args: None)
    socket = await RobotSocket().connect()
    await socket.hello(robot, await db(robot.issue_token)())
    await socket.start_visit(patient)
    sent, notices = {}, []
    for _ in range(WAITING_FRAMES_PER_ROBOT + 2):
        await socket.send("observation", sound_db=55.0)
    while len(sent) < WAITING_FRAMES_PER_ROBOT + 2:
        message = await socket.receive()
        sent[message["ref"]] = message["observation"]
    # A worker's turn for the visit sheds the oldest before it reads the next.
    await db(pipeline.serve_round)(1)
    while len(notices) < 2:
        message = await socket.receive()
        if message["op"] == "ack":
            sent[message["ref"]] = message["observation"]
        else:
            notices.append(message)
    first_two = list(sent.items())[:2]
    assert [(n["code"], n["ref"], n["observation"]) for n in notices] == [
        ("shed", ref, observation) for ref, observation in first_two
    ]
    assert "shed under load" in notices[0]["message"]
    shed = await db(lambda: set(Observation.objects.filter(status="shed").values_list("pk")))()
    assert shed == {(observation,) for _, observation in first_two}
    await socket.close()


@pytest.mark.django_db(transaction=True)
async def test_a_notice_sent_from_a_worker_reaches_the_robot_naming_its_message(
    robot, patient, baseline
):
    socket = await RobotSocket().connect()
    await socket.hello(robot, await db(robot.issue_token)())
    await socket.start_visit(patient)
    message_id = await socket.send("observation", sound_db=55.0)
    observation = (await socket.receive_op("ack"))["observation"]
    reason = "older than one already applied"
    await db(events.notify_robot)(robot.pk, "refused", reason, observation)
    notice = await socket.receive_op("notice")
    assert notice == {
        **notice,
        "code": "refused",
        "ref": message_id,
        "observation": observation,
        "message": reason,
    }
    await socket.close()


def test_the_consumer_sends_only_protocol_codes():
    assert consumer.NOTICE_CODES is protocol.NOTICE_CODES
