"""What one frame shows: the patient's face, its expression and pose, and the room's light."""

import time
from dataclasses import dataclass, field

import numpy as np

from robot.perception.expression import ExpressionModel
from robot.perception.faces import crop, faces_in, gray, read_jpeg
from robot.perception.head import head_pose

# The expression network reads 64-pixel crops; a smaller face is upscaled and read less surely.
SURE_FACE_PX = 64


@dataclass(frozen=True)
class FaceReading:
    """The frame's largest face and its expression; ``status`` is "face" or "no_face"."""

    status: str
    box: tuple[int, int, int, int] | None = None
    probabilities: dict[str, float] = field(default_factory=dict)
    confidence: float = 0.0
    faces: int = 0
    head_pitch: float | None = None
    head_yaw: float | None = None
    light: float | None = None
    timings_ms: dict[str, float] = field(default_factory=dict)

    @property
    def found(self) -> bool:
        return self.status == "face"

    def estimate(self, model_version: str) -> dict | None:
        """The face modality's estimate as the fusion reads it, or None without a face."""
        if not self.found:
            return None
        return {
            "probabilities": self.probabilities,
            "confidence": self.confidence,
            "source": "server",
            "model": model_version,
        }


class Stopwatch:
    def __init__(self):
        self.timings_ms: dict[str, float] = {}
        self._clock = time.perf_counter()

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.timings_ms[stage] = round((now - self._clock) * 1000, 3)
        self._clock = now


def light_level(image: np.ndarray) -> float:
    """Mean brightness of the frame in [0, 1] (a fact of the environment)."""
    return round(float(gray(image).mean()) / 255.0, 4)


def read_face(
    image: np.ndarray,
    model: ExpressionModel,
    watch: Stopwatch | None = None,
    face_crop: bool = False,
    fov_deg: float = 60.0,
) -> FaceReading:
    """The expression of the largest face in a decoded frame.

    A robot that sends a face crop has found the face itself: when the detector, which needs
    some background around a face, finds none in it, the whole crop is read as the face.
    """
    watch = watch or Stopwatch()
    light = light_level(image)
    faces = faces_in(image)
    if not faces and face_crop:
        faces = [(0, 0, image.shape[1], image.shape[0])]
    watch.lap("face_detection")
    if not faces:
        return FaceReading("no_face", light=light, timings_ms=watch.timings_ms)
    box = faces[0]
    probabilities = model.probabilities([crop(image, box)])[0]
    watch.lap("expression")
    # A crop's own geometry is not the camera's: the pose is read from whole frames only.
    pose = None if face_crop else head_pose(image, box, fov_deg)
    watch.lap("head_pitch")
    return FaceReading(
        "face",
        box=box,
        probabilities=probabilities,
        confidence=round(min(1.0, box[2] / SURE_FACE_PX), 3),
        faces=len(faces),
        head_pitch=pose[0] if pose else None,
        head_yaw=pose[1] if pose else None,
        light=light,
        timings_ms=watch.timings_ms,
    )


def decode(jpeg: bytes, watch: Stopwatch) -> np.ndarray:
    image = read_jpeg(jpeg)
    watch.lap("decode")
    return image


def read_frame(jpeg: bytes, model: ExpressionModel, fov_deg: float = 60.0) -> FaceReading:
    """Decode a JPEG frame and read its largest face; ``FrameError`` for a corrupt frame."""
    watch = Stopwatch()
    return read_face(decode(jpeg, watch), model, watch, fov_deg=fov_deg)
