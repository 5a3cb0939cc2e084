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
        """Time ``stage`` as what happened since the last lap."""
        now = time.perf_counter()
        self.timings_ms[stage] = round((now - self._clock) * 1000, 3)
        self._clock = now

    def took(self, stage: str, ms: float) -> None:
        """Time ``stage`` as ``ms`` measured elsewhere (a batch's, for work done for several
        frames at once); the next lap starts now."""
        self.timings_ms[stage] = round(ms, 3)
        self._clock = time.perf_counter()


def light_level(image: np.ndarray) -> float:
    """Mean brightness of the frame in [0, 1] (a fact of the environment)."""
    return round(float(gray(image).mean()) / 255.0, 4)


@dataclass(frozen=True)
class FaceSearch:
    """The faces found in one decoded frame, before the expression network reads them."""

    image: np.ndarray
    faces: list[tuple[int, int, int, int]]
    light: float
    face_crop: bool = False

    @property
    def found(self) -> bool:
        return bool(self.faces)

    @property
    def box(self) -> tuple[int, int, int, int] | None:
        return self.faces[0] if self.faces else None


def find_faces(image: np.ndarray, watch: Stopwatch, face_crop: bool = False) -> FaceSearch:
    """The faces in a decoded frame, the largest first.

    A robot that sends a face crop has found the face itself: when the detector, which needs
    some background around a face, finds none in it, the whole crop is read as the face.
    """
    light = light_level(image)
    faces = faces_in(image)
    if not faces and face_crop:
        faces = [(0, 0, image.shape[1], image.shape[0])]
    watch.lap("face_detection")
    return FaceSearch(image, faces, light, face_crop)


def read_expressions(
    searches: list[FaceSearch], model: ExpressionModel
) -> list[dict[str, float] | None]:
    """The expression of each frame's largest face (None where none was found), read in one
    pass of the network over all of them: a batch costs less per face than one at a time."""
    found = [search for search in searches if search.found]
    readings = iter(model.probabilities([crop(s.image, s.box) for s in found]))
    return [next(readings) if search.found else None for search in searches]


def describe(
    search: FaceSearch,
    probabilities: dict[str, float] | None,
    watch: Stopwatch,
    fov_deg: float = 60.0,
) -> FaceReading:
    """The reading of a searched frame, once the network has read its face."""
    if not search.found:
        return FaceReading("no_face", light=search.light, timings_ms=watch.timings_ms)
    box = search.box
    # A crop's own geometry is not the camera's: the pose is read from whole frames only.
    pose = None if search.face_crop else head_pose(search.image, box, fov_deg)
    watch.lap("head_pitch")
    return FaceReading(
        "face",
        box=box,
        probabilities=probabilities,
        confidence=round(min(1.0, box[2] / SURE_FACE_PX), 3),
        faces=len(search.faces),
        head_pitch=pose[0] if pose else None,
        head_yaw=pose[1] if pose else None,
        light=search.light,
        timings_ms=watch.timings_ms,
    )


def read_face(
    image: np.ndarray,
    model: ExpressionModel,
    watch: Stopwatch | None = None,
    face_crop: bool = False,
    fov_deg: float = 60.0,
) -> FaceReading:
    """The expression and pose of the largest face in one decoded frame."""
    watch = watch or Stopwatch()
    search = find_faces(image, watch, face_crop)
    [probabilities] = read_expressions([search], model)
    if search.found:
        watch.lap("expression")
    return describe(search, probabilities, watch, fov_deg)


def decode(jpeg: bytes, watch: Stopwatch) -> np.ndarray:
    image = read_jpeg(jpeg)
    watch.lap("decode")
    return image


def read_frame(jpeg: bytes, model: ExpressionModel, fov_deg: float = 60.0) -> FaceReading:
    """Decode a JPEG frame and read its largest face; ``FrameError`` for a corrupt frame."""
    watch = Stopwatch()
    return read_face(decode(jpeg, watch), model, watch, fov_deg=fov_deg)
