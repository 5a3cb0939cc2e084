"""A robot's clock is evidence, not authority: observations streamed over the real protocol
keep going forward and keep being decided, whatever the robot's clock does."""

import time

import pytest
from channels.db import database_sync_to_async

from robot.cognition.explain import explain
from robot.link import intake
from robot.link.clock import observation_time
from robot.models import Observation
from robot.pipeline import decide
from tests.robots import RobotSocket

pytestmark = pytest.mark.django_db(transaction=True)

db = database_sync_to_async
HOUR = 3600.0
CALM = {"face": {"probabilities": {"neutral": 0.9, "happiness": 0.1}, "confidence": 0.9}}


@pytest.fixture
async def signed_in(robot, patient, baseline, monkeypatch):
    # Nothing reads the frames here: each test decides them itself, in the order they came.
    monkeypatch.setattr(intake, "enqueue", lambda task, *args: None)
    socket = await RobotSocket().connect()
    assert (await socket.hello(robot, await db(robot.issue_token)()))["op"] == "welcome"
    await socket.start_visit(patient)
    yield socket
    await socket.close()


async def _stream(socket, offsets: list[float], gap: float = 0.02) -> list[dict]:
    """One observation per offset, each ``ts`` that far from the true time; the acks."""
    acks = []
    for offset in offsets:
        acks.append(await socket.observe(ts=time.time() + offset, emotions=CALM))
        await socket.nothing(gap)
    return acks


@db
def _stored_and_decided(acks: list[dict]) -> tuple[list[float], list]:
    """The stored times in the order the robot sent them, and each one's decision."""
    ids = [ack["observation"] for ack in acks]
    times = [Observation.objects.get(pk=pk).ts.timestamp() for pk in ids]
    return times, [decide(pk) for pk in ids]


def test_a_clock_within_the_tolerance_is_used_as_it_is():
    assert observation_time(1000.5, 1000.0, None, 2, 30).ts == 1000.5
    assert observation_time(975.0, 1000.0, 970.0, 2, 30).ts == 975.0
    assert not observation_time(975.0, 1000.0, 970.0, 2, 30).rebased


def test_a_clock_beyond_the_tolerance_is_re_based_on_the_servers_time():
    ahead = observation_time(1000.0 + HOUR, 1000.0, None, 2, 30)
    assert ahead.ts == 1000.0
    assert ahead.note == {"robot_ts": 1000.0 + HOUR, "skew_s": HOUR, "rebased": "ahead"}
    behind = observation_time(1000.0 - HOUR, 1000.0, None, 2, 30)
    assert (behind.ts, behind.note["rebased"]) == (1000.0, "behind")


def test_a_visits_time_never_goes_backwards():
    # A frame a second out of order takes the visit's time.
    earlier = observation_time(994.0, 1000.0, 995.0, 2, 30)
    assert (earlier.ts, earlier.note["rebased"]) == (995.0, "order")
    # A clock stepping back further than the tolerance: the server's clock carries the visit on
    # (holding the visit's time until the robot's caught up would stop its appraisal's clock).
    stepped = observation_time(990.0, 1000.0, 995.0, 2, 30)
    assert (stepped.ts, stepped.note["rebased"]) == (1000.0, "order")
    # Re-based on the server's clock, and still not before what the visit already has.
    assert observation_time(1000.0 - HOUR, 1000.0, 1001.5, 2, 30).ts == 1001.5


async def test_one_observation_an_hour_ahead_is_re_based_and_the_next_ones_are_decided(
    signed_in,
):
    first = await _stream(signed_in, [0.0])
    wild_id = await signed_in.send("observation", ts=time.time() + HOUR, emotions=CALM)
    wild = await signed_in.receive_op("ack")
    notice = await signed_in.receive_op("notice")
    assert notice["code"] == "clock_rebased"
    assert (notice["ref"], notice["observation"]) == (wild_id, wild["observation"])
    assert "3600.0 s ahead" in notice["message"]
    after = await _stream(signed_in, [0.0] * 5)

    times, decisions = await _stored_and_decided([*first, wild, *after])
    assert times == sorted(times) and len(set(times)) == len(times)
    assert abs(times[1] - time.time()) < 60
    assert all(decision is not None for decision in decisions)
    stored = await db(Observation.objects.get)(pk=wild["observation"])
    assert stored.clock["rebased"] == "ahead"
    assert stored.robot_ts.timestamp() - stored.ts.timestamp() == pytest.approx(HOUR, abs=1)
    assert stored.message_id == wild_id
    lines = await db(lambda: explain(decisions[1]))()
    assert lines[-1].startswith("Time: the robot's clock was 3600.0 s ahead of the server's")
    assert not any(line.startswith("Time:") for line in await db(lambda: explain(decisions[0]))())


async def test_a_clock_stepping_an_hour_forward_then_back_loses_nothing(signed_in):
    offsets = [0.0] * 4 + [HOUR] * 4 + [0.0] * 4 + [-HOUR] * 4 + [0.0] * 4
    acks = await _stream(signed_in, offsets)
    times, decisions = await _stored_and_decided(acks)
    assert len(times) == len(offsets)
    assert times == sorted(times)
    assert all(decision is not None for decision in decisions)
    statuses = await db(lambda: set(Observation.objects.values_list("status", flat=True)))()
    assert statuses == {Observation.Status.DECIDED}


async def test_a_reconnecting_robot_keeps_its_visits_time_going_forward(signed_in, robot, patient):
    ahead = await _stream(signed_in, [1.5])
    await signed_in.close()
    again = await RobotSocket().connect()
    await again.hello(robot, await db(robot.issue_token)())
    late = await again.observe(ts=time.time() - 5, emotions=CALM)
    await again.close()
    times, decisions = await _stored_and_decided([*ahead, late])
    assert times[1] >= times[0]
    assert all(decision is not None for decision in decisions)
