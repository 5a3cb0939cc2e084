"""The end-to-end benchmark: simulated robots against a running stack, timed from the robots' side.

The stack is started for the run: one ASGI server (daphne), and with Redis the Celery workers
(perception; cognition and default; beat), on a database and a Redis database of the
benchmark's own. Robots are ``robot.tooling.simulator.SimulatedRobot``s streaming real JPEG
frames; a signed-in ward socket listens as a nurse's dashboard does. Every latency is measured on
this machine's one clock: an observation's ``ts`` is the moment its frame left the robot, and the
robot and the dashboard note when a command or an alert arrived.

A command goes to the robot only when a decision changes what it does (its face, recording,
a call), and an alert only when a call starts; so those figures come from fewer frames than
the decisions, and the report gives how many for every figure.
"""

import asyncio
import datetime
import json
import math
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from contextlib import suppress
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit, urlunsplit

import dj_database_url
import psutil
import websockets
from django.conf import settings
from django.contrib.auth import (
    BACKEND_SESSION_KEY,
    HASH_SESSION_KEY,
    SESSION_KEY,
    get_user_model,
)
from django.contrib.sessions.backends.db import SessionStore
from django.db import connections
from django.db.models import Count

from robot.link.limits import daphne_options
from robot.models import Decision, Observation, Patient, Robot, RobotCommand, Visit, Ward
from robot.tooling.scenarios import DISTRESSED, HAPPY, Phase, Scenario
from robot.tooling.simulator import SimulatedRobot

BENCH_DATABASE = "rna_bench"
BENCH_REDIS_DB = 13
BENCH_WARD = "Benchmark ward"
# Distress long enough to call the nurses, then a smile long enough to show on the robot's face.
SCENARIO = Scenario(
    "bench",
    "distressed for 8 s, then happy for 12 s, repeated",
    (Phase(8, DISTRESSED), Phase(12, HAPPY)),
)
TARGETS_MS = {"frame_to_command": 150.0, "frame_to_alert": 250.0}
CAPACITY_P95_MS = 500.0
# The decision's own timings (timings_ms), in the order a frame goes through them.
PERCEPTION_STAGES = ["decode", "face_detection", "expression", "head_pitch", "identity"]
COGNITION_STAGES = ["decision"]
# Figures from fewer samples than this say little about a p95.
FEW_SAMPLES = 20


class BenchError(Exception):
    """The benchmark cannot run as asked; the message says why."""


# ---------------------------------------------------------------- where it runs


def bench_database_url(database_url: str, name: str = BENCH_DATABASE) -> str:
    """The benchmark's own database on the server ``database_url`` names."""
    parts = urlsplit(database_url)
    if name.startswith("test_"):
        raise BenchError(f"{name!r} looks like a test database; the benchmark keeps its own")
    return urlunsplit((parts.scheme, parts.netloc, f"/{name}", parts.query, ""))


def bench_redis_url(redis_url: str, db: int = BENCH_REDIS_DB) -> str:
    """The benchmark's own database number on the Redis server ``redis_url`` names."""
    if db == 15:
        raise BenchError("Redis database 15 is the tests'; give the benchmark another one")
    parts = urlsplit(redis_url)
    return urlunsplit((parts.scheme, parts.netloc, f"/{db}", "", ""))


def create_postgresql_database(url: str) -> None:
    """Create the database ``url`` names unless it exists (connecting to its server's own)."""
    import psycopg

    config = dj_database_url.parse(url)
    server = urlunsplit(urlsplit(url)._replace(path="/postgres"))
    with psycopg.connect(server, autocommit=True) as conn:
        exists = conn.execute(
            "SELECT 1 FROM pg_database WHERE datname = %s", [config["NAME"]]
        ).fetchone()
        if not exists:
            conn.execute(f'CREATE DATABASE "{config["NAME"]}"')


def use_database(config: dict) -> None:
    """Point this process's own reads and writes at ``config``, as the test runner does."""
    connections.close_all()
    configured = connections.configure_settings({"default": dict(config)})["default"]
    settings.DATABASES["default"] = configured
    connections.settings["default"] = configured
    with suppress(AttributeError):
        del connections["default"]


def sqlite_config(data_dir: Path) -> dict:
    """The embedded default's database in ``data_dir``, as rna_site.settings makes it."""
    return {
        "ENGINE": "django.db.backends.sqlite3",
        "NAME": data_dir / "rna.sqlite3",
        "OPTIONS": {
            "transaction_mode": "IMMEDIATE",
            "timeout": 20,
            "init_command": "PRAGMA journal_mode=WAL;",
        },
    }


def flush_redis(url: str) -> None:
    import redis

    client = redis.Redis.from_url(url, socket_connect_timeout=2)
    try:
        client.flushdb()
    finally:
        client.close()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ---------------------------------------------------------------- the stack


@dataclass
class Stack:
    """The processes started for a run, by role, and where the robots reach them."""

    port: int
    env: dict
    data_dir: Path
    processes: dict[str, subprocess.Popen] = field(default_factory=dict)
    logs: list = field(default_factory=list)

    @property
    def robot_url(self) -> str:
        return f"ws://127.0.0.1:{self.port}/ws/robot/"

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, role: str, *args: str) -> None:
        log = open(self.data_dir / f"{role}.log", "wb")  # noqa: SIM115 (closed by stop)
        self.logs.append(log)
        self.processes[role] = subprocess.Popen(
            [sys.executable, *args],
            cwd=settings.BASE_DIR,
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
        )

    def check_running(self) -> None:
        for role, process in self.processes.items():
            if process.poll() is not None:
                tail = (self.data_dir / f"{role}.log").read_text(errors="replace")[-2000:]
                raise BenchError(f"{role} exited with code {process.returncode}:\n{tail}")

    def stop(self) -> None:
        for process in self.processes.values():
            if process.poll() is None:
                process.terminate()
        for process in self.processes.values():
            try:
                process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        for log in self.logs:
            log.close()


def stack_env(data_dir: Path, database_url: str | None, redis_url: str | None) -> dict:
    env = {
        key: value
        for key, value in os.environ.items()
        if key not in ("DATABASE_URL", "REDIS_URL", "RNA_TASKS_IN_PROCESS")
    }
    env.update(
        RNA_DATA_DIR=str(data_dir),
        SECRET_KEY=settings.SECRET_KEY,
        LOG_LEVEL="WARNING",
        DJANGO_SETTINGS_MODULE="rna_site.settings",
        PYTHONUNBUFFERED="1",
    )
    if database_url:
        env["DATABASE_URL"] = database_url
    if redis_url:
        env["REDIS_URL"] = redis_url
    return env


def start_stack(
    data_dir: Path, database_url: str | None, redis_url: str | None, perception_concurrency: int
) -> Stack:
    """daphne, and with Redis the Celery workers and beat; returns once they all answer."""
    stack = Stack(free_port(), stack_env(data_dir, database_url, redis_url), data_dir)
    try:
        stack.start(
            "daphne", "-m", "daphne", "-b", "127.0.0.1", "-p", str(stack.port),
            *daphne_options(), "rna_site.asgi:application",
        )  # fmt: skip
        if redis_url:
            worker = ["-m", "celery", "-A", "rna_site", "worker", "-l", "WARNING"]
            quiet = ["--without-gossip", "--without-mingle"]
            stack.start(
                "perception worker", *worker, "-Q", "perception",
                "-c", str(perception_concurrency), "-n", "bench-perception@%h", *quiet,
            )  # fmt: skip
            stack.start(
                "default worker", *worker, "-Q", "default", "-c", "1",
                "-n", "bench-default@%h", *quiet,
            )  # fmt: skip
            stack.start(
                "beat", "-m", "celery", "-A", "rna_site", "beat", "-l", "WARNING",
                "-s", str(data_dir / "beat-schedule"),
            )  # fmt: skip
        _wait_for_http(stack)
        if redis_url:
            _wait_for_workers(stack, redis_url, {"bench-perception", "bench-default"})
    except BaseException:
        stack.stop()
        raise
    return stack


def _wait_for_http(stack: Stack, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        stack.check_running()
        try:
            urllib.request.urlopen(f"{stack.base_url}/accounts/login/", timeout=5).close()
            return
        except urllib.error.HTTPError:
            # Any answer will do: pages need collected static files, sockets do not.
            return
        except OSError:
            pass
        time.sleep(0.3)
    raise BenchError(f"daphne did not answer on {stack.base_url} in {timeout:g} s")


def _wait_for_workers(stack: Stack, redis_url: str, names: set[str], timeout: float = 120):
    from celery import Celery

    # A bare app: pinging workers needs only the broker, not the site's task configuration.
    app = Celery("rna-bench-control", broker=redis_url, backend=redis_url, set_as_current=False)
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            stack.check_running()
            # A connection of its own, closed at once: a pooled one left listening would hang
            # a process forked from this one (kombu closes pooled connections after a fork).
            with app.connection_for_write() as connection:
                replies = app.control.ping(timeout=1.0, connection=connection) or []
            answered = {name.split("@")[0] for reply in replies for name in reply}
            if names <= answered:
                return
        raise BenchError(f"the workers {sorted(names)} did not answer in {timeout:g} s")
    finally:
        app.close()


# ---------------------------------------------------------------- the ward it drives


@dataclass
class BenchRobot:
    robot_id: int
    serial: str
    token: str
    patient: str


def prepare_ward(robots: int) -> tuple[int, list[BenchRobot], str]:
    """The benchmark's ward with ``robots`` robots and patients, and a signed-in session.

    Returns the ward's id, the robots (each with a fresh token) and the session cookie.
    """
    from robot.knowledge.rule_bases import ensure_baseline

    ensure_baseline()
    ward, _ = Ward.objects.get_or_create(name=BENCH_WARD)
    fleet = []
    for number in range(1, robots + 1):
        robot, _ = Robot.objects.get_or_create(
            serial=f"BENCH-{number:03d}", defaults={"name": f"Bench {number}", "ward": ward}
        )
        patient, _ = Patient.objects.get_or_create(
            hospital_id=f"BENCH-P{number:03d}",
            defaults={
                "full_name": f"Bench Patient {number}",
                "date_of_birth": "1950-01-01",
                "ward": ward,
                "room": str(number),
                "assigned_robot": robot,
            },
        )
        fleet.append(BenchRobot(robot.pk, robot.serial, robot.issue_token(), patient.hospital_id))
    # A person who may watch every ward, signed in the way a browser is.
    watcher, _ = get_user_model().objects.get_or_create(
        username="bench-watcher", defaults={"is_staff": True, "is_superuser": True}
    )
    session = SessionStore()
    session[SESSION_KEY] = str(watcher.pk)
    session[BACKEND_SESSION_KEY] = "django.contrib.auth.backends.ModelBackend"
    session[HASH_SESSION_KEY] = watcher.get_session_auth_hash()
    session.create()
    return ward.pk, fleet, f"{settings.SESSION_COOKIE_NAME}={session.session_key}"


def end_visits(robot_ids: list[int]) -> None:
    """Each run starts new visits, so its appraisal starts afresh and its records are its own."""
    Visit.objects.filter(robot_id__in=robot_ids, ended_at__isnull=True).update(
        ended_at=datetime.datetime.now(tz=datetime.UTC)
    )


# ---------------------------------------------------------------- one run


class TimedRobot(SimulatedRobot):
    """A simulated robot that notes when each command arrives and stops sending on time,
    staying connected a while after so the last frames' commands still reach it."""

    def __init__(self, url: str, robot: BenchRobot, fps: float, send_for: float):
        super().__init__(
            url, robot.serial, robot.token, robot.patient, SCENARIO, fps, loop=True, say=_quiet
        )
        self.send_until = time.monotonic() + send_for
        self.command_arrivals: dict[str, float] = {}

    async def _observe(self, socket, reading) -> None:
        if time.monotonic() < self.send_until:
            await super()._observe(socket, reading)

    async def _telemetry(self, socket) -> None:
        if time.monotonic() < self.send_until:
            await super()._telemetry(socket)

    async def _obey(self, socket, command: dict) -> None:
        self.command_arrivals.setdefault(command["id"], time.time())
        await super()._obey(socket, command)


def _quiet(message: str) -> None:
    return None


@dataclass
class Raw:
    """What the robots and the dashboard saw in one run."""

    started: datetime.datetime
    seconds: float
    robots: list[TimedRobot]
    ward_messages: list[tuple[float, dict]]
    dashboard_errors: list[str]
    drained: bool
    usage: dict


async def _listen(url: str, cookie: str, origin: str, into: list, errors: list, ready):
    """A signed-in ward socket: every message and when it arrived, reconnecting if it drops."""
    while True:
        try:
            async with websockets.connect(
                url, origin=origin, additional_headers={"Cookie": cookie}
            ) as ward_socket:
                ready.set()
                async for raw in ward_socket:
                    into.append((time.time(), json.loads(raw)))
        except (OSError, websockets.exceptions.WebSocketException) as error:
            errors.append(f"{type(error).__name__}: {error}")
            await asyncio.sleep(0.5)


async def _run(stack, ward_id, fleet, cookie, fps, seconds, drain_s, monitor) -> Raw:
    started = datetime.datetime.now(tz=datetime.UTC)
    messages, errors, ready = [], [], asyncio.Event()
    ward_url = f"ws://127.0.0.1:{stack.port}/ws/wards/{ward_id}/"
    listener = asyncio.ensure_future(
        _listen(ward_url, cookie, stack.base_url, messages, errors, ready)
    )
    await asyncio.wait_for(ready.wait(), timeout=30)
    robots = [TimedRobot(stack.robot_url, each, fps, seconds) for each in fleet]
    done = asyncio.Event()

    async def stream(robot: TimedRobot, offset: float):
        # Spread over one frame interval, as real robots' clocks are.
        await asyncio.sleep(offset)
        robot.send_until += offset
        await robot.run(seconds + offset + drain_s, until=lambda r: done.is_set())

    monitor.start()
    streams = asyncio.gather(*(stream(r, i / (len(robots) * fps)) for i, r in enumerate(robots)))
    sampler = asyncio.ensure_future(monitor.sample_every(0.5))
    await asyncio.sleep(seconds + 1 / fps)
    drained = await _drain([each.robot_id for each in fleet], started, drain_s)
    # Commands and alerts already on their way still arrive.
    await asyncio.sleep(0.5)
    done.set()
    usage = monitor.stop(seconds)
    sampler.cancel()
    await streams
    listener.cancel()
    with suppress(asyncio.CancelledError):
        await listener
    return Raw(started, seconds, robots, messages, errors, drained, usage)


async def _drain(robot_ids: list[int], started, timeout: float) -> bool:
    """Wait until none of the run's observations is still waiting; False on timeout."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        waiting = await asyncio.to_thread(_waiting, robot_ids, started)
        if waiting == 0:
            return True
        await asyncio.sleep(0.2)
    return False


def _waiting(robot_ids: list[int], started) -> int:
    try:
        return Observation.objects.filter(
            robot_id__in=robot_ids, received_at__gte=started, status=Observation.Status.PENDING
        ).count()
    finally:
        connections.close_all()


def run_once(stack, ward_id, fleet, cookie, fps, seconds, drain_s=30.0) -> Raw:
    end_visits([each.robot_id for each in fleet])
    connections.close_all()
    return asyncio.run(_run(stack, ward_id, fleet, cookie, fps, seconds, drain_s, Monitor(stack)))


# ---------------------------------------------------------------- processes' CPU and memory


class Monitor:
    """CPU (per cent of one core, over the run) and peak memory of each process of the stack.

    Processes that come and go (a database server's backends, a pool's children) count for
    the CPU they used while seen, sampled every half second.
    """

    POSTGRESQL = "postgresql (whole server)"

    def __init__(self, stack: Stack):
        self.groups = {role: [p.pid] for role, p in stack.processes.items()}
        self.with_children = set(self.groups)
        self.groups["robots and dashboard (this process)"] = [os.getpid()]
        redis_pid = _listening_pid(stack.env.get("REDIS_URL"))
        if redis_pid:
            self.groups["redis-server"] = [redis_pid]
        if stack.env.get("DATABASE_URL"):
            self.groups[self.POSTGRESQL] = []
        self.first_cpu: dict[tuple[str, int], float] = {}
        self.last_cpu: dict[tuple[str, int], float] = {}
        self.peak_rss: dict[str, float] = {}
        self.seen: dict[str, int] = {}
        self.clock = 0.0

    def _processes(self, role: str) -> list[psutil.Process]:
        if role == self.POSTGRESQL:
            return [p for p in psutil.process_iter(["name"]) if p.info["name"] == "postgres"]
        found = []
        for pid in self.groups[role]:
            with suppress(psutil.Error):
                process = psutil.Process(pid)
                found.append(process)
                # A prefork worker's pool, counted with it (this process's children are the
                # stack's, counted on their own).
                if role in self.with_children:
                    found.extend(process.children(recursive=True))
        return found

    def sample(self) -> None:
        for role in self.groups:
            rss, processes = 0, self._processes(role)
            for process in processes:
                with suppress(psutil.Error):
                    times = process.cpu_times()
                    key = (role, process.pid)
                    self.first_cpu.setdefault(key, times.user + times.system)
                    self.last_cpu[key] = times.user + times.system
                    rss += process.memory_info().rss
            self.peak_rss[role] = max(self.peak_rss.get(role, 0), rss / 2**20)
            self.seen[role] = len(processes)

    def start(self) -> None:
        self.clock = time.monotonic()
        self.sample()

    async def sample_every(self, seconds: float) -> None:
        while True:
            await asyncio.to_thread(self.sample)
            await asyncio.sleep(seconds)

    def stop(self, seconds: float) -> dict:
        wall = max(1e-6, time.monotonic() - self.clock)
        self.sample()
        used: dict[str, float] = {}
        for (role, pid), last in self.last_cpu.items():
            used[role] = used.get(role, 0.0) + last - self.first_cpu[(role, pid)]
        return {
            role: {
                "cpu_percent": round(100 * used.get(role, 0.0) / wall, 1),
                "peak_rss_mib": round(self.peak_rss.get(role, 0.0), 1),
                "processes": self.seen.get(role, 0),
            }
            for role in self.groups
        }


def _listening_pid(redis_url: str | None) -> int | None:
    if not redis_url:
        return None
    port = urlsplit(redis_url).port or 6379
    with suppress(psutil.Error):
        for conn in psutil.net_connections(kind="tcp"):
            if conn.status == psutil.CONN_LISTEN and conn.laddr.port == port and conn.pid:
                return conn.pid
    return None


# ---------------------------------------------------------------- the figures


def percentiles(values_ms: list[float]) -> dict:
    """p50, p95 and p99 (nearest rank), the largest and how many; None figures when empty."""
    ordered = sorted(values_ms)
    if not ordered:
        return {"n": 0, "p50": None, "p95": None, "p99": None, "max": None}

    def rank(q: float) -> float:
        return round(ordered[max(0, math.ceil(q * len(ordered)) - 1)], 1)

    return {
        "n": len(ordered),
        "p50": rank(0.50),
        "p95": rank(0.95),
        "p99": rank(0.99),
        "max": round(ordered[-1], 1),
    }


def _ms(later: float, earlier: float) -> float:
    return (later - earlier) * 1000


def analyse(raw: Raw, fleet: list[BenchRobot]) -> dict:
    """The report of one run: latencies per stage and end to end, throughput, losses, usage."""
    robot_ids = [each.robot_id for each in fleet]
    runs = Observation.objects.filter(robot_id__in=robot_ids, received_at__gte=raw.started)
    decisions = list(
        Decision.objects.filter(observation__in=runs).values(
            "pk",
            "ts",
            "decided_at",
            "timings_ms",
            "call_raised",
            "observation__received_at",
            "perception__frame__status",
            "perception__frame__batch",
        )
    )
    stages: dict[str, list[float]] = {
        "robot -> stored": [],
        "stored -> decided (queue, perception, cognition)": [],
    }
    frame_to_decided = []
    for d in decisions:
        sent, stored = d["ts"].timestamp(), d["observation__received_at"].timestamp()
        decided = d["decided_at"].timestamp()
        stages["robot -> stored"].append(_ms(stored, sent))
        stages["stored -> decided (queue, perception, cognition)"].append(_ms(decided, stored))
        frame_to_decided.append(_ms(decided, sent))
        for stage, ms in (d["timings_ms"] or {}).items():
            stages.setdefault(f"  {stage}", []).append(ms)

    arrivals = {}
    for robot in raw.robots:
        arrivals.update(robot.command_arrivals)
    commands = list(
        RobotCommand.objects.filter(decision__observation__in=runs).values(
            "key", "name", "decision__ts", "decision__decided_at"
        )
    )
    frame_to_command, decided_to_command, undelivered = [], [], 0
    for command in commands:
        arrived = arrivals.get(command["key"])
        if arrived is None:
            undelivered += 1
            continue
        frame_to_command.append(_ms(arrived, command["decision__ts"].timestamp()))
        decided_to_command.append(_ms(arrived, command["decision__decided_at"].timestamp()))
    stages["decided -> command at the robot"] = decided_to_command

    frame_to_timeline, frame_to_alert, alerts_seen = [], [], 0
    waiting_alerts: dict[int, list[float]] = {}
    for arrived, message in raw.ward_messages:
        kind, data = message.get("kind"), message.get("data", {})
        if kind in ("alert.raised", "alert.updated"):
            alerts_seen += 1
            waiting_alerts.setdefault(data.get("patient"), []).append(arrived)
        elif kind == "decision":
            sent = datetime.datetime.fromisoformat(data["ts"]).timestamp()
            frame_to_timeline.append(_ms(arrived, sent))
            # A call's alert is announced just before its decision, in the same commit.
            if data.get("call_raised") and waiting_alerts.get(data["patient"]):
                frame_to_alert.append(_ms(waiting_alerts[data["patient"]].pop(0), sent))

    sent = sum(robot.tally.observations for robot in raw.robots)
    by_status = dict(runs.values_list("status").annotate(n=Count("pk")).values_list("status", "n"))
    reasons = dict(
        runs.exclude(refusal="")
        .values_list("refusal")
        .annotate(n=Count("pk"))
        .values_list("refusal", "n")
    )
    robot_errors: dict[str, int] = {}
    for robot in raw.robots:
        for error in robot.tally.errors:
            robot_errors[error.get("code", "?")] = robot_errors.get(error.get("code", "?"), 0) + 1
    stored = sum(by_status.values())
    calls = sum(1 for d in decisions if d["call_raised"])
    return {
        "robots": len(fleet),
        "fps": raw.robots[0].fps if raw.robots else 0,
        "seconds": raw.seconds,
        "started": raw.started.isoformat(),
        "end_to_end_ms": {
            "frame_to_decided": percentiles(frame_to_decided),
            "frame_to_command": percentiles(frame_to_command),
            "frame_to_timeline_point": percentiles(frame_to_timeline),
            "frame_to_alert": percentiles(frame_to_alert),
        },
        "stages_ms": {stage: percentiles(stages[stage]) for stage in sorted(stages, key=_order)},
        "throughput_per_s": {
            "frames_sent": round(sent / raw.seconds, 2),
            "decisions": round(len(decisions) / raw.seconds, 2),
        },
        "counts": {
            "frames_sent": sent,
            "observations_stored": stored,
            "decided": by_status.get("decided", 0),
            "shed": by_status.get("shed", 0),
            "refused": by_status.get("refused", 0),
            "still_waiting": by_status.get("pending", 0),
            "commands": len(commands),
            "commands_not_delivered": undelivered,
            "calls_raised": calls,
            "alerts_at_dashboard": alerts_seen,
            "robot_reconnects": sum(robot.tally.reconnects for robot in raw.robots),
            "dashboard_reconnects": len(raw.dashboard_errors),
        },
        "dropped": {
            "not_stored": max(0, sent - stored),
            "robot_errors": robot_errors,
            "reasons": reasons,
            "drained": raw.drained,
        },
        "faces_per_network_pass": faces_per_pass(decisions),
        "processes": raw.usage,
    }


def faces_per_pass(decisions: list[dict]) -> dict:
    """How many faces the expression network read together for the decided frames with one
    (robot.pipeline): frames by batch size, and the mean, under ``settings.PERCEPTION_BATCH``."""
    sizes = [
        d["perception__frame__batch"] or 1
        for d in decisions
        if d["perception__frame__status"] == "face"
    ]
    by_size = {size: sizes.count(size) for size in sorted(set(sizes))}
    mean = round(statistics.fmean(sizes), 2) if sizes else None
    return {"limit": settings.PERCEPTION_BATCH, "frames_by_batch": by_size, "mean": mean}


STAGE_ORDER = [
    "robot -> stored",
    "stored -> decided (queue, perception, cognition)",
    *(f"  {stage}" for stage in PERCEPTION_STAGES + COGNITION_STAGES),
    "decided -> command at the robot",
]


def _order(stage: str) -> tuple[int, str]:
    return (STAGE_ORDER.index(stage) if stage in STAGE_ORDER else len(STAGE_ORDER) - 1, stage)


def verdicts(report: dict) -> dict:
    """Each target against its figure: met, or missed by how many milliseconds."""
    found = {}
    for figure, target in TARGETS_MS.items():
        p95 = report["end_to_end_ms"][figure]["p95"]
        found[figure] = {
            "target_p95_ms": target,
            "p95_ms": p95,
            "met": p95 is not None and p95 < target,
            "missed_by_ms": None if p95 is None or p95 < target else round(p95 - target, 1),
        }
    return found


def sustains(report: dict, max_shed: float) -> tuple[bool, str]:
    """Whether the run kept p95 frame → command within 500 ms and read enough of the frames.

    With too few commands for a p95 the frames' timeline points, which travel the same way
    from the decision, stand in.
    """
    figures = report["end_to_end_ms"]
    figure = "frame_to_command"
    if figures[figure]["n"] < FEW_SAMPLES:
        figure = "frame_to_timeline_point"
    p95 = figures[figure]["p95"]
    stored = max(1, report["counts"]["observations_stored"])
    shed = report["counts"]["shed"] / stored
    ok = p95 is not None and p95 <= CAPACITY_P95_MS and shed <= max_shed
    return ok, f"p95 {figure} {p95} ms, {shed:.0%} shed"


def machine() -> dict:
    load = os.getloadavg()
    return {
        "cpus": os.cpu_count(),
        "load_average": [round(x, 2) for x in load],
        "python": sys.version.split()[0],
        "platform": sys.platform,
    }


def table(report: dict) -> str:
    """The report as text: end-to-end figures, stages, counts and processes."""
    lines = [
        f"{report['robots']} robot(s) at {report['fps']:g} fps for {report['seconds']:g} s "
        f"({report.get('mode', '')}; load average {report.get('machine', {}).get('load_average')})",
        "",
        f"{'latency (ms)':<52}{'n':>6}{'p50':>9}{'p95':>9}{'p99':>9}{'max':>9}",
    ]

    def row(name: str, f: dict) -> str:
        cells = "".join(f"{'-' if f[k] is None else f[k]:>9}" for k in ("p50", "p95", "p99", "max"))
        return f"{name:<52}{f['n']:>6}{cells}"

    for name, figures in report["end_to_end_ms"].items():
        lines.append(row(name.replace("_", " ").replace("frame to", "frame ->"), figures))
    lines.append("stages:")
    for name, figures in report["stages_ms"].items():
        lines.append(row("  " + name, figures))
    if "targets" in report:
        lines.append("")
        for name, verdict in report["targets"].items():
            state = (
                "met"
                if verdict["met"]
                else "no samples"
                if verdict["p95_ms"] is None
                else f"MISSED by {verdict['missed_by_ms']} ms"
            )
            lines.append(
                f"target p95 {name.replace('_', ' ')} < {verdict['target_p95_ms']:g} ms: "
                f"{verdict['p95_ms']} ms, {state}"
            )
    t = report["throughput_per_s"]
    c = report["counts"]
    d = report["dropped"]
    lines += [
        "",
        f"throughput: {t['frames_sent']} frames/s sent, {t['decisions']} decisions/s",
        f"frames: {c['frames_sent']} sent, {c['observations_stored']} stored, {c['decided']} "
        f"decided, {c['shed']} shed, {c['refused']} refused, {c['still_waiting']} still waiting, "
        f"{d['not_stored']} not stored",
        f"commands: {c['commands']} ({c['commands_not_delivered']} not delivered); calls raised: "
        f"{c['calls_raised']}, alerts at the dashboard: {c['alerts_at_dashboard']}",
    ]
    if d["reasons"] or d["robot_errors"]:
        lines.append(f"why: {d['reasons']} robot errors: {d['robot_errors']}")
    batches = report.get("faces_per_network_pass")
    if batches:
        lines.append(
            f"faces per network pass (at most {batches['limit']}): mean {batches['mean']}; "
            f"frames by batch size {batches['frames_by_batch']}"
        )
    lines.append("")
    lines.append(f"{'process':<40}{'CPU % of a core':>16}{'peak RSS MiB':>14}{'procs':>7}")
    for role, usage in report["processes"].items():
        lines.append(
            f"{role:<40}{usage['cpu_percent']:>16}{usage['peak_rss_mib']:>14}"
            f"{usage['processes']:>7}"
        )
    return "\n".join(lines)


def temporary_data_dir() -> Path:
    return Path(tempfile.mkdtemp(prefix="rna-bench-"))


def remove_data_dir(path: Path) -> None:
    shutil.rmtree(path, ignore_errors=True)
