"""The robot's socket: sign-in, observations, frames, bad input and commands (rna.v1)."""

import datetime
import time

import pytest
from channels.db import database_sync_to_async
from django.utils import timezone

from robot.link import commands, limits
from robot.models import Observation, Robot, RobotCommand, RobotSession
from robot.pipeline import decide
from tests.cognition import perceive
from tests.robots import RobotSocket, jpeg_of_a_face
from tests.sockets import browser_socket

pytestmark = pytest.mark.django_db(transaction=True)

db = database_sync_to_async


@pytest.fixture
def token(robot):
    return robot.issue_token()


@pytest.fixture
async def signed_in(robot, token, patient, baseline):
    socket = await RobotSocket().connect()
    welcome = await socket.hello(robot, token)
    assert welcome["op"] == "welcome"
    await socket.start_visit(patient)
    yield socket
    await socket.close()


async def test_a_robot_with_its_token_is_welcomed_with_a_session(robot, token):
    socket = await RobotSocket().connect()
    welcome = await socket.hello(robot, token)
    assert welcome["op"] == "welcome"
    assert welcome["protocol"] == "rna.v1"
    assert len(welcome["session"]) == 32
    session = await db(RobotSession.objects.get)(key=welcome["session"])
    assert session.robot_id == robot.pk and session.ended_at is None
    assert (await db(Robot.objects.get)(pk=robot.pk)).last_seen is not None
    await socket.close()


@pytest.mark.parametrize("case", ["wrong", "revoked", "other_serial"])
async def test_a_bad_or_revoked_token_is_refused_and_the_socket_closed(robot, token, case):
    if case == "revoked":
        await db(robot.revoke_token)()
    socket = await RobotSocket().connect()
    serial = "D2-9999" if case == "other_serial" else robot.serial
    await socket.send("hello", robot=serial, token="rna_wrong" if case == "wrong" else token)
    error = await socket.receive()
    assert (error["op"], error["code"], error["field"]) == ("error", "bad_token", "token")
    assert (await socket.socket.receive_output(timeout=2))["type"] == "websocket.close"
    assert not await db(RobotSession.objects.exists)()


def test_repeated_sign_in_failures_from_one_address_are_slowed_down():
    waits = [limits.sign_in_wait("10.1.2.3", f"D2-{n}", now=1000.0) for n in range(9)]
    # Three at once, then turns 0.5 s, 1 s, 2 s ... apart; past 30 s away, refused at once.
    assert waits == [0, 0, 0, 0.5, 1.5, 3.5, 7.5, 15.5, None]
    assert limits.sign_in_wait("10.9.9.9", "D2-0", now=1000.0) == 0
    # Time passes: an attempt that waited its turn is answered without more waiting.
    assert limits.sign_in_wait("10.1.2.3", "D2-9", now=1100.0) == 0


async def test_messages_before_hello_are_refused_and_the_socket_stays_open(robot, token):
    socket = await RobotSocket().connect()
    await socket.send("observation", sound_db=60)
    error = await socket.receive()
    assert error["code"] == "not_authenticated"
    assert (await socket.hello(robot, token))["op"] == "welcome"
    await socket.close()


@pytest.mark.parametrize(
    ("send", "code", "field"),
    [
        ({"text": "{not json"}, "bad_json", None),
        ({"text": '{"op": "dance", "id": "x", "seq": 1, "ts": 1.8e9}'}, "unknown_op", "op"),
        ({"op": "observation", "head_pitch": 120}, "bad_message", "head_pitch"),
        (
            {"text": '{"op":"observation","id":"n","seq":99,"ts":1.8e9,"sound_db":NaN}'},
            "bad_message",
            "sound_db",
        ),
        (
            {"op": "observation", "emotions": {"face": {"probabilities": {"joy": 1}}}},
            "bad_message",
            "emotions.face.probabilities.joy.[key]",
        ),
        ({"op": "observation", "colour": "blue"}, "bad_message", "colour"),
        ({"binary": b"\xff\xd8 not a frame at all"}, "unexpected_binary", None),
        ({"op": "ack", "command": "nope"}, "unknown_command", "command"),
        ({"op": "visit", "action": "start", "patient": "MRN-0000"}, "unknown_patient", "patient"),
        (
            {"op": "observation", "pcm": {"rate": 16000, "samples": "not base64!"}},
            "bad_message",
            "pcm.samples",
        ),
    ],
)
async def test_a_bad_message_gets_an_error_naming_the_field_and_nothing_valid_is_lost(
    signed_in, send, code, field
):
    if "text" in send:
        await signed_in.send_raw(text=send["text"])
    elif "binary" in send:
        await signed_in.send_raw(binary=send["binary"])
    else:
        fields = dict(send)
        await signed_in.send(fields.pop("op"), **fields)
    error = await signed_in.receive_op("error")
    assert (error["code"], error["field"]) == (code, field)
    assert error["message"]
    ack = await signed_in.observe(sound_db=55.0)
    assert await db(Observation.objects.filter(pk=ack["observation"]).exists)()


async def test_a_frame_follows_its_observation_and_is_stored_with_it(signed_in):
    message_id = await signed_in.send("observation", frame="face", sound_db=58.0)
    assert await signed_in.nothing()
    await signed_in.send_raw(binary=jpeg_of_a_face())
    ack = await signed_in.receive_op("ack")
    assert ack["ref"] == message_id
    observation = await db(Observation.objects.get)(pk=ack["observation"])
    assert observation.frame_kind == "face"
    assert observation.frame.size == len(jpeg_of_a_face())


async def test_an_undecodable_jpeg_is_refused_but_its_readings_are_kept(signed_in):
    message_id = await signed_in.send("observation", frame="frame", sound_db=47.0)
    await signed_in.send_raw(binary=b"\xff\xd8" + b"\x00" * 500)
    replies = {m["op"]: m for m in [await signed_in.receive(), await signed_in.receive()]}
    assert (replies["error"]["code"], replies["error"]["ref"]) == ("bad_jpeg", message_id)
    assert "readings were kept without it" in replies["error"]["message"]
    observation = await db(Observation.objects.get)(pk=replies["ack"]["observation"])
    assert observation.sound_db == 47.0 and not observation.frame


async def test_an_oversized_frame_is_refused_naming_the_limit(signed_in, settings):
    settings.ROBOT_MAX_FRAME_BYTES = 2000
    await signed_in.send("observation", frame="frame")
    await signed_in.send_raw(binary=jpeg_of_a_face())
    error = await signed_in.receive_op("error")
    assert error["code"] == "frame_too_large"
    assert "the limit is 2000" in error["message"]


async def test_an_announced_frame_that_never_comes_keeps_the_readings(signed_in):
    first = await signed_in.send("observation", frame="face", sound_db=44.0)
    second = await signed_in.send("observation", sound_db=61.0)
    replies = [await signed_in.receive() for _ in range(3)]
    assert [(m["op"], m["ref"]) for m in replies] == [
        ("ack", first),
        ("error", first),
        ("ack", second),
    ]
    assert replies[1]["code"] == "frame_missing"
    levels = await db(lambda: sorted(Observation.objects.values_list("sound_db", flat=True)))()
    assert levels == [44.0, 61.0]


async def test_a_duplicate_observation_is_refused_and_stored_once(signed_in):
    body = '{"op":"observation","id":"dup","seq":500,"ts":1.8e9,"sound_db":50}'
    await signed_in.send_raw(text=body)
    assert (await signed_in.receive_op("ack"))["ref"] == "dup"
    await signed_in.send_raw(text=body)
    error = await signed_in.receive_op("error")
    assert (error["code"], error["field"]) == ("duplicate", "seq")
    assert await db(Observation.objects.filter(seq=500).count)() == 1


async def test_observing_needs_a_visit(robot, token):
    socket = await RobotSocket().connect()
    await socket.hello(robot, token)
    await socket.send("observation", sound_db=50)
    assert (await socket.receive())["code"] == "no_visit"
    await socket.close()


async def test_a_pcm_chunk_becomes_a_sound_level(signed_in):
    import base64

    import numpy as np

    tone = (np.sin(np.linspace(0, 200 * np.pi, 8000)) * 3276.8).astype("<i2")
    pcm = {"rate": 8000, "samples": base64.b64encode(tone.tobytes()).decode()}
    ack = await signed_in.observe(pcm=pcm, sound_db=None)
    # Perception reads the chunk before the decision (the workers may already have).
    await db(decide)(ack["observation"], await db(perceive)(ack["observation"]))
    observation = await db(Observation.objects.get)(pk=ack["observation"])
    # A sine at a tenth of full scale: -23 dBFS, plus the microphone's 90 dB calibration.
    assert observation.sound_db == pytest.approx(67.0, abs=0.2)
    # Its prosody is kept for the speech model (a steady 100 Hz tone), the audio is not.
    from robot.perception.voice import FEATURES, SPEECH_FEATURES

    prosody = dict(zip(FEATURES, observation.environment[SPEECH_FEATURES], strict=True))
    assert prosody["pitch_hz_mean"] == pytest.approx(100, abs=3)
    assert not observation.audio


async def test_telemetry_is_kept_on_the_robot(signed_in, robot):
    await signed_in.send("telemetry", battery=0.42, kickstand="deployed", pole_height=0.3)
    await signed_in.send("heartbeat")
    assert (await signed_in.receive_op("heartbeat"))["ref"]
    stored = await db(Robot.objects.get)(pk=robot.pk)
    assert (stored.battery, stored.kickstand, stored.pole_height) == (0.42, "deployed", 0.3)


async def test_a_command_reaches_the_robot_and_its_ack_is_recorded(signed_in, robot):
    command = await db(commands.issue)(robot, "express", {"expression": "smile"})
    received = await signed_in.receive_op("command")
    assert received["command"]["id"] == command.key
    assert received["command"]["args"] == {"expression": "smile"}
    assert received["command"]["expires_at"] > time.time()
    await signed_in.send("ack", command=command.key)
    await signed_in.send("heartbeat")
    await signed_in.receive_op("heartbeat")
    stored = await db(RobotCommand.objects.get)(pk=command.pk)
    assert stored.acked_at is not None and stored.status == "acknowledged"


async def test_an_expired_command_is_not_sent(signed_in, robot):
    command = await db(commands.issue)(robot, "speak", {"text": "hello"})
    past = timezone.now() - datetime.timedelta(seconds=1)
    await db(RobotCommand.objects.filter(pk=command.pk).update)(expires_at=past)
    await signed_in.nothing(0.2)
    assert await signed_in.nothing(0.3)
    stored = await db(RobotCommand.objects.get)(pk=command.pk)
    assert stored.status == "expired unacknowledged"


async def test_a_drive_in_force_is_resent_five_times_a_second_each_short_lived(signed_in, robot):
    await db(commands.issue)(robot, "drive", {"throttle": 0.4, "turn": 0}, hold_s=1.0)
    drives = []
    # receive_nothing waits without cancelling the consumer (a receive timeout would).
    while not await signed_in.nothing(0.45):
        message = await signed_in.receive()
        drives.append((time.time(), message["command"]))
    assert 4 <= len(drives) <= 7
    for received_at, drive in drives:
        assert drive["name"] == "drive"
        assert 0.3 < drive["expires_at"] - received_at <= 0.55


async def test_stop_ends_a_drive_at_once(signed_in, robot):
    await db(commands.issue)(robot, "drive", {"throttle": 0.4, "turn": 0.1}, hold_s=5.0)
    await signed_in.receive_op("command")
    await db(commands.issue)(robot, "stop")
    while (await signed_in.receive_op("command"))["command"]["name"] != "stop":
        pass
    assert await signed_in.nothing(0.5)


def test_commands_with_bad_arguments_are_refused_before_anything_is_stored(robot):
    with pytest.raises(ValueError, match="throttle"):
        commands.issue(robot, "drive", {"throttle": 3, "turn": 0})
    with pytest.raises(ValueError, match="unknown command 'fly'"):
        commands.issue(robot, "fly")
    with pytest.raises(ValueError):
        commands.issue(robot, "approach", {"distance_cm": 20})
    assert not RobotCommand.objects.exists()


async def test_a_reconnecting_robot_resumes_its_session_and_gets_unacked_commands(
    robot, token, patient
):
    socket = await RobotSocket().connect()
    welcome = await socket.hello(robot, token)
    await socket.start_visit(patient)
    await socket.close()
    command = await db(commands.issue)(robot, "record", {"action": "start"})
    again = await RobotSocket().connect()
    rewelcome = await again.hello(robot, token, session=welcome["session"])
    assert rewelcome["session"] == welcome["session"]
    assert rewelcome["visit"] is not None
    assert (await again.receive_op("command"))["command"]["id"] == command.key
    assert await db(RobotSession.objects.count)() == 1
    await again.close()


async def test_the_ward_sees_a_robot_come_online_and_go_offline(robot, token, nurse):
    ward = await browser_socket(f"/ws/wards/{robot.ward_id}/", nurse)
    assert (await ward.connect())[0]
    socket = await RobotSocket().connect()
    await socket.hello(robot, token)
    assert (await ward.receive_json_from(timeout=2))["kind"] == "robot.online"
    await socket.close()
    assert (await ward.receive_json_from(timeout=2))["kind"] == "robot.offline"
    session = await db(RobotSession.objects.get)()
    assert session.ended_at is not None
    await ward.disconnect()


async def test_a_wrong_subprotocol_is_refused_with_its_close_code():
    from channels.testing import WebsocketCommunicator

    from rna_site.asgi import application

    socket = WebsocketCommunicator(application, "/ws/robot/", subprotocols=["rna.v0"])
    connected, subprotocol = await socket.connect()
    # Accepted without a subprotocol, so the robot gets 4400, not a bare HTTP 403.
    assert connected and subprotocol is None
    closed = await socket.receive_output(timeout=2)
    assert (closed["type"], closed["code"]) == ("websocket.close", 4400)
    await socket.disconnect()
