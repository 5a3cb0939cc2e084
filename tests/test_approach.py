"""Approach: the robot drives up to the patient and stops 50–70 cm in front of them."""

import pytest

from robot.behaviour.approach import distance_cm, steer
from robot.perception.faces import decode_jpeg, largest_face
from robot.tooling.simulator import FaceCamera


def test_the_distance_follows_the_faces_width_through_the_lens():
    # 640 pixels across 60°: a focal length of 554 px; a 14 cm face 129 px wide is 60 cm away.
    assert distance_cm(129.3, 640, 60) == pytest.approx(60.0, abs=0.1)
    assert distance_cm(64.65, 640, 60) == pytest.approx(120.0, abs=0.2)
    assert distance_cm(129.3, 640, 90) < distance_cm(129.3, 640, 60)


@pytest.mark.parametrize("distance", [150, 100, 60, 50])
def test_the_face_in_a_real_photograph_gives_back_its_distance(distance):
    face = largest_face(decode_jpeg(FaceCamera().jpeg(distance)))
    assert distance_cm(face[2], 640, 60) == pytest.approx(distance, rel=0.1)


def test_far_away_it_drives_forward_turning_toward_the_face():
    far_right = (500, 200, 50, 50)
    step = steer(far_right, 640, 60, target_cm=60)
    assert step.action == "drive"
    assert step.distance_cm > 100
    assert 0 < step.throttle <= 0.6
    assert step.turn > 0


def test_near_its_target_it_arrives():
    centred_at_60cm = (255, 180, 129, 129)
    assert steer(centred_at_60cm, 640, 60, target_cm=60).action == "arrived"


def test_it_keeps_inside_the_band_with_a_margin_for_the_estimates_error():
    at_69cm = (262, 180, 112, 112)
    at_66cm = (261, 180, 117.6, 117.6)
    assert steer(at_69cm, 640, 60, target_cm=70).action == "drive"
    assert steer(at_66cm, 640, 60, target_cm=70).action == "arrived"


def test_too_close_it_backs_away():
    step = steer((200, 100, 240, 240), 640, 60, target_cm=60)
    assert step.action == "drive" and step.throttle < 0


def test_with_no_face_in_view_it_does_not_drive_blind():
    step = steer(None, 640, 60, target_cm=60)
    assert step.action == "no_face" and step.throttle == 0
