"""The face model reads real photographs: who is smiling, and when there is no face at all."""

import cv2
import numpy as np
import pytest
from skimage import data as sample_images

from robot.perception.expression import FER_CLASSES, default_model
from robot.perception.faces import FrameError, read_jpeg
from robot.perception.vision import read_frame


@pytest.fixture(scope="module")
def model():
    return default_model()


def jpeg(image_bgr) -> bytes:
    return cv2.imencode(".jpg", image_bgr, [cv2.IMWRITE_JPEG_QUALITY, 85])[1].tobytes()


def astronaut():
    return cv2.cvtColor(sample_images.astronaut(), cv2.COLOR_RGB2BGR)


def test_the_ported_model_has_the_shipped_networks_size_and_classes(model):
    assert sum(p.numel() for p in model.network.parameters()) == 56_951
    assert model.classes == FER_CLASSES


def test_the_smiling_astronaut_is_found_and_read_as_happy(model):
    reading = read_frame(jpeg(astronaut()), model)
    assert reading.status == "face"
    x, y, w, h = reading.box
    # Her face, not the flag or the helmet: the upper middle of the photograph.
    assert 150 < x + w / 2 < 300 and 60 < y + h / 2 < 180
    assert reading.probabilities["happiness"] > 0.99
    assert sum(reading.probabilities.values()) == pytest.approx(1.0, abs=1e-5)
    assert reading.estimate("fer")["source"] == "server"


def test_a_flipped_and_darkened_astronaut_is_still_happy(model):
    darker = (cv2.flip(astronaut(), 1).astype(np.float32) * 0.4).astype(np.uint8)
    reading = read_frame(jpeg(darker), model)
    assert reading.status == "face"
    assert reading.probabilities["happiness"] > 0.99
    assert reading.light < read_frame(jpeg(astronaut()), model).light * 0.5


def test_a_frame_without_a_face_says_no_face(model):
    coffee = cv2.cvtColor(sample_images.coffee(), cv2.COLOR_RGB2BGR)
    reading = read_frame(jpeg(coffee), model)
    assert reading.status == "no_face"
    assert reading.estimate("fer") is None
    assert reading.light > 0


def test_a_corrupt_jpeg_is_a_clear_error(model):
    whole = jpeg(astronaut())
    # Cut off in transit: the header is right, the picture is not all there.
    with pytest.raises(FrameError, match="not a decodable JPEG"):
        read_frame(whole[: len(whole) // 2], model)
    with pytest.raises(FrameError, match="not a decodable JPEG"):
        read_jpeg(b"GIF89a" + whole[6:])
    with pytest.raises(FrameError, match="empty"):
        read_jpeg(b"")
