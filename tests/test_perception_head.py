"""Head pitch from the face's landmarks: bowing reads larger, and mirroring or tilting doesn't."""

import cv2
import numpy as np
import pytest
from skimage import data as sample_images

from robot.perception.faces import largest_face
from robot.perception.head import head_pitch

SIZE = 512


def astronaut():
    return cv2.cvtColor(sample_images.astronaut(), cv2.COLOR_RGB2BGR)


def pitch(image):
    return head_pitch(image, largest_face(image), fov_deg=60.0)


def tilted_away(image, edge: str, share: float = 0.4):
    """The photo turned about its horizontal axis: ``edge`` ("top" or "bottom") recedes."""
    inset = share * SIZE / 2
    corners = np.float32([[0, 0], [SIZE, 0], [SIZE, SIZE], [0, SIZE]])
    moved = corners.copy()
    rows = (0, 1) if edge == "top" else (2, 3)
    moved[rows[0], 0] += inset if edge == "top" else -inset
    moved[rows[1], 0] += -inset if edge == "top" else inset
    return cv2.warpPerspective(image, cv2.getPerspectiveTransform(corners, moved), (SIZE, SIZE))


def test_a_face_seen_from_above_reads_as_bowed_and_from_below_as_raised():
    straight = pitch(astronaut())
    # The chin receding (the bottom edge away) is a face bowing towards the chest.
    bowed, raised = (
        pitch(tilted_away(astronaut(), "bottom")),
        pitch(tilted_away(astronaut(), "top")),
    )
    assert bowed > straight + 5
    assert raised < straight - 3


def test_mirroring_and_tilting_the_head_sideways_leave_the_pitch():
    straight = pitch(astronaut())
    assert pitch(cv2.flip(astronaut(), 1)) == pytest.approx(straight, abs=2)
    turn = cv2.getRotationMatrix2D((SIZE / 2, SIZE / 2), 20, 1.0)
    assert pitch(cv2.warpAffine(astronaut(), turn, (SIZE, SIZE))) == pytest.approx(straight, abs=4)
