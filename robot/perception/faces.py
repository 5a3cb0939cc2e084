"""Finding faces in a frame with the Haar cascade that OpenCV ships (no download)."""

import cv2
import numpy as np

_cascade = None


def _detector() -> cv2.CascadeClassifier:
    global _cascade
    if _cascade is None:
        _cascade = cv2.CascadeClassifier(
            cv2.data.haarcascades + "haarcascade_frontalface_default.xml"
        )
    return _cascade


def largest_face(image: np.ndarray) -> tuple[int, int, int, int] | None:
    """The biggest face as (x, y, width, height) in pixels, or None."""
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
    # Small enough to see a face two metres away on a 640-pixel frame.
    smallest = max(24, gray.shape[1] // 16)
    faces = _detector().detectMultiScale(
        gray, scaleFactor=1.2, minNeighbors=5, minSize=(smallest, smallest)
    )
    if len(faces) == 0:
        return None
    x, y, w, h = max(faces, key=lambda face: face[2] * face[3])
    return int(x), int(y), int(w), int(h)


def decode_jpeg(data: bytes) -> np.ndarray | None:
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
