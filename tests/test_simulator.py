"""The simulated robot: a real WebSocket client that drives the whole loop against a live server."""

import asyncio
import math
import time

import pytest
from django.conf import settings

from robot.link import commands
from robot.models import Decision, Observation, RobotCommand
from robot.perception.registry import active_expression_model
from robot.tooling.scenarios import DISTRESSED, SCENARIOS, Phase, Scenario
from robot.tooling.simulator import SimulatedBase, SimulatedRobot
from tests.live import LiveServerTestCase, a_ward_with_a_robot_and_its_patient
from tests.workers import real_worker


def test_the_base_stops_by_its_deadman_when_drive_commands_go_stale():
    base = SimulatedBase(updated_at=100.0)
    base.drive(throttle=1.0, turn=0.0, expires_at=100.5, now=100.0)
    base.tick(102.0)
    assert base.x == pytest.approx(25.0)  # half a second at 50 cm/s, then stopped
    assert not base.moving
    base.tick(105.0)
    assert base.x == pytest.approx(25.0)


def test_a_fresh_drive_command_keeps_the_base_moving():
    base = SimulatedBase(updated_at=0.0)
    for step in range(10):
        now = step * 0.2
        base.drive(throttle=0.5, turn=0.0, expires_at=now + 0.5, now=now)
    base.tick(2.0)
    assert base.x == pytest.approx(0.5 * 50 * 2.0)
    assert base.kickstand == "retracted"


def test_stop_halts_the_base_at_once():
    base = SimulatedBase(updated_at=0.0)
    base.drive(throttle=1.0, turn=0.0, expires_at=0.5, now=0.0)
    base.stop(0.1)
    base.tick(1.0)
    assert base.x == pytest.approx(5.0)


def test_the_scenarios_named_in_the_product_exist_and_follow_their_timeline():
    assert {
        "calm",
        "distressed",
        "happy_visit",
        "looking_down",
        "noisy_room",
        "connection_loss",
    } <= set(SCENARIOS)
    distressed = SCENARIOS["distressed"]
    assert distressed.at(5).face == "calm"
    assert distressed.at(15).face == "distressed"
    assert distressed.at(45).face == "calm"
    assert distressed.at(75, loop=True).face == "distressed"
    assert not SCENARIOS["connection_loss"].at(6).connected


FAST_DISTRESS = Scenario("test", "distressed from the first frame", (Phase(math.inf, DISTRESSED),))


class LiveRobotTestCase(LiveServerTestCase):
    """Live daphne in its own process; tasks in-process, or on a real worker with REDIS_URL.

    One test per class: each class gets a server of its own, started after the previous
    test's data was flushed (a server kept across the flush was seen to read stale data).
    """

    def setUp(self):
        self.robot, self.token, self.patient = a_ward_with_a_robot_and_its_patient(7)

    def stream(self, seconds: float, scenario=FAST_DISTRESS, distance_cm=60.0, until=None):
        url = f"{self.live_server_ws_url}/ws/robot/"
        self.simulated = SimulatedRobot(
            url,
            self.robot.serial,
            self.token,
            self.patient.hospital_id,
            scenario,
            fps=5,
            say=lambda line: None,
            distance_cm=distance_cm,
        )
        return asyncio.run(self.simulated.run(seconds, until))

    def stream_with_cognition(self, seconds: float, **kwargs):
        """In-process in the server, or on a real Celery worker when REDIS_URL is set.

        The worker's models are loaded first (a worker starting cold is a second behind and
        sheds), and it runs until no frame waits any more.
        """
        if settings.TASKS_IN_PROCESS:
            return self.stream(seconds, **kwargs)
        active_expression_model()
        with real_worker(settings.CELERY_BROKER_URL, ["perception"]):
            tally = self.stream(seconds, **kwargs)
            deadline = time.monotonic() + 30
            while Observation.objects.filter(status="pending").exists():
                assert time.monotonic() < deadline, "frames still waiting for the worker"
                time.sleep(0.1)
            return tally

    def wait_for_decisions(self, count: int, timeout: float = 20) -> None:
        """Until ``count`` observations are stored and none waits to be decided."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and (
            Observation.objects.count() < count
            or Observation.objects.filter(status="pending").exists()
        ):
            time.sleep(0.1)


class TheFullLoop(LiveRobotTestCase):
    def test_the_simulator_drives_the_full_loop_to_decisions_and_commands(self):
        tally = self.stream_with_cognition(4.0)
        self.wait_for_decisions(tally.observations)
        assert tally.observations >= 18
        assert tally.errors == []
        assert Observation.objects.count() == tally.observations
        # Every frame decided or, on a machine busier than the ward's, shed for a newer one of
        # the robot's (which it was told of); the call comes all the same.
        decided = Decision.objects.count()
        shed = set(Observation.objects.filter(status="shed").values_list("pk", flat=True))
        assert decided + len(shed) == tally.observations and decided >= tally.observations / 2
        told = {notice["observation"] for notice in tally.notices if notice["code"] == "shed"}
        assert told <= shed
        assert Decision.objects.filter(call_raised=True).count() == 1
        names = [command["name"] for command in tally.commands]
        assert "speak" in names and "record" in names
        assert tally.recording is True
        acked = RobotCommand.objects.filter(acked_at__isnull=False).count()
        assert acked == RobotCommand.objects.count() == len(tally.commands)


class TheApproach(LiveRobotTestCase):
    def test_an_approach_drives_the_robot_to_stop_50_to_70_cm_from_the_patient(self):
        commands.issue(self.robot, "approach", {"distance_cm": 60})

        def parked(robot):
            commands_so_far = robot.tally.commands
            return bool(commands_so_far) and commands_so_far[-1]["name"] == "kickstand"

        tally = self.stream_with_cognition(
            30.0, scenario=SCENARIOS["calm"], distance_cm=160.0, until=parked
        )
        assert 50 <= self.simulated.distance_cm <= 70
        assert self.simulated.base.kickstand == "deployed"
        assert not self.simulated.base.moving
        names = [command["name"] for command in tally.commands]
        assert names.count("drive") >= 5
        assert names[-1] == "kickstand"
        self.robot.refresh_from_db()
        assert self.robot.approach_target_cm is None
