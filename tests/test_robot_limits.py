"""What one robot may send: strict messages, frames the server can afford to read, its rate,
and messages over every limit answered with an error that names them, the socket kept."""

import asyncio
import json
import time

import cv2
import numpy as np
import pytest
from channels.db import database_sync_to_async
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from robot.link import intake
from robot.link.limits import TokenBucket
from robot.link.protocol import ProtocolError, check_jpeg, jpeg_size, parse_robot_message
from robot.models import Observation
from tests.live import LiveServerTestCase, a_ward_with_a_robot_and_its_patient
from tests.robots import RobotSocket, jpeg_of_a_face

pytestmark = pytest.mark.django_db(transaction=True)

db = database_sync_to_async


@pytest.fixture
async def signed_in(robot, patient, baseline):
    socket = await RobotSocket().connect()
    assert (await socket.hello(robot, await db(robot.issue_token)()))["op"] == "welcome"
    await socket.start_visit(patient)
    yield socket
    await socket.close()


def _observation(**fields) -> str:
    return json.dumps({"op": "observation", "id": "o1", "seq": 1, "ts": 1.8e9, **fields})


@pytest.mark.parametrize(
    ("fields", "field"),
    [
        ({"sound_db": "55"}, "sound_db"),
        ({"head_pitch": True}, "head_pitch"),
        ({"seq": "1"}, "seq"),
        ({"seq": 1.5}, "seq"),
        ({"environment": {"light": False}}, "environment.light.float"),
        ({"emotions": {"face": {"probabilities": {"sadness": "0.5"}}}}, None),
    ],
)
def test_numbers_as_strings_and_booleans_as_numbers_are_refused_naming_the_field(fields, field):
    with pytest.raises(ProtocolError) as refused:
        parse_robot_message(_observation(**fields))
    assert refused.value.code == "bad_message"
    assert refused.value.ref == "o1"
    name = field or "emotions.face.probabilities.sadness"
    assert refused.value.field == name
    assert name in refused.value.message


def test_whole_numbers_are_still_numbers():
    message = parse_robot_message(_observation(sound_db=55, head_pitch=0, ts=1_800_000_000))
    assert (message.sound_db, message.head_pitch) == (55.0, 0.0)


def _jpeg(width: int, height: int, progressive: bool = False) -> bytes:
    image = np.random.default_rng(width).integers(0, 255, (height, width, 3), dtype=np.uint8)
    flags = [cv2.IMWRITE_JPEG_PROGRESSIVE, int(progressive)]
    return cv2.imencode(".jpg", image, flags)[1].tobytes()


def _claiming(jpeg: bytes, width: int, height: int) -> bytes:
    """The JPEG with its frame header saying another size (what a hostile robot can send)."""
    at = jpeg.index(b"\xff\xc0")
    size = height.to_bytes(2, "big") + width.to_bytes(2, "big")
    return jpeg[: at + 5] + size + jpeg[at + 9 :]


@pytest.mark.parametrize(("width", "height"), [(16, 16), (640, 480), (333, 17)])
@pytest.mark.parametrize("progressive", [False, True])
def test_a_frames_size_is_read_from_its_header(width, height, progressive):
    assert jpeg_size(_jpeg(width, height, progressive)) == (width, height)


def test_a_frame_of_too_many_pixels_is_refused_without_decoding_it():
    huge = _claiming(_jpeg(64, 64), 6000, 6000)
    started = time.perf_counter()
    with pytest.raises(ProtocolError) as refused:
        check_jpeg(huge, max_bytes=512 * 1024, max_pixels=4_000_000)
    assert time.perf_counter() - started < 0.01
    assert refused.value.code == "frame_too_large"
    assert "6000 × 6000 pixels" in refused.value.message
    assert check_jpeg(_jpeg(64, 64), 512 * 1024, 4_000_000) == (64, 64)


async def test_a_frame_of_too_many_pixels_gets_an_error_and_its_readings_are_kept(signed_in):
    message_id = await signed_in.send("observation", frame="frame", sound_db=52.0)
    await signed_in.send_raw(binary=_claiming(jpeg_of_a_face(), 6000, 6000))
    replies = {m["op"]: m for m in [await signed_in.receive(), await signed_in.receive()]}
    error = replies["error"]
    assert (error["code"], error["ref"], error["field"]) == ("frame_too_large", message_id, "frame")
    stored = await db(Observation.objects.get)(pk=replies["ack"]["observation"])
    assert stored.sound_db == 52.0 and not stored.frame


def test_a_token_bucket_allows_its_rate_and_a_burst():
    now = [0.0]
    bucket = TokenBucket(rate=10, burst=20, clock=lambda: now[0])
    assert sum(bucket.take() for _ in range(50)) == 20
    now[0] = 1.0
    assert sum(bucket.take() for _ in range(50)) == 10


async def _signed_in_with(robot, patient) -> RobotSocket:
    """A robot signed in under the limits as the test set them (they are read at connect)."""
    socket = await RobotSocket().connect()
    await socket.hello(robot, await db(robot.issue_token)())
    await socket.start_visit(patient)
    return socket


async def _answers(socket, sent: list[str]) -> dict[str, dict]:
    """The ack or error answering each message sent, by its id (notices are passed over)."""
    answers = {}
    while len(answers) < len(sent):
        message = await socket.receive(5)
        if message["op"] in ("ack", "error"):
            answers[message["ref"]] = message
    return answers


async def test_a_flood_of_observations_is_refused_beyond_the_rate_and_the_socket_kept(
    robot, patient, settings
):
    # A burst of 10 and one a second after it: the flood below takes well under 5 s to read.
    settings.ROBOT_MAX_OBSERVATIONS_PER_S = 1
    settings.ROBOT_RATE_BURST_S = 10
    socket = await _signed_in_with(robot, patient)
    sent = [await socket.send("observation", sound_db=50.0) for _ in range(40)]
    answers = await _answers(socket, sent)
    acks = {ref for ref, answer in answers.items() if answer["op"] == "ack"}
    refused = [answer for answer in answers.values() if answer["op"] == "error"]
    assert 10 <= len(acks) <= 15
    assert {answer["code"] for answer in refused} == {"rate_limited"}
    assert len(acks) + len(refused) == len(sent)
    stored = await db(lambda: set(Observation.objects.values_list("message_id", flat=True)))()
    assert stored == acks
    # The robot slows down and goes on, on the same socket.
    await asyncio.sleep(1.1)
    assert (await socket.observe())["observation"]
    await socket.close()


async def test_frames_beyond_the_byte_rate_are_refused_and_not_stored(robot, patient, settings):
    frame = jpeg_of_a_face()
    settings.ROBOT_MAX_BYTES_PER_S = len(frame) * 2
    settings.ROBOT_RATE_BURST_S = 1
    socket = await _signed_in_with(robot, patient)
    sent = []
    for _ in range(5):
        sent.append(await socket.send("observation", frame="face", sound_db=50.0))
        await socket.send_raw(binary=frame)
    answers = await _answers(socket, sent)
    assert answers[sent[0]]["op"] == "ack"
    refused = [a for a in answers.values() if a["op"] == "error"]
    # Which message meets the empty allowance, a frame or the next observation's text, depends
    # on how fast the server reads them; either way it is refused for the byte rate.
    assert refused and {a["code"] for a in refused} == {"rate_limited"}
    assert all("bytes a second" in a["message"] for a in refused)
    acks = {ref for ref, answer in answers.items() if answer["op"] == "ack"}
    stored = await db(lambda: set(Observation.objects.values_list("message_id", flat=True)))()
    assert stored == acks
    await socket.close()


async def test_a_refused_observations_frame_is_dropped_quietly(robot, patient, settings):
    settings.ROBOT_MAX_OBSERVATIONS_PER_S = 1
    socket = await RobotSocket().connect()
    await socket.hello(robot, await db(robot.issue_token)())
    await socket.start_visit(patient)
    for _ in range(settings.ROBOT_RATE_BURST_S + 1):
        await socket.send("observation", frame="face")
        await socket.send_raw(binary=jpeg_of_a_face())
    await socket.send("heartbeat")
    replies = []
    while not replies or replies[-1] != "heartbeat":
        message = await socket.receive()
        replies.append(message.get("code") or message["op"])
    assert replies.count("ack") == settings.ROBOT_RATE_BURST_S
    assert replies.count("rate_limited") == 1
    assert "unexpected_binary" not in replies
    await socket.close()


async def test_every_error_names_the_message_it_answers(signed_in, monkeypatch):
    message_id = await signed_in.send("visit", action="start", patient="MRN-0000")
    error = await signed_in.receive_op("error")
    assert (error["code"], error["ref"]) == ("unknown_patient", message_id)

    def broken(*args, **kwargs):
        raise RuntimeError("the database went away")

    monkeypatch.setattr(intake, "store_observation", broken)
    message_id = await signed_in.send("observation", sound_db=50.0)
    error = await signed_in.receive_op("error")
    assert (error["code"], error["ref"]) == ("server_error", message_id)
    message_id = await signed_in.send("observation", frame="face")
    await signed_in.send_raw(binary=jpeg_of_a_face())
    error = await signed_in.receive_op("error")
    assert (error["code"], error["ref"]) == ("server_error", message_id)


class ARealServersLimits(LiveServerTestCase):
    """daphne itself, as `make demo` and production run it."""

    def setUp(self):
        self.robot, self.token, self.patient = a_ward_with_a_robot_and_its_patient(8)

    def _hello(self, socket):
        body = {"robot": self.robot.serial, "token": self.token}
        socket.send(json.dumps({"op": "hello", "id": "h", "seq": 1, "ts": time.time(), **body}))
        assert json.loads(socket.recv(timeout=5))["op"] == "welcome"

    def test_a_message_over_a_mebibyte_gets_its_error_and_the_socket_stays(self):
        url = f"{self.live_server_ws_url}/ws/robot/"
        with connect(url, subprotocols=["rna.v1"], max_size=None) as socket:
            self._hello(socket)
            socket.send(_observation(seq=2, environment={"note": "x" * (2 * 1024 * 1024)}))
            error = json.loads(socket.recv(timeout=5))
            assert error["code"] == "message_too_large"
            socket.send(b"\xff\xd8" + bytes(2 * 1024 * 1024))
            assert json.loads(socket.recv(timeout=5))["code"] == "unexpected_binary"
            socket.send(json.dumps({"op": "heartbeat", "id": "b", "seq": 3, "ts": time.time()}))
            assert json.loads(socket.recv(timeout=5))["op"] == "heartbeat"

    def test_a_wrong_subprotocol_is_closed_with_4400(self):
        url = f"{self.live_server_ws_url}/ws/robot/"
        with (
            connect(url, subprotocols=["rna.v0"]) as socket,
            pytest.raises(ConnectionClosed) as closed,
        ):
            socket.recv(timeout=5)
        assert closed.value.rcvd.code == 4400
