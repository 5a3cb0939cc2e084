"""The perception stage of the pipeline: read an observation's frame before cognition decides.

It runs outside the decision's transaction (reading a frame takes tens of milliseconds) and
changes nothing itself: cognition applies what it perceived to the observation when it
decides, so running the task again gives the same single decision. A frame without a face,
or one that cannot be read, costs only the server's face readings: the observation's other
readings (sound, head, a robot's own estimate) still decide, and the decision says so.

Who the face is costs more than the rest of a frame together, so it is asked only when a new
face appears: when the visit's previous frame showed none, or a face elsewhere.
"""

import logging
from dataclasses import dataclass, field

from robot.models import Decision, FaceEnrolment, Observation
from robot.perception.faces import FrameError
from robot.perception.identity import embedding, recognise
from robot.perception.registry import active_expression_model
from robot.perception.vision import Stopwatch, decode, read_face

logger = logging.getLogger(__name__)

OTHER_READINGS_USED = "the observation's other readings were used"
# Boxes of one face in consecutive frames overlap at least this much (intersection over union).
SAME_FACE_IOU = 0.3


@dataclass(frozen=True)
class Perceived:
    """What the server perceived in one observation, ready to be applied to it."""

    frame: dict
    face: dict | None = None
    head_pitch: float | None = None
    environment: dict = field(default_factory=dict)
    timings_ms: dict = field(default_factory=dict)

    def apply(self, observation: Observation) -> None:
        """Put the server's readings into the observation beside the robot's own."""
        if self.face is not None:
            emotions = dict(observation.emotions)
            theirs = emotions.get("face")
            theirs = theirs if isinstance(theirs, list) else [theirs] if theirs else []
            theirs = [
                e for e in theirs if not (isinstance(e, dict) and e.get("source") == "server")
            ]
            emotions["face"] = [self.face, *theirs]
            observation.emotions = emotions
        # What the robot measured itself wins over what the server estimates from pixels.
        if observation.head_pitch is None:
            observation.head_pitch = self.head_pitch
        observation.environment = {**self.environment, **observation.environment}


def perceive(observation_id: int) -> Perceived | None:
    """Read the frame of a pending observation; None when it has none (or is not pending)."""
    observation = (
        Observation.objects.select_related("session", "visit__patient")
        .filter(pk=observation_id, status=Observation.Status.PENDING)
        .first()
    )
    if observation is None or not observation.frame:
        return None
    try:
        with observation.frame.open("rb") as stored:
            jpeg = stored.read()
    except OSError as error:
        logger.warning("observation %s: frame unreadable: %s", observation_id, error)
        message = f"the stored frame cannot be read ({error}); {OTHER_READINGS_USED}"
        return Perceived({"status": "unreadable", "message": message})
    capabilities = observation.session.capabilities if observation.session else {}
    return perceive_frame(
        jpeg,
        face_crop=observation.frame_kind == "face",
        fov_deg=capabilities.get("camera_fov_deg", 60.0),
        previous=_previous_frame(observation),
        ward_id=observation.visit.patient.ward_id,
    )


def perceive_frame(
    jpeg: bytes,
    face_crop: bool = False,
    fov_deg: float = 60.0,
    previous: dict | None = None,
    ward_id: int | None = None,
) -> Perceived:
    """What one JPEG shows; ``previous`` is what the visit's last frame showed, if anything."""
    model = active_expression_model()
    watch = Stopwatch()
    try:
        image = decode(jpeg, watch)
    except FrameError as error:
        return Perceived({"status": "bad_jpeg", "message": f"{error}; {OTHER_READINGS_USED}"})
    reading = read_face(image, model, watch, face_crop, fov_deg)
    frame = {"status": reading.status, "faces": reading.faces, "model": model.version}
    if not reading.found:
        frame["message"] = f"no face in the frame, so no expression was read; {OTHER_READINGS_USED}"
    else:
        frame["box"] = list(reading.box)
        if reading.head_pitch is not None:
            frame["head_pitch"] = reading.head_pitch
        if _same_face(previous, reading.box) and "identity" in previous:
            frame["identity"] = previous["identity"]
        elif FaceEnrolment.objects.exists():
            frame["identity"] = recognise(embedding(image, reading.box), ward_id).as_dict()
            watch.lap("identity")
    return Perceived(
        frame=frame,
        face=reading.estimate(model.version),
        head_pitch=reading.head_pitch,
        environment={"light": reading.light},
        timings_ms=watch.timings_ms,
    )


def _previous_frame(observation: Observation) -> dict | None:
    perception = (
        Decision.objects.filter(visit_id=observation.visit_id, ts__lt=observation.ts)
        .order_by("-ts")
        .values_list("perception", flat=True)
        .first()
    )
    return (perception or {}).get("frame")


def _same_face(previous: dict | None, box) -> bool:
    if not previous or previous.get("status") != "face" or "box" not in previous:
        return False
    (ax, ay, aw, ah), (bx, by, bw, bh) = previous["box"], box
    overlap_w = max(0, min(ax + aw, bx + bw) - max(ax, bx))
    overlap_h = max(0, min(ay + ah, by + bh) - max(ay, by))
    overlap = overlap_w * overlap_h
    union = aw * ah + bw * bh - overlap
    return union > 0 and overlap / union >= SAME_FACE_IOU
