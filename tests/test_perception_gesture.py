"""Head gestures: nods, shakes and stillness over the last seconds, and the emotion in them."""

import csv
import io
import math

import cv2
import numpy as np
import pytest
from django.core.files.base import ContentFile
from django.core.management import CommandError, call_command
from skimage import data as sample_images

from robot.models import PerceptionModel
from robot.perception import gesture, head
from robot.perception.faces import largest_face
from robot.perception.fusion import ModalityEstimate, fuse
from robot.perception.registry import active_gesture_model
from robot.tasks import process_observation
from robot.tooling.simulator import FaceCamera
from tests.cognition import observe

FPS = 10


def track(mood: str, rng: np.random.Generator, seconds: float = 4.0):
    """A recorded head track: glad patients nod, angry ones shake, sad ones hang their head."""
    t = np.arange(0, seconds, 1 / FPS)
    phase, jitter = rng.uniform(0, 2 * math.pi), rng.normal(0, 0.6, (2, t.size))
    pitch, yaw = np.full(t.size, 5.0), np.zeros(t.size)
    if mood == "happy":
        pitch = pitch + rng.uniform(8, 12) * np.sin(2 * math.pi * rng.uniform(1, 1.4) * t + phase)
    elif mood == "angry":
        yaw = yaw + rng.uniform(10, 15) * np.sin(2 * math.pi * rng.uniform(1.2, 1.6) * t + phase)
    else:
        pitch = pitch + rng.uniform(20, 30)
    return t, pitch + jitter[0], yaw + jitter[1]


def write_tracks(path, sequences_per_mood: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    with path.open("w", newline="") as out:
        writer = csv.writer(out)
        writer.writerow(["sequence", "t", "pitch", "yaw", "emotion"])
        for mood in ("happy", "angry", "sad"):
            for number in range(sequences_per_mood):
                for row in zip(*track(mood, rng), strict=True):
                    writer.writerow([f"{mood}-{number}", *(f"{v:.3f}" for v in row), mood])


def features(t, pitch, yaw) -> dict:
    return gesture.describe(gesture.movement(t, pitch, yaw))


# ------------------------------------------------------------------ pose and features


def projected_landmarks(pitch_down: float, yaw_right: float) -> np.ndarray:
    """The generic face's landmarks as a 640×480 camera sees a head bowed and turned so."""
    turn, _ = cv2.Rodrigues(np.array([0.0, math.radians(-yaw_right), 0.0]))
    bow, _ = cv2.Rodrigues(np.array([math.radians(-pitch_down), 0.0, 0.0]))
    rotation, _ = cv2.Rodrigues(turn @ bow)
    camera = head.camera(640, 480, 60.0)
    shown, _ = cv2.projectPoints(
        head.GENERIC_FACE, rotation, np.array([0, 0, 2000.0]), camera, None
    )
    points = np.zeros((68, 2))
    points[head.LANDMARKS] = shown.reshape(-1, 2)
    return points


def test_the_pose_reads_how_far_the_head_is_bowed_and_turned():
    for pitch, yaw in ((0, 0), (20, 0), (0, 25), (0, -25), (15, 20)):
        assert head.pose_from_points(projected_landmarks(pitch, yaw), 640, 480, 60.0) == (
            pytest.approx(pitch, abs=0.1),
            pytest.approx(yaw, abs=0.1),
        )


def test_a_mirrored_face_turns_the_other_way_at_the_same_pitch():
    photo = cv2.cvtColor(sample_images.astronaut(), cv2.COLOR_RGB2BGR)
    mirrored = cv2.flip(photo, 1)
    pitch, yaw = head.head_pose(photo, largest_face(photo))
    mirrored_pitch, mirrored_yaw = head.head_pose(mirrored, largest_face(mirrored))
    assert abs(yaw) > 3
    assert mirrored_yaw == pytest.approx(-yaw, abs=2)
    assert mirrored_pitch == pytest.approx(pitch, abs=2)


def test_nods_shakes_and_a_still_head_read_as_such():
    t = np.arange(0, 3, 1 / FPS)
    still = np.random.default_rng(0).normal(0, 0.6, t.size)
    nodding = features(t, 10 * np.sin(2 * math.pi * t), still)
    assert nodding["nods"] == 3 and nodding["shakes"] == 0
    assert nodding["pitch_speed"] > 5 * nodding["yaw_speed"]
    shaking = features(t, still, 12 * np.sin(2 * math.pi * t))
    assert shaking["shakes"] == 3 and shaking["nods"] == 0
    resting = features(t, 25 + still, still)
    assert resting["nods"] == resting["shakes"] == 0
    assert resting["stillness"] > 0.9 > nodding["stillness"]
    assert resting["pitch_mean"] == pytest.approx(25, abs=1)
    # A single nod: down and back up.
    assert gesture.swings(np.array([0, 5, 10, 5, 0.0])) == 2


def test_the_track_is_the_last_seconds_of_frames_with_a_pose():
    frames = [(t / FPS, {"status": "face", "head_pitch": 1.0, "head_yaw": 2.0}) for t in range(50)]
    frames.insert(45, (4.55, {"status": "no_face"}))
    times, pitch, yaw = gesture.track_of(frames)
    # Nothing older than the window, nothing within it left out but the frame without a face.
    assert 4.9 - times[0] <= gesture.WINDOW_S < 4.9 - times[0] + 1 / FPS + 1e-9
    assert len(times) == round((4.9 - times[0]) * FPS) + 1
    assert 4.55 not in times and (pitch == 1.0).all() and (yaw == 2.0).all()
    assert gesture.movement(*gesture.track_of(frames[:4])) is None


# ------------------------------------------------------------------ the classifier


@pytest.mark.django_db
def test_the_untrained_gesture_classifier_contributes_nothing():
    model = active_gesture_model()
    assert not model.trained
    estimate = model.estimate(*track("sad", np.random.default_rng(0)))
    assert estimate["confidence"] == 0.0
    face = ModalityEstimate.parse("face", {"probabilities": {"happiness": 0.8, "neutral": 0.2}})
    alone = fuse({"face": face})
    both = fuse({"face": face, "gesture": ModalityEstimate.parse("gesture", estimate)})
    assert both.distribution == alone.distribution and both.confidence == alone.confidence


@pytest.mark.django_db
def test_training_on_recorded_tracks_lowers_the_loss_and_stores_a_version(tmp_path):
    data = tmp_path / "tracks.csv"
    write_tracks(data, sequences_per_mood=10, seed=3)
    out = io.StringIO()
    call_command("train_gesture", data=data, epochs=150, activate=True, stdout=out)
    stored = PerceptionModel.objects.get(modality="gesture")
    assert stored.version == 1 and stored.is_active and stored.architecture == "movement_mlp"
    assert stored.classes == ["anger", "happiness", "sadness"]
    assert stored.metadata["training_data"]["examples"] == {
        "happiness": 10,
        "anger": 10,
        "sadness": 10,
    }
    losses = stored.metadata["losses"]
    assert len(losses) == 150 and losses[-1] < losses[0] / 4
    assert stored.metadata["metrics"]["accuracy"] > 80
    assert "Stored gesture model v1 (movement_mlp)" in out.getvalue()

    model = active_gesture_model()
    assert model.trained and model.version == "gesture-v1"
    rng = np.random.default_rng(99)
    for mood, emotion in (("happy", "happiness"), ("angry", "anger"), ("sad", "sadness")):
        estimate = model.estimate(*track(mood, rng))
        assert estimate["confidence"] > 0
        assert max(estimate["probabilities"], key=estimate["probabilities"].get) == emotion


@pytest.mark.django_db
def test_a_folder_of_tracks_per_emotion_is_scored_in_the_research_layout(tmp_path):
    write_tracks(tmp_path / "tracks.csv", sequences_per_mood=8, seed=5)
    call_command("train_gesture", data=tmp_path / "tracks.csv", activate=True, stdout=io.StringIO())
    rng = np.random.default_rng(11)
    for mood in ("happy", "angry", "sad"):
        (tmp_path / mood).mkdir()
        for number in range(4):
            with (tmp_path / mood / f"{number}.csv").open("w", newline="") as out:
                writer = csv.writer(out)
                writer.writerow(["t", "pitch", "yaw"])
                writer.writerows(zip(*track(mood, rng), strict=True))
    scored = io.StringIO()
    call_command(
        "evaluate_perception",
        modality="gesture",
        data=tmp_path,
        csv=tmp_path / "g.csv",
        stdout=scored,
    )
    rows = {
        line.split()[0]: line.split() for line in scored.getvalue().splitlines() if " acc " in line
    }
    assert set(rows) == {"Ang", "Hap", "Sad"}
    for row in rows.values():
        assert sum(float(cell) for cell in row[1:7]) == pytest.approx(100, abs=0.2)
    evaluation = PerceptionModel.objects.get(modality="gesture").metadata["evaluations"][0]
    assert evaluation["accuracy"] > 80


@pytest.mark.django_db
def test_gesture_data_that_cannot_train_is_refused_with_the_reason(tmp_path):
    data = tmp_path / "one.csv"
    data.write_text("sequence,t,pitch,yaw,emotion\na,0,1,2,happy\na,0.1,1,2,sad\n")
    with pytest.raises(CommandError, match="one emotion per sequence"):
        call_command("train_gesture", data=data, stdout=io.StringIO())
    with pytest.raises(CommandError, match="no gesture model is trained yet"):
        call_command("evaluate_perception", modality="gesture", data=data, stdout=io.StringIO())
    assert not PerceptionModel.objects.exists()


# ------------------------------------------------------------------ through the pipeline


def with_frame(visit, seconds, jpeg: bytes, **reading):
    observation = observe(visit, seconds, **reading)
    observation.frame.save(f"frame-{observation.pk}.jpg", ContentFile(jpeg), save=False)
    observation.frame_kind = "frame"
    observation.save(update_fields=["frame", "frame_kind"])
    process_observation.apply(args=[observation.pk]).get()
    observation.refresh_from_db()
    return observation, observation.decision


ROBOTS_GESTURE = {"probabilities": {"neutral": 1.0}, "confidence": 0.5, "source": "client"}


@pytest.mark.django_db
def test_untrained_the_robots_own_gesture_reading_stays_and_the_movement_is_recorded(visit):
    jpeg = FaceCamera().jpeg(70)
    frames = [
        with_frame(visit, t / 5, jpeg, head=None, emotions={"gesture": ROBOTS_GESTURE})
        for t in range(6)
    ]
    observation, decision = frames[-1]
    assert observation.emotions["gesture"] == ROBOTS_GESTURE
    assert decision.perception["gesture"]["stillness"] == 1.0
    assert decision.perception["gesture"]["nods"] == 0
    assert "gesture" not in frames[0][1].perception


@pytest.mark.django_db
def test_a_trained_gesture_model_reads_the_head_in_front_of_the_robot(visit, tmp_path):
    write_tracks(tmp_path / "tracks.csv", sequences_per_mood=6, seed=8)
    call_command("train_gesture", data=tmp_path / "tracks.csv", activate=True, stdout=io.StringIO())
    jpeg = FaceCamera().jpeg(70)
    frames = [
        with_frame(visit, t / 5, jpeg, head=None, emotions={"gesture": ROBOTS_GESTURE})
        for t in range(6)
    ]
    observation, decision = frames[-1]
    server, robots = observation.emotions["gesture"]
    assert server["source"] == "server" and server["model"] == "gesture-v1"
    assert server["confidence"] > 0
    assert robots == ROBOTS_GESTURE
    assert decision.perception["confidence"] > 0
