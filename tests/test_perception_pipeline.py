"""A frame from the robot is read by the server's model before cognition decides."""

import cv2
import pytest
from django.core.files.base import ContentFile
from skimage import data as sample_images

from robot.models import Observation
from robot.perception.identity import enrol
from robot.tasks import process_observation
from robot.tooling.simulator import FaceCamera
from tests.cognition import FACES, observe

pytestmark = pytest.mark.django_db

DISTRESSED_BY_THE_ROBOT = {
    "face": {"probabilities": FACES["distressed"], "confidence": 0.9, "source": "client"}
}


def with_frame(visit, seconds, jpeg: bytes, kind="frame", **reading):
    observation = observe(visit, seconds, **reading)
    observation.frame.save(f"frame-{observation.pk}.jpg", ContentFile(jpeg), save=False)
    observation.frame_kind = kind
    observation.save(update_fields=["frame", "frame_kind"])
    return observation


def decided(observation):
    process_observation.apply(args=[observation.pk]).get()
    observation.refresh_from_db()
    return observation, observation.decision


def test_the_astronauts_smile_reaches_the_decision_from_the_server(visit):
    # The robot's own estimate says distressed; the server's model, which wins, sees a smile.
    jpeg = FaceCamera().jpeg(60)
    observation, decision = decided(with_frame(visit, 0, jpeg, emotions=DISTRESSED_BY_THE_ROBOT))
    assert decision.perception["frame"]["status"] == "face"
    assert decision.perception["distribution"]["happiness"] > 0.95
    assert decision.perception["valence"] > 0.9
    server, client = observation.emotions["face"]
    assert server["source"] == "server" and server["model"] == "fer-mini-xception"
    assert client["source"] == "client"
    assert decision.proposals["fkbs"]["call"] < 0.3
    assert {"decode", "face_detection", "expression", "decision"} <= set(decision.timings_ms)
    assert 0 < observation.environment["light"] < 1


def test_a_face_crop_from_the_robot_is_read_even_when_tight(visit):
    photo = cv2.cvtColor(sample_images.astronaut(), cv2.COLOR_RGB2BGR)
    tight = cv2.imencode(".jpg", photo[70:160, 180:270])[1].tobytes()
    _, decision = decided(with_frame(visit, 0, tight, kind="face", face=None))
    assert decision.perception["frame"]["status"] == "face"
    assert decision.perception["distribution"]["happiness"] > 0.9


def test_a_frame_without_a_face_keeps_the_other_readings_and_says_so(visit):
    coffee = cv2.cvtColor(sample_images.coffee(), cv2.COLOR_RGB2BGR)
    jpeg = cv2.imencode(".jpg", coffee)[1].tobytes()
    observation, decision = decided(
        with_frame(visit, 0, jpeg, emotions=DISTRESSED_BY_THE_ROBOT, sound=40.0)
    )
    frame = decision.perception["frame"]
    assert frame["status"] == "no_face"
    assert "other readings were used" in frame["message"]
    # The robot's own estimate and the sound level still decide.
    assert decision.perception["valence"] == pytest.approx(-0.9)
    assert observation.emotions == DISTRESSED_BY_THE_ROBOT
    assert decision.inputs["values"]["sound"] == 40.0
    assert observation.status == Observation.Status.DECIDED


def test_a_corrupt_stored_frame_keeps_the_other_readings_and_says_so(visit):
    truncated = FaceCamera().jpeg(60)[:3000]
    _, decision = decided(with_frame(visit, 0, truncated, face=None, head=25.0))
    frame = decision.perception["frame"]
    assert frame["status"] == "bad_jpeg"
    assert "not a decodable JPEG" in frame["message"]
    assert decision.inputs["values"]["head"] == 25.0
    assert "emotion" in decision.inputs["missing"]


def test_an_observation_without_a_frame_is_decided_from_its_readings_alone(visit):
    observation, decision = decided(observe(visit, 0, emotions=DISTRESSED_BY_THE_ROBOT))
    assert "frame" not in decision.perception
    assert observation.emotions == DISTRESSED_BY_THE_ROBOT
    assert decision.perception["valence"] == pytest.approx(-0.9)


def test_without_the_robots_own_head_pitch_the_servers_reaches_the_rules(visit):
    observation, decision = decided(with_frame(visit, 0, FaceCamera().jpeg(60), head=None))
    pitch = decision.perception["frame"]["head_pitch"]
    assert observation.head_pitch == pitch
    assert decision.inputs["values"]["head"] == pitch
    assert "head" not in decision.inputs["missing"]


def test_the_robots_own_head_pitch_wins(visit):
    observation, decision = decided(with_frame(visit, 0, FaceCamera().jpeg(60), head=12.0))
    assert observation.head_pitch == 12.0
    assert decision.inputs["values"]["head"] == 12.0


def test_the_patient_is_recognised_when_the_face_appears_and_not_asked_again(visit):
    enrol(FaceCamera().jpeg(60), patient=visit.patient)
    jpeg = FaceCamera().jpeg(60)
    _, first = decided(with_frame(visit, 0, jpeg))
    _, second = decided(with_frame(visit, 0.2, jpeg))
    for decision in (first, second):
        identity = decision.perception["frame"]["identity"]
        assert (identity["kind"], identity["id"]) == ("patient", visit.patient_id)
    assert "identity" in first.timings_ms
    assert "identity" not in second.timings_ms
