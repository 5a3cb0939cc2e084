"""Overload: the robots' patients share the workers fairly; each robot's oldest waiting frames
are shed, the newest read, and no call is ever lost."""

import json
import threading

import pytest
from django.db import close_old_connections, connection

from dashboard.models import Alert
from robot import claim, events, pipeline
from robot.link import intake
from robot.link.protocol import parse_robot_message
from robot.models import Decision, Observation, Patient, Robot, RobotSession, Visit
from robot.tasks import process_observation
from tests.cognition import stream
from tests.robots import jpeg_of_a_face

pytestmark = pytest.mark.django_db

KEPT = claim.WAITING_FRAMES_PER_ROBOT


def session_of(robot):
    return RobotSession.objects.create(robot=robot, key=f"s-{robot.pk}")


def frame_message(seq: int, ts: float):
    return parse_robot_message(
        json.dumps(
            {"op": "observation", "id": f"o{seq}", "seq": seq, "ts": ts, "frame": "frame"}
            | {"sound_db": 60.0, "head_pitch": 0.0}
        )
    )


def send_frames(visit, count: int, first_seq: int = 1, start: float = 1.8e9):
    """Store ``count`` frames of the visit's robot, a fifth of a second apart, none yet read."""
    session = RobotSession.objects.filter(robot=visit.robot).first() or session_of(visit.robot)
    return [
        intake.store_observation(
            visit.robot, session, visit, frame_message(seq, start + seq / 5), jpeg_of_a_face()
        )
        for seq in range(first_seq, first_seq + count)
    ]


def statuses(observations) -> list[str]:
    return [Observation.objects.get(pk=o.pk).status for o in observations]


def another_visit(ward, number: int) -> Visit:
    robot = Robot.objects.create(name=f"R{number}", serial=f"D2-{number:04d}", ward=ward)
    patient = Patient.objects.create(
        hospital_id=f"MRN-{2000 + number}",
        full_name=f"Patient {number}",
        date_of_birth="1944-01-01",
        ward=ward,
    )
    return Visit.objects.create(robot=robot, patient=patient)


def test_when_frames_pile_up_each_robots_oldest_are_shed_and_its_newest_wait(visit, ward):
    other_visit = another_visit(ward, 2)
    burst = send_frames(visit, 40)
    other = send_frames(other_visit, KEPT)

    pipeline.serve_round(batch_size=8)

    # Each visit had its turn: the burst kept its newest few and read the oldest of them.
    assert statuses(burst).count("shed") == 40 - KEPT
    assert statuses(burst)[-KEPT:] == ["decided"] + ["pending"] * (KEPT - 1)
    assert statuses(other) == ["decided"] + ["pending"] * (KEPT - 1)
    shed = Observation.objects.get(pk=burst[0].pk)
    assert shed.refusal == f"shed under load: {KEPT} newer frames of the robot were waiting"
    # Shed, not lost: the readings stay on record.
    assert shed.sound_db == 60.0 and shed.seq == 1


def test_a_shed_frame_of_a_patient_who_did_not_consent_is_deleted(visit):
    first, *_ = send_frames(visit, KEPT + 1)
    pipeline.serve_round(batch_size=1)
    first.refresh_from_db()
    assert first.status == "shed"
    assert not first.frame
    # The newest still have theirs for perception to read.
    assert all(o.frame for o in Observation.objects.filter(status="pending"))


def test_a_shed_observation_gets_no_decision_even_when_its_task_runs_again(visit):
    first, *_, newest = send_frames(visit, KEPT + 1)
    for _ in range(2):
        assert process_observation.apply(args=[first.pk]).get() is None
    assert not Decision.objects.filter(observation=first).exists()
    assert pipeline.decide(first.pk) is None
    while process_observation.apply(args=[newest.pk]).get() is None:
        pass
    assert statuses([first, newest]) == ["shed", "decided"]


def test_decisions_and_the_nurse_call_they_raised_are_never_shed(visit):
    decisions = stream(visit, 0, 6, face="distressed")
    assert any(d.call_raised for d in decisions)
    send_frames(visit, 10, first_seq=10_000, start=1.9e9)
    pipeline.serve_round(batch_size=1)
    assert Observation.objects.filter(status="decided").count() == len(decisions) + 1
    assert Decision.objects.filter(call_raised=True).count() == 1
    assert Alert.objects.get().decision.call_raised


def test_a_robot_flooding_the_ward_gets_no_more_turns_than_the_others(visit, ward):
    flood = send_frames(visit, 40)
    quiet = [send_frames(another_visit(ward, n), 3, start=1.8e9 + n) for n in (2, 3)]
    served = []
    for _ in range(6):
        served += [d.visit_id for d in pipeline.serve_round(batch_size=1)]
    # One visit a round, the one served longest ago first: each had two turns, in turn.
    visits = {o.visit_id for o in flood + quiet[0] + quiet[1]}
    assert sorted(served.count(v) for v in visits) == [2, 2, 2]
    assert len(set(served[:3])) == 3


@pytest.mark.services
@pytest.mark.django_db(transaction=True)
def test_an_observation_being_decided_is_not_shed_by_newer_frames(visit):
    if connection.vendor != "postgresql":
        pytest.skip("row locks that others pass over (SKIP LOCKED) are PostgreSQL's")
    first = send_frames(visit, 1)[0]
    inside, release = threading.Event(), threading.Event()

    def hold_the_decision_open(sender, decision, **kwargs):
        inside.set()
        release.wait(timeout=30)

    def decide_in_a_worker():
        try:
            pipeline.run(first.pk)
        finally:
            close_old_connections()

    events.decision_made.connect(hold_the_decision_open)
    worker = threading.Thread(target=decide_in_a_worker)
    try:
        worker.start()
        assert inside.wait(timeout=30)
        newer = send_frames(visit, KEPT + 2, first_seq=2)
        # Another worker's round passes over the visit being decided.
        assert pipeline.serve_round(batch_size=8) == []
    finally:
        release.set()
        worker.join(timeout=30)
        events.decision_made.disconnect(hold_the_decision_open)
    assert statuses([first]) == ["decided"]
    assert statuses(newer) == ["pending"] * (KEPT + 2)
    pipeline.serve_round(batch_size=1)
    assert statuses(newer) == ["shed"] * 2 + ["decided"] + ["pending"] * (KEPT - 1)
