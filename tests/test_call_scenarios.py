"""The calls a nurse relies on, streamed over the robot protocol as robots send them.

Robots connect to the real ASGI application and stream at 5 frames a second in real time, each
with the face estimate its client read (so perception is not in the way), four scenarios at a time:
each is one robot beside one patient on a ward of its own. The decisions are the embedded
default's, made in process as they come. Then, per scenario, what a nurse relies on: the call
that must come, and how soon after the state began; no call where none is due; no face that
flickers on a calm patient; a robot clock that steps an hour forward and back in the middle of
a distress episode silences nothing.
"""

import asyncio
import json
import random
import time
from dataclasses import dataclass, field

import pytest
from channels.db import database_sync_to_async
from django.db.models import Count

from dashboard import alerts
from dashboard.models import Alert
from robot import task_queue
from robot.models import Decision, Observation, Patient, Robot, Ward
from tests.robots import RobotSocket

pytestmark = [pytest.mark.slow, pytest.mark.embedded, pytest.mark.django_db(transaction=True)]

db = database_sync_to_async
FPS = 5
SECONDS = 30
ONSET = 10.0
HOUR = 3600.0


def face(valence: float) -> dict:
    valence = max(-1.0, min(1.0, valence))
    happy, negative = max(0.0, valence), max(0.0, -valence)
    probabilities = {"happiness": happy, "sadness": negative, "neutral": 1 - happy - negative}
    return {"face": {"probabilities": probabilities, "confidence": 0.9}}


@dataclass
class Scenario:
    """What the robot reads at each second of the stream, and how its clock behaves."""

    name: str
    valence: object  # seconds -> valence
    sound: object = lambda t, rnd: rnd.gauss(60, 3)
    head: object = lambda t, rnd: abs(rnd.gauss(2, 2))
    clock: object = lambda t: 0.0  # seconds -> offset of the robot's clock
    sent: list = field(default_factory=list)  # (seconds into the stream, robot ts)


def calm(t, rnd):
    return rnd.gauss(0.0, 0.15)


def distressed_from_the_onset(t, rnd):
    return rnd.gauss(-0.7, 0.15) if t >= ONSET else calm(t, rnd)


def quiet_from_the_onset(t, rnd):
    return rnd.gauss(36, 4) if t >= ONSET else rnd.gauss(60, 3)


def looking_down_from_the_onset(t, rnd):
    return rnd.gauss(25, 5) if t >= ONSET else abs(rnd.gauss(2, 2))


def a_spike_every_three_seconds(t, rnd):
    return -0.9 if round(t * FPS) % 15 == 7 else calm(t, rnd)


def distressed_every_other_second(t, rnd):
    return rnd.gauss(-0.7, 0.1) if t >= ONSET and int(t - ONSET) % 2 == 0 else calm(t, rnd)


def a_clock_an_hour_ahead_then_an_hour_behind(t):
    if ONSET + 1 <= t < ONSET + 4:
        return HOUR
    if ONSET + 4 <= t < ONSET + 7:
        return -HOUR
    return 0.0


SCENARIOS = [
    Scenario("sustained distress", distressed_from_the_onset),
    Scenario(
        "silent, looking down",
        calm,
        sound=quiet_from_the_onset,
        head=looking_down_from_the_onset,
    ),
    Scenario("single-frame spikes", a_spike_every_three_seconds),
    Scenario("a noisy room", calm, sound=lambda t, rnd: rnd.gauss(78, 4)),
    Scenario("distress flickering every second", distressed_every_other_second),
    Scenario("a calm stretch", calm),
    Scenario(
        "distress while the clock steps an hour forward and back",
        distressed_from_the_onset,
        clock=a_clock_an_hour_ahead_then_an_hour_behind,
    ),
]


@db
def a_ward_with_a_robot(number: int):
    ward = Ward.objects.create(name=f"Scenario ward {number}")
    robot = Robot.objects.create(name=f"S{number}", serial=f"SC-{number:04d}", ward=ward)
    patient = Patient.objects.create(
        hospital_id=f"SCN-{number}",
        full_name=f"Scenario patient {number}",
        date_of_birth="1945-05-05",
        ward=ward,
        room=str(number),
        assigned_robot=robot,
    )
    return robot, robot.issue_token(), patient


async def connected(number: int) -> RobotSocket:
    robot, token, patient = await a_ward_with_a_robot(number)
    socket = await RobotSocket().connect()
    await socket.hello(robot, token)
    await socket.start_visit(patient)
    return socket


async def stream(scenario: Scenario, number: int, socket: RobotSocket, started: float) -> None:
    rnd = random.Random(number)
    for frame in range(SECONDS * FPS):
        t = frame / FPS
        await asyncio.sleep(max(0.0, started + t - time.time()))
        ts = time.time() + scenario.clock(t)
        body = {
            "op": "observation",
            "id": f"o{frame}",
            "seq": frame + 10,
            "ts": ts,
            "sound_db": max(0.0, scenario.sound(t, rnd)),
            "head_pitch": max(-90.0, min(90.0, scenario.head(t, rnd))),
            "emotions": face(scenario.valence(t, rnd)),
        }
        await socket.socket.send_to(text_data=json.dumps(body))
        scenario.sent.append((t, time.time()))
    # Every frame's answer (acks, notices, commands) before the socket closes.
    deadline = time.monotonic() + 10
    acks = 0
    while acks < SECONDS * FPS and time.monotonic() < deadline:
        message = await socket.receive(timeout=5)
        acks += message["op"] == "ack"
    await socket.close()


@pytest.fixture
def embedded(settings):
    settings.TASKS_IN_PROCESS = True
    settings.CHANNEL_LAYERS = {"default": {"BACKEND": "channels.layers.InMemoryChannelLayer"}}


# Robots that stream together: as many as the embedded default decides in time on a 2-core
# machine that is running other tests beside this one (how many fit is bench_pipeline's to say).
WAVE = 4


@pytest.fixture
async def streamed(embedded, baseline):
    task_queue.bind_server_loop(asyncio.get_running_loop())
    numbered = list(enumerate(SCENARIOS, start=1))
    for wave in range(0, len(numbered), WAVE):
        together = numbered[wave : wave + WAVE]
        # One after the other, as robots that have been on the ward all along (parallel
        # sign-ins from one address take turns: robot.link.limits).
        sockets = [await connected(n) for n, _ in together]
        started = time.time() + 0.5
        await asyncio.gather(
            *(
                stream(scenario, n, socket, started)
                for (n, scenario), socket in zip(together, sockets, strict=True)
            )
        )
        # The last frames' decisions, on the task thread.
        for _ in range(100):
            if not await db(Observation.objects.filter(status="pending").exists)():
                break
            await asyncio.sleep(0.2)
    task_queue.bind_server_loop(None)


@db
def outcome(number: int):
    decisions = list(Decision.objects.filter(patient__hospital_id=f"SCN-{number}").order_by("ts"))
    observations = Observation.objects.filter(robot__serial=f"SC-{number:04d}")
    statuses = dict(observations.values_list("status").annotate(n=Count("pk")))
    return decisions, observations.count(), statuses


def seconds_to_call(decisions, scenario: Scenario) -> float | None:
    """From the state's onset to the call, on the robot's own timeline (its first frame)."""
    called = [d for d in decisions if d.call_raised]
    if not called:
        return None
    return (called[0].ts - decisions[0].ts).total_seconds() - ONSET


async def test_the_calls_a_nurse_relies_on(streamed):
    results = {}
    for number, scenario in enumerate(SCENARIOS, start=1):
        decisions, stored, statuses = await outcome(number)
        results[scenario.name] = (decisions, stored, statuses)
        # Every frame was stored and decided, none refused, none left waiting; a machine busier
        # than the ward's sheds a robot's oldest waiting frames (robot.claim), and the calls
        # below must come all the same (how many robots fit is bench_pipeline's to measure).
        assert stored == SECONDS * FPS, scenario.name
        assert set(statuses) <= {"decided", "shed"}, (scenario.name, statuses)
        assert statuses["decided"] >= stored / 4, (scenario.name, statuses)
    # However busy the machine, every robot's patient had a fair share of the decisions.
    for wave in range(0, len(SCENARIOS), WAVE):
        shares = [results[s.name][2]["decided"] for s in SCENARIOS[wave : wave + WAVE]]
        assert max(shares) <= 1.5 * min(shares), shares

    def latency(name):
        return seconds_to_call(results[name][0], next(s for s in SCENARIOS if s.name == name))

    def calls(name):
        return sum(d.call_raised for d in results[name][0])

    assert 1.5 <= latency("sustained distress") <= 3.5
    assert calls("sustained distress") == 1
    assert 2 <= latency("silent, looking down") <= 10
    assert calls("silent, looking down") == 1
    assert calls("single-frame spikes") == 0
    assert calls("a noisy room") == 0
    assert calls("distress flickering every second") == 0
    assert calls("a calm stretch") == 0
    calm_faces = [d.expression for d in results["a calm stretch"][0]]
    assert sum(1 for a, b in zip(calm_faces, calm_faces[1:], strict=False) if a != b) == 0
    # The clock's steps were re-based on the server's, and silenced nothing.
    stepped = "distress while the clock steps an hour forward and back"
    assert 1.5 <= latency(stepped) <= 5
    times = [d.ts for d in results[stepped][0]]
    assert times == sorted(times)
    assert all(
        abs((later - earlier).total_seconds()) < 2
        for earlier, later in zip(times, times[1:], strict=False)
    )
    rebased = await db(
        Observation.objects.filter(robot__serial=f"SC-{len(SCENARIOS):04d}").exclude(clock={}).count
    )()
    assert rebased >= 25


def test_a_relapse_after_acknowledgement_re_alerts_and_after_resolution_is_a_new_alert(
    settings, nurse, visit
):
    import datetime

    from django.utils import timezone

    from tests.cognition import stream as decide_stream

    settings.ALERT_REALERT_AFTER_S = 10
    decide_stream(visit, 0, 6, face="distressed")
    alert = Alert.objects.get(patient=visit.patient)
    alerts.acknowledge(alert, nurse)
    # Still calling past the re-alert time: announced again as unanswered.
    decide_stream(visit, 6, 9, face="distressed")
    alerts.sweep(timezone.now() + datetime.timedelta(seconds=11))
    alert.refresh_from_db()
    assert (alert.state, alert.realerts) == ("active", 1)
    # Resolved, calm for a while, then distressed again: a new alert.
    alerts.resolve(alert, nurse, Alert.Outcome.NEEDED)
    decide_stream(visit, 9, 30, face="calm")
    decide_stream(visit, 30, 36, face="distressed")
    assert Alert.objects.filter(patient=visit.patient).count() == 2
    assert Alert.objects.filter(patient=visit.patient, state="active").count() == 1
