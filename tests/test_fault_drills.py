"""Fault drills on the real servers: workers die, the database drops its connections, robots
vanish; nothing recorded is lost and nothing is decided, paged or escalated twice.

They run in CI against PostgreSQL and Redis (RNA_REQUIRE_SERVICES=1). Workers run as real
processes that the drills kill; every wait polls for a state with a generous deadline.
"""

import asyncio
import datetime
import json
import os
import shutil
import signal
import subprocess
import threading
import time
from contextlib import suppress

import pytest
import redis
import websockets
from asgiref.sync import async_to_sync
from channels.layers import get_channel_layer
from django.db import connection, transaction
from django.db.models import Count
from django.utils import timezone

from dashboard.models import Alert
from rna_site.celery import app as rna_app
from rna_site.celery import create_app
from rna_site.settings import redis_channel_layers
from robot.events import ward_group
from robot.link import commands
from robot.models import (
    Decision,
    Observation,
    Patient,
    Robot,
    RobotCommand,
    RobotSession,
    Visit,
    VisitState,
)
from robot.tooling import bench_pipeline
from robot.tooling.scenarios import SCENARIOS
from robot.tooling.simulator import SimulatedRobot
from tests.cognition import observe, stream
from tests.workers import (
    WORKER_DATABASE_CLIENT,
    beat_process,
    database_url_for_workers,
    worker_process,
)

pytestmark = [pytest.mark.services, pytest.mark.django_db(transaction=True)]

DEADLINE_S = 120


@pytest.fixture(autouse=True)
def postgresql():
    if connection.vendor != "postgresql":
        reason = "the drills need PostgreSQL (DATABASE_URL)"
        if os.environ.get("RNA_REQUIRE_SERVICES") == "1":
            pytest.fail(f"{reason}; RNA_REQUIRE_SERVICES=1")
        pytest.skip(reason)


@pytest.fixture
def broker(redis_url, settings):
    """The tests' Redis as broker: tasks the code sends reach the drills' worker processes."""
    settings.TASKS_IN_PROCESS = False
    app = create_app("rna-drills")
    app.conf.update(broker_url=redis_url, result_backend=redis_url, task_always_eager=False)
    app.set_current()
    client = redis.Redis.from_url(redis_url)
    yield app, client, redis_url
    client.close()
    app.close()
    rna_app.set_current()


def until(condition, what: str, timeout: float = DEADLINE_S):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(0.2)
    raise AssertionError(f"{what}: not within {timeout:g} s")


def worker_ready(app, name: str) -> None:
    def answers() -> bool:
        # Its own connection, closed at once: a pooled one left listening hangs the processes
        # that later tests fork (kombu closes pooled connections after a fork).
        with app.connection_for_write() as connection:
            replies = app.control.ping(timeout=1.0, connection=connection) or []
        return any(node.startswith(f"{name}@") for reply in replies for node in reply)

    until(answers, f"worker {name} answering")


def broker_idle(client, queue: str) -> bool:
    """No task waiting in the queue, and none taken but unacknowledged."""
    return client.llen(queue) == 0 and client.hlen("unacked") == 0


def waiting_on_a_lock() -> bool:
    with connection.cursor() as cursor:
        # Inside a transaction PostgreSQL shows the activity it saw first, unless told afresh.
        cursor.execute("SELECT pg_stat_clear_snapshot()")
        cursor.execute(
            "SELECT count(*) FROM pg_stat_activity WHERE datname = current_database()"
            " AND application_name = %s AND wait_event_type = 'Lock'",
            [WORKER_DATABASE_CLIENT],
        )
        return cursor.fetchone()[0] > 0


def end_the_workers_database_connections() -> int:
    with connection.cursor() as cursor:
        cursor.execute(
            "SELECT count(pg_terminate_backend(pid)) FROM pg_stat_activity"
            " WHERE datname = current_database() AND application_name = %s",
            [WORKER_DATABASE_CLIENT],
        )
        return cursor.fetchone()[0]


class _Rollback(Exception):
    pass


def the_frame_that_calls(visit, start: float):
    """Decide distressed frames from ``start`` here up to the one that starts a call, which is
    stored and left waiting for a worker; it is found by deciding ahead and rolling back."""
    found = None
    with suppress(_Rollback), transaction.atomic():
        ahead = stream(visit, start, start + 15, face="distressed")
        found = next(i for i, decision in enumerate(ahead) if decision.call_raised)
        raise _Rollback
    calling_at = start + found / 5
    stream(visit, start, calling_at, face="distressed")
    return observe(visit, calling_at, face="distressed")


def kill(process) -> None:
    os.killpg(process.pid, signal.SIGKILL)
    process.wait(timeout=30)


def decided_exactly_once(observation):
    decision = Decision.objects.get(observation=observation)
    assert Observation.objects.get(pk=observation.pk).status == "decided"
    assert decision.call_raised
    assert VisitState.objects.get(visit=observation.visit).last_ts == observation.ts
    assert RobotCommand.objects.filter(decision=decision, name="speak").count() == 1
    return decision


def test_a_worker_killed_mid_decision_leaves_it_to_the_next_worker_exactly_once(
    broker, visit, tmp_path
):
    app, client, url = broker
    observation = the_frame_that_calls(visit, start=0.0)
    log = tmp_path / "workers.log"
    with transaction.atomic():
        # The visit's appraisal is held, so the worker stops inside its decision.
        VisitState.objects.select_for_update().get(visit=visit)
        with worker_process(url, ["perception"], log, "doomed") as doomed:
            worker_ready(app, "doomed")
            app.send_task("robot.perception.process_observation", args=[observation.pk])
            until(waiting_on_a_lock, "the worker inside the decision")
            kill(doomed)
    assert not Decision.objects.filter(observation=observation).exists()

    with worker_process(url, ["perception"], log, "successor"):
        until(
            lambda: Decision.objects.filter(observation=observation).exists(),
            "the decision, by the next worker",
        )
        until(lambda: broker_idle(client, "perception"), "every task done")
    decided_exactly_once(observation)
    alert = Alert.objects.get()
    assert alert.calls == 1 and alert.decision.observation_id == observation.pk


def test_the_database_dropping_a_decision_midway_keeps_none_of_it_and_the_retry_decides_once(
    broker, visit, tmp_path
):
    app, client, url = broker
    stream(visit, 0, 6, face="distressed")
    stream(visit, 6, 26, face="calm")
    open_alert = Alert.objects.get()
    observation = the_frame_that_calls(visit, start=26.0)
    log = tmp_path / "worker.log"
    with worker_process(url, ["perception"], log, "steady"):
        worker_ready(app, "steady")
        with transaction.atomic():
            # The patient's open alert is held: the worker waits with the decision, its
            # commands and the appraisal written in its transaction, the call not yet folded in.
            Alert.objects.select_for_update().get(pk=open_alert.pk)
            app.send_task("robot.perception.process_observation", args=[observation.pk])
            until(waiting_on_a_lock, "the worker midway through the decision")
            assert end_the_workers_database_connections() >= 1
        until(
            lambda: Decision.objects.filter(observation=observation).exists(),
            "the decision, on a retry",
        )
        until(lambda: broker_idle(client, "perception"), "every task done")
    decided_exactly_once(observation)
    open_alert.refresh_from_db()
    assert open_alert.calls == 2
    assert (
        Decision.objects.filter(visit=visit).count()
        == Observation.objects.filter(visit=visit).count()
    )
    said = log.read_text(errors="replace")
    assert f"observation {observation.pk}: the database failed" in said
    assert "the task is retried" in said


async def _messages(layer, channel: str, quiet_s: float = 2.0) -> list[dict]:
    """Every message that reached the channel, until none has come for ``quiet_s``."""
    received = []
    with suppress(TimeoutError):
        while True:
            received.append(await asyncio.wait_for(layer.receive(channel), timeout=quiet_s))
    return received


ESCALATION_ENV = {"RNA_ALERT_ESCALATE_AFTER_S": "10", "RNA_ALERT_SWEEP_S": "1"}
SWEEP_S = 1.0


def _escalated(alert) -> bool:
    return Alert.objects.filter(pk=alert.pk, escalated_at__isnull=False).exists()


def test_an_escalation_due_while_no_worker_runs_fires_once_when_a_worker_is_back(
    broker, redis_channel_layer, settings, visit, tmp_path
):
    app, client, url = broker
    settings.ALERT_ESCALATE_AFTER_S = 10
    layer = get_channel_layer()
    channel = async_to_sync(layer.new_channel)()
    async_to_sync(layer.group_add)(ward_group(visit.patient.ward_id), channel)
    log = tmp_path / "workers.log"

    with beat_process(url, tmp_path / "beat.log", tmp_path / "beat-schedule", **ESCALATION_ENV):
        with worker_process(url, ["default"], log, "doomed", **ESCALATION_ENV) as doomed:
            worker_ready(app, "doomed")
            stream(visit, 0, 6, face="distressed")
            alert = Alert.objects.get()
            kill(doomed)
        # Its due time waits in the database while no worker runs; beat's sweeps queue up.
        until(lambda: timezone.now() > alert.escalate_at + datetime.timedelta(seconds=3), "due")
        assert not _escalated(alert)
        with worker_process(url, ["default"], log, "successor", **ESCALATION_ENV):
            until(lambda: _escalated(alert), "the escalation, by the next worker")
            sweep = app.send_task("dashboard.sweep_alerts")
            assert sweep.get(timeout=DEADLINE_S)["escalated"] == 0
    alert.refresh_from_db()
    assert alert.escalate_at is None and alert.escalated_at > alert.raised_at
    kinds = [m["payload"]["kind"] for m in async_to_sync(_messages)(layer, channel)]
    assert kinds.count("alert.escalated") == 1
    async_to_sync(layer.group_discard)(ward_group(visit.patient.ward_id), channel)


@pytest.fixture
def private_redis(tmp_path):
    """A Redis server of the drill's own, which it may restart (never the shared one)."""
    binary = shutil.which("redis-server")
    if binary is None:
        if os.environ.get("RNA_REQUIRE_SERVICES") == "1":
            pytest.fail("redis-server is not installed; RNA_REQUIRE_SERVICES=1")
        pytest.skip("redis-server is not installed")
    port = bench_pipeline.free_port()
    command = [binary, "--port", str(port), "--bind", "127.0.0.1", "--save", "", "--appendonly"]
    command += ["no", "--dir", str(tmp_path)]
    log = open(tmp_path / "redis.log", "ab")  # noqa: SIM115 (closed below)

    class Server:
        url = f"redis://127.0.0.1:{port}/0"
        process = None

        def start(self):
            self.process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT)
            client = redis.Redis.from_url(self.url, socket_connect_timeout=1)
            until(lambda: _answers(client), "the private Redis answering", timeout=30)
            client.close()

        def stop(self):
            if self.process and self.process.poll() is None:
                self.process.terminate()
                self.process.wait(timeout=30)

    server = Server()
    server.start()
    yield server
    server.stop()
    log.close()


def _answers(client) -> bool:
    try:
        return client.ping()
    except redis.RedisError:
        return False


def _second_patient_visit(visit):
    patient = Patient.objects.create(
        hospital_id="MRN-1002",
        full_name="Tom Reid",
        date_of_birth="1938-07-02",
        ward=visit.patient.ward,
        room="14",
    )
    return Visit.objects.create(robot=visit.robot, patient=patient)


def test_a_redis_restart_while_escalations_wait_loses_none_and_every_worker_keeps_running(
    private_redis, settings, visit, tmp_path
):
    settings.TASKS_IN_PROCESS = False
    settings.ALERT_ESCALATE_AFTER_S = 10
    settings.CHANNEL_LAYERS = redis_channel_layers(private_redis.url)
    url = private_redis.url
    app = create_app("rna-restart-drill")
    app.conf.update(broker_url=url, result_backend=url, task_always_eager=False)
    app.set_current()
    log = tmp_path / "worker.log"
    try:
        with (
            worker_process(url, ["default"], log, "steady", **ESCALATION_ENV) as worker,
            beat_process(
                url, tmp_path / "beat.log", tmp_path / "beat-schedule", **ESCALATION_ENV
            ) as beat,
        ):
            worker_ready(app, "steady")
            stream(visit, 0, 6, face="distressed")
            during = Alert.objects.get(patient=visit.patient)
            time.sleep(4)
            later = _second_patient_visit(visit)
            stream(later, 0, 6, face="distressed")
            after = Alert.objects.get(patient=later.patient)
            second = datetime.timedelta(seconds=1)
            # The broker goes down before the first alert is due and is back after it was due;
            # the second is still waiting when it comes back.
            until(lambda: timezone.now() >= during.escalate_at - 2 * second, "nearly due")
            private_redis.stop()
            until(lambda: timezone.now() >= during.escalate_at + 2 * second, "due in the outage")
            private_redis.start()
            back, due = timezone.now(), after.escalate_at
            assert due > back
            layer = get_channel_layer()
            channel = async_to_sync(layer.new_channel)()
            async_to_sync(layer.group_add)(ward_group(visit.patient.ward_id), channel)
            until(lambda: _escalated(during) and _escalated(after), "both escalations")
            worker_ready(app, "steady")
            assert worker.poll() is None and beat.poll() is None
            kinds = [
                (m["payload"]["kind"], m["payload"]["data"]["alert"])
                for m in async_to_sync(_messages)(layer, channel)
            ]
    finally:
        app.close()
        rna_app.set_current()
    during.refresh_from_db()
    after.refresh_from_db()
    # Within the sweep interval of its due time (and of the broker's return, for the first),
    # with a few seconds for the worker to reconnect.
    assert back < during.escalated_at <= back + datetime.timedelta(seconds=SWEEP_S + 5)
    assert due <= after.escalated_at <= due + datetime.timedelta(seconds=SWEEP_S + 2)
    assert kinds.count(("alert.escalated", after.pk)) == 1
    assert "Unrecoverable error" not in log.read_text(errors="replace")


def test_after_a_redis_restart_robots_and_dashboards_reconnect_and_nothing_recorded_is_lost(
    private_redis, tmp_path
):
    # Two pool processes, as RNA's perception workers run: one reads a frame while the other
    # is free when the broker goes.
    stack = bench_pipeline.start_stack(tmp_path, database_url_for_workers(), private_redis.url, 2)
    try:
        ward_id, fleet, cookie = bench_pipeline.prepare_ward(1)
        restarted = {}

        def restart_redis_while_streaming():
            time.sleep(10)
            private_redis.stop()
            private_redis.start()
            restarted["at"] = time.time()

        restarter = threading.Thread(target=restart_redis_while_streaming)
        restarter.start()
        # Distressed for 8 s (a call), happy for 12 s, distressed again (a call after the restart).
        raw = bench_pipeline.run_once(stack, ward_id, fleet, cookie, fps=5, seconds=28, drain_s=60)
        restarter.join()
        alive = {role: process.poll() is None for role, process in stack.processes.items()}
    finally:
        stack.stop()
    # Every worker, beat and the server came through the restart.
    assert all(alive.values()), alive
    report = bench_pipeline.analyse(raw, fleet)
    counts = report["counts"]
    after = [(at, m["kind"]) for at, m in raw.ward_messages if at > restarted["at"]]

    robot = raw.robots[0]
    assert robot.tally.reconnects >= 1
    assert RobotSession.objects.filter(robot_id=fleet[0].robot_id).count() == 1
    assert raw.dashboard_errors, "the dashboard's socket was dropped and reopened"
    assert "decision" in {kind for _, kind in after}
    assert {"alert.updated", "alert.raised"} & {kind for _, kind in after}
    assert any(at > restarted["at"] for at in robot.command_arrivals.values())
    # Nothing recorded was lost: every observation was decided or, superseded, shed; every
    # command reached the robot (those sent during the outage when it reconnected).
    assert raw.drained and counts["still_waiting"] == 0
    assert counts["observations_stored"] == counts["decided"] + counts["shed"]
    assert counts["commands_not_delivered"] == 0
    alert = Alert.objects.get()
    assert alert.calls == counts["calls_raised"] >= 2


# Four robots at 8 frames a second of real JPEG frames: three to five times what one perception
# worker reads on a 2-core machine (measured: 6 to 10 frames a second), and still more than it
# reads when the robots, simulated in this process, cannot keep their rate on a busy machine.
OVERLOAD_ROBOTS = 4
OVERLOAD_FPS = 8


@pytest.mark.slow
def test_at_twice_the_workers_capacity_every_patient_gets_a_fair_share_and_is_called_in_time(
    redis_url, tmp_path
):
    stack = bench_pipeline.start_stack(tmp_path, database_url_for_workers(), redis_url, 1)
    try:
        ward_id, fleet, cookie = bench_pipeline.prepare_ward(OVERLOAD_ROBOTS)
        # One robot first, unmeasured: the worker loads its models.
        bench_pipeline.run_once(stack, ward_id, fleet[:1], cookie, fps=5, seconds=4)
        # Every robot's patient is distressed from its first frame for 8 s (bench_pipeline).
        raw = bench_pipeline.run_once(
            stack, ward_id, fleet, cookie, fps=OVERLOAD_FPS, seconds=8, drain_s=60
        )
        alive = {role: process.poll() is None for role, process in stack.processes.items()}
    finally:
        stack.stop()

    assert all(alive.values()), alive
    decided, shed, call_after_s = {}, 0, {}
    for robot in fleet:
        frames = Observation.objects.filter(robot_id=robot.robot_id, received_at__gte=raw.started)
        statuses = dict(frames.values_list("status").annotate(n=Count("pk")))
        assert set(statuses) <= {"decided", "shed"}, (robot.serial, statuses)
        decided[robot.serial] = statuses.get("decided", 0)
        shed += statuses.get("shed", 0)
        first = frames.order_by("ts").values_list("ts", flat=True).first()
        call = (
            Decision.objects.filter(observation__in=frames, call_raised=True)
            .order_by("ts")
            .values_list("ts", flat=True)
            .first()
        )
        call_after_s[robot.serial] = None if call is None else (call - first).total_seconds()
    assert shed > 0, "the workers kept up: the drill did not overload them"
    # Each robot's patient had a fair share of the workers, and each was called within 5 s.
    assert max(decided.values()) <= 1.5 * min(decided.values()), decided
    assert all(s is not None and s <= 5.0 for s in call_after_s.values()), call_after_s


class Link:
    """The network between a robot and the server: it can freeze, and cut the server's side."""

    def __init__(self, upstream_port: int):
        self.upstream_port = upstream_port
        self.flowing = asyncio.Event()
        self.flowing.set()
        self.server_sides: list[asyncio.StreamWriter] = []

    async def start(self) -> int:
        self.server = await asyncio.start_server(self._pipe, "127.0.0.1", 0)
        return self.server.sockets[0].getsockname()[1]

    async def _pipe(self, reader, writer):
        upstream_reader, upstream = await asyncio.open_connection("127.0.0.1", self.upstream_port)
        self.server_sides.append(upstream)
        await asyncio.gather(
            self._copy(reader, upstream),
            self._copy(upstream_reader, writer),
            return_exceptions=True,
        )

    async def _copy(self, source, destination):
        while chunk := await source.read(65536):
            await self.flowing.wait()
            destination.write(chunk)
            await destination.drain()

    def freeze(self):
        self.flowing.clear()

    def cut_the_server_side(self):
        for upstream in self.server_sides:
            upstream.transport.abort()

    def close(self):
        self.flowing.set()
        self.server.close()


async def _until_async(condition, what: str, timeout: float = DEADLINE_S):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return
        await asyncio.sleep(0.05)
    raise AssertionError(f"{what}: not within {timeout:g} s")


def test_a_robot_whose_link_drops_stops_by_its_deadman_and_the_ward_shows_it_offline(
    redis_channel_layer, tmp_path
):
    stack = bench_pipeline.start_stack(tmp_path, database_url_for_workers(), redis_channel_layer, 1)
    try:
        ward_id, (robot, *_), cookie = bench_pipeline.prepare_ward(1)
        asyncio.run(_drive_then_drop(stack, ward_id, robot, cookie))
    finally:
        stack.stop()
    session = RobotSession.objects.get(robot_id=robot.robot_id)
    assert session.ended_at is not None


async def _drive_then_drop(stack, ward_id, robot, cookie):
    link = Link(stack.port)
    port = await link.start()
    simulated = SimulatedRobot(
        f"ws://127.0.0.1:{port}/ws/robot/",
        robot.serial,
        robot.token,
        robot.patient,
        SCENARIOS["calm"],
        say=lambda message: None,
    )
    ward = await websockets.connect(
        f"ws://127.0.0.1:{stack.port}/ws/wards/{ward_id}/",
        origin=stack.base_url,
        additional_headers={"Cookie": cookie},
    )
    streaming = asyncio.ensure_future(simulated.run(0))
    try:
        await _until_async(lambda: simulated.session is not None, "the robot signed in")
        the_robot = await asyncio.to_thread(Robot.objects.get, pk=robot.robot_id)
        await asyncio.to_thread(
            commands.issue, the_robot, "drive", {"throttle": 0.5, "turn": 0.0}, hold_s=5
        )

        def moving() -> bool:
            simulated.base.tick(time.time())
            return simulated.base.moving

        await _until_async(moving, "the robot driving")
        # The link freezes: no more drive commands reach the robot, whose socket stays open.
        link.freeze()
        await _until_async(lambda: not moving(), "the robot stopped by its deadman")
        assert simulated.tally.reconnects == 0
        assert simulated.base.drive_expires_at <= time.time()
        # The server's side of the link goes too: the ward hears that the robot is offline.
        link.cut_the_server_side()
        while True:
            message = json.loads(await asyncio.wait_for(ward.recv(), timeout=DEADLINE_S))
            if message["kind"] == "robot.offline" and message["data"]["robot"] == robot.robot_id:
                break
    finally:
        streaming.cancel()
        with suppress(asyncio.CancelledError):
            await streaming
        await ward.close()
        link.close()
