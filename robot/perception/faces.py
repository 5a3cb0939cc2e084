"""Finding faces in a frame with the Haar cascade that OpenCV ships (no download)."""

import cv2
import numpy as np

# Around the detected box, as a share of its width: the expression model was trained on
# crops that include the forehead and the chin, which the Haar box cuts off.
CROP_MARGIN = 0.2

_cascade = None


class FrameError(ValueError):
    """A frame that cannot be read as an image; the message says why."""


def _detector() -> cv2.CascadeClassifier:
    global _cascade
    if _cascade is None:
        _cascade = cv2.CascadeClassifier(
            cv2.data.haarcascades + "haarcascade_frontalface_default.xml"
        )
    return _cascade


def gray(image: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image


def faces_in(image: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Every face as (x, y, width, height) in pixels, the biggest first."""
    grayscale = gray(image)
    # Small enough to see a face two metres away on a 640-pixel frame.
    smallest = max(24, grayscale.shape[1] // 16)
    found = _detector().detectMultiScale(
        grayscale, scaleFactor=1.2, minNeighbors=5, minSize=(smallest, smallest)
    )
    boxes = [(int(x), int(y), int(w), int(h)) for x, y, w, h in found]
    return sorted(boxes, key=lambda box: -box[2] * box[3])


def largest_face(image: np.ndarray) -> tuple[int, int, int, int] | None:
    """The biggest face as (x, y, width, height) in pixels, or None."""
    faces = faces_in(image)
    return faces[0] if faces else None


def crop(image: np.ndarray, box: tuple[int, int, int, int], margin: float = CROP_MARGIN):
    """The face with a margin around it, clipped to the frame."""
    x, y, w, h = box
    pad = int(round(w * margin))
    return image[max(0, y - pad) : y + h + pad, max(0, x - pad) : x + w + pad]


def decode_jpeg(data: bytes) -> np.ndarray | None:
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)


def read_jpeg(data: bytes) -> np.ndarray:
    """The frame as a BGR image; ``FrameError`` when it is empty or not a decodable JPEG."""
    if not data:
        raise FrameError("the frame is empty")
    image = decode_jpeg(data) if data[:2] == b"\xff\xd8" else None
    if image is None:
        raise FrameError(f"the frame ({len(data)} bytes) is not a decodable JPEG image")
    return image
