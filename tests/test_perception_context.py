"""What the patient does and what the room is like reach the rules beside the face and voice."""

import datetime

import pytest
from django.core.files.base import ContentFile

from robot.knowledge.rule_bases import BASELINE_FILE, save_version
from robot.perception import activity, environment
from robot.tasks import process_observation
from robot.tooling.simulator import FaceCamera
from tests.cognition import observe

CAMERA = FaceCamera()


def decided(observation):
    process_observation.apply(args=[observation.pk]).get()
    observation.refresh_from_db()
    return observation, observation.decision


def with_frame(visit, seconds, jpeg: bytes, **reading):
    observation = observe(visit, seconds, **reading)
    observation.frame.save(f"frame-{observation.pk}.jpg", ContentFile(jpeg), save=False)
    observation.frame_kind = "frame"
    observation.save(update_fields=["frame", "frame_kind"])
    return observation


def extended_rule_base(author, *inputs: tuple[str, str, str]):
    """The baseline with extra inputs, each (name, range, "TERM …;"), and a rule reading them."""
    declared = "".join(f"\n    {name} : REAL;" for name, _, _ in inputs)
    blocks = "".join(
        f"FUZZIFY {name}\n    RANGE := ({span});\n    {term}\nEND_FUZZIFY\n\n"
        for name, span, term in inputs
    )
    condition = " AND ".join(f"{name} IS yes" for name, _, _ in inputs)
    text = (
        BASELINE_FILE.read_text()
        .replace("    head : REAL;", "    head : REAL;" + declared)
        .replace("DEFUZZIFY nurse_call", blocks + "DEFUZZIFY nurse_call")
        .replace(
            "END_RULEBLOCK", f"    RULE 10 : IF {condition} THEN record IS yes;\nEND_RULEBLOCK"
        )
    )
    save_version(text, author=author, note="context", activate=True)


# ------------------------------------------------------------------ plain functions


def test_the_rooms_noise_is_the_level_between_words_not_the_words():
    quiet_room_with_speech = [36, 35, 62, 64, 37, 61, 36, 35, 63, 34]
    assert environment.room_noise(quiet_room_with_speech) == pytest.approx(34.9, abs=0.5)
    assert environment.room_noise([36, 62, None, 35]) is None


def test_speech_is_a_level_clearly_above_the_rooms_noise():
    assert activity.speaking(62.0, 35.0)
    assert not activity.speaking(40.0, 35.0)
    assert not activity.speaking(72.0, 70.0)
    # Digital silence is no floor: a faint hiss over it is not speech.
    assert not activity.speaking(15.0, 0.0)
    assert activity.speaking(62.0, None) is None


def test_the_hour_is_the_hospitals_and_names_its_part_of_the_day():
    ts = datetime.datetime(2026, 12, 1, 21, 30, tzinfo=datetime.UTC)
    assert environment.time_of_day(ts, "UTC") == (21.5, "evening")
    assert environment.time_of_day(ts, "Asia/Tokyo") == (6.5, "night")
    assert environment.time_of_day(ts, "America/New_York") == (16.5, "day")


def test_a_face_crossing_the_frame_walks_and_a_jittering_one_rests():
    crossing = [(t / 5, (100 + 60 * t, 200, 60, 60)) for t in range(6)]
    assert activity.face_motion(crossing).walking
    jitter = [(t / 5, (300 + (-3) ** (t % 2), 200 + t % 3, 60 + t % 2, 60)) for t in range(6)]
    assert not activity.face_motion(jitter).walking
    assert activity.face_motion(crossing[:2]) is None


def test_the_robots_own_action_wins_over_what_the_server_reads():
    walking = activity.FaceMotion(speed=3.0, scaling=0.0)
    assert activity.user_action("lying", True, walking) == ("lying", "robot")
    assert activity.user_action("", True, walking) == ("walking", "face movement")
    still = activity.FaceMotion(speed=0.1, scaling=0.0)
    assert activity.user_action("", True, still) == ("speaking", "voice activity")
    assert activity.user_action("", False, still) == ("resting", "face movement")
    assert activity.user_action("", None, None) == ("", "")


# ------------------------------------------------------------------ through the pipeline


@pytest.mark.django_db
def test_a_patient_who_speaks_up_in_a_quiet_room_is_heard_speaking(visit, expert):
    extended_rule_base(
        expert,
        ("action_speaking", "0 .. 1", "TERM yes := trian 0 1 1;"),
        ("room_noise", "0 .. 100", "TERM yes := trape 0 0 40 50;"),
    )
    quiet = [decided(observe(visit, i / 5, sound=35.0 + i % 2)) for i in range(10)]
    speech, decision = decided(observe(visit, 2.0, sound=62.0))
    after, later = decided(observe(visit, 2.2, sound=36.0))

    assert [o.user_action for o, _ in quiet[:4]] == [""] * 4
    assert speech.user_action == "speaking"
    assert speech.environment["room_noise"] == pytest.approx(35.0, abs=0.5)
    assert decision.perception["activity"] == {
        "action": "speaking",
        "from": "voice activity",
        "speaking": True,
    }
    assert decision.inputs["values"]["action_speaking"] == 1.0
    assert decision.inputs["values"]["room_noise"] == pytest.approx(35.0, abs=0.5)
    assert decision.rule_strengths[9]["strength"] == 1.0
    # Quiet again: not speaking, and with no face to tell walking from resting, no action.
    assert after.user_action == ""
    assert later.perception["activity"] == {"speaking": False}
    assert "action_speaking" in later.inputs["missing"]


@pytest.mark.django_db
def test_in_a_noisy_room_the_noise_is_measured_and_nobody_is_taken_to_speak(visit):
    readings = [decided(observe(visit, i / 5, sound=70.0 + (i % 3))) for i in range(12)]
    last, _ = readings[-1]
    assert last.environment["room_noise"] == pytest.approx(70.0, abs=0.5)
    assert all(o.user_action != "speaking" for o, _ in readings)


@pytest.mark.django_db
def test_a_patient_walking_up_to_the_robot_walks_and_one_sitting_still_rests(visit):
    # One metre a second towards the robot, then seated 80 cm from it.
    walking = [
        decided(with_frame(visit, t / 5, CAMERA.jpeg(180 - 20 * t), head=None)) for t in range(6)
    ]
    seated = [decided(with_frame(visit, 5 + t / 5, CAMERA.jpeg(80), head=None)) for t in range(8)]
    observation, decision = walking[-1]
    assert observation.user_action == "walking"
    assert decision.perception["activity"]["from"] == "face movement"
    assert decision.perception["activity"]["face_scaling"] > activity.WALKING_SCALING
    # The first frames are too few to tell.
    assert walking[0][0].user_action == ""
    observation, decision = seated[-1]
    assert observation.user_action == "resting"
    assert decision.perception["activity"]["face_speed"] < activity.WALKING_SPEED
    assert observation.environment["light"] > 0


@pytest.mark.django_db
def test_the_robots_own_action_and_environment_win_in_the_observation(visit):
    frames = [
        decided(
            with_frame(
                visit,
                t / 5,
                CAMERA.jpeg(180 - 20 * t),
                head=None,
                user_action="resting",
                environment={"room_noise": 41.0},
            )
        )
        for t in range(6)
    ]
    observation, decision = frames[-1]
    assert observation.user_action == "resting"
    assert decision.perception["activity"]["from"] == "robot"
    assert observation.environment["room_noise"] == 41.0


@pytest.mark.django_db
def test_rules_read_the_hour_at_the_hospital(visit, expert, settings):
    settings.TIME_ZONE = "America/New_York"
    extended_rule_base(expert, ("hour", "0 .. 24", "TERM yes := trape 0 0 6 7;"))
    # The visit's clock says 09:00 UTC: four in the morning in New York.
    observation, decision = decided(observe(visit, 0))
    assert observation.environment["hour"] == 4.0
    assert observation.environment["time_of_day"] == "night"
    assert decision.inputs["values"]["hour"] == 4.0
    assert decision.rule_strengths[9]["strength"] == 1.0
