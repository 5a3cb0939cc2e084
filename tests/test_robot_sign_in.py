"""Who may hold a robot's socket: a revoked token is cut off at once, and guessing tokens,
in sequence or in parallel, from one address or many, is slowed down for everyone."""

import asyncio
import time

import pytest
from channels.db import database_sync_to_async
from django.core.cache import caches

from robot import events
from robot.link import limits
from robot.models import Observation
from tests.robots import RobotSocket

pytestmark = pytest.mark.django_db(transaction=True)

db = database_sync_to_async


async def _closed_within(socket: RobotSocket, seconds: float) -> dict:
    """The error the socket got before it closed, and that it closed in time."""
    started = time.monotonic()
    error = await socket.receive(timeout=seconds)
    closed = await socket.socket.receive_output(timeout=max(0.05, seconds - 0.1))
    assert closed["type"] == "websocket.close"
    assert time.monotonic() - started < seconds
    return {**error, "close_code": closed.get("code")}


@pytest.fixture
async def connected(robot, patient, baseline):
    socket = await RobotSocket().connect()
    assert (await socket.hello(robot, await db(robot.issue_token)()))["op"] == "welcome"
    await socket.start_visit(patient)
    yield socket
    await socket.close()


@pytest.mark.parametrize("how", ["revoke_token", "issue_token"])
async def test_a_revoked_token_closes_the_robots_socket_within_a_second(connected, robot, how):
    await connected.observe()
    await db(getattr(robot, how))()
    error = await _closed_within(connected, 1.0)
    assert (error["code"], error["close_code"]) == ("token_revoked", 4401)
    await connected.send("observation", sound_db=50.0)
    await asyncio.sleep(0.2)
    assert await db(Observation.objects.count)() == 1


async def test_a_robot_signed_in_with_its_new_token_stays_connected(connected, robot, patient):
    token = await db(robot.issue_token)()
    await _closed_within(connected, 1.0)
    again = await RobotSocket().connect()
    assert (await again.hello(robot, token))["op"] == "welcome"
    # The event comes late, after the robot signed in again: its socket has the current token.
    await db(events.revoke_robot)(robot.pk)
    assert await again.nothing(0.5)
    assert (await again.observe())["observation"]
    await again.close()


def test_parallel_attempts_take_turns_and_past_the_last_turn_are_refused(monkeypatch):
    monkeypatch.setattr(limits, "FIRST_DELAY_S", 0.5)
    waits = [limits.sign_in_wait("10.0.0.1", "D2-0001", now=100.0) for _ in range(20)]
    assert waits[:8] == [0, 0, 0, 0.5, 1.5, 3.5, 7.5, 15.5]
    assert waits[8:] == [None] * 12
    # A refused attempt takes no turn: the next free one is still the ninth.
    assert limits.sign_in_wait("10.0.0.1", "D2-0001", now=131.0) == pytest.approx(0.5)


def test_attempts_on_one_serial_from_many_addresses_take_turns_too():
    waits = [limits.sign_in_wait(f"10.0.0.{n}", "D2-0001", now=100.0) for n in range(6)]
    assert waits == [0, 0, 0, 0.5, 1.5, 3.5]


def test_the_robots_own_sign_in_does_not_count_against_it():
    for _ in range(10):
        assert limits.sign_in_wait("10.0.0.1", "D2-0001", now=100.0) == 0
        limits.sign_in_succeeded("10.0.0.1", "D2-0001")


async def test_twenty_wrong_tokens_in_parallel_are_answered_one_turn_after_another(
    robot, monkeypatch
):
    monkeypatch.setattr(limits, "FIRST_DELAY_S", 0.1)
    monkeypatch.setattr(limits, "MAX_DELAY_S", 2.0)
    sockets = [await RobotSocket().connect() for _ in range(20)]
    started = time.monotonic()

    async def guess(socket):
        await socket.send("hello", robot=robot.serial, token=f"rna_guess{id(socket)}")
        answer = await socket.receive(timeout=10)
        return answer["code"], time.monotonic() - started

    answers = await asyncio.gather(*(guess(socket) for socket in sockets))
    for socket in sockets:
        await socket.close()
    answered = sorted(at for code, at in answers if code == "bad_token")
    refused = [at for code, at in answers if code == "too_many_attempts"]
    # Turns at 0, 0, 0, 0.1, 0.3, 0.7, 1.5 s; the eighth would be 3.1 s away, past 2 s.
    assert len(answered) == 7 and len(refused) == 13
    for answered_at, turn in zip(answered, [0, 0, 0, 0.1, 0.3, 0.7, 1.5], strict=True):
        assert answered_at >= turn - 0.05
    assert max(refused) < 1.0


async def test_a_sign_in_waiting_for_its_turn_is_answered_not_timed_out(
    robot, settings, monkeypatch
):
    monkeypatch.setattr(limits, "FIRST_DELAY_S", 0.1)
    settings.ROBOT_HELLO_TIMEOUT_S = 1
    for _ in range(7):
        limits.sign_in_wait("?", robot.serial)
    socket = await RobotSocket().connect()
    started = time.monotonic()
    await socket.send("hello", robot=robot.serial, token="rna_wrong")
    answer = await socket.receive(timeout=20)
    # The eighth attempt's turn is 3.1 s after the first: past the 1 s hello timeout.
    assert answer["code"] == "bad_token"
    assert time.monotonic() - started > settings.ROBOT_HELLO_TIMEOUT_S
    await socket.close()


@pytest.mark.services
def test_with_redis_every_server_process_counts_the_same_attempts(settings, redis_url):
    settings.CACHES = {
        "default": {"BACKEND": "django.core.cache.backends.redis.RedisCache", "LOCATION": redis_url}
    }
    for _ in range(3):
        limits.sign_in_wait("10.0.0.9", "D2-0001", now=100.0)
    # A cache client of its own, as another server process has.
    other = caches.create_connection("default")
    assert other.get("robot-sign-in:address:10.0.0.9:count") == 3
    assert limits.sign_in_wait("10.0.0.9", "D2-0002", now=100.0) == 0.5
