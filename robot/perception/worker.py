"""The perception stage of the pipeline: read an observation's frame before cognition decides.

It runs outside the decision's transaction (reading a frame takes tens of milliseconds) and
changes nothing itself: cognition applies what it perceived to the observation when it
decides, so running the task again gives the same single decision. A frame without a face,
or one that cannot be read, costs only the server's face readings: the observation's other
readings (sound, head, a robot's own estimate) still decide, and the decision says so.

Who the face is costs more than the rest of a frame together, so it is asked only when a new
face appears: when the visit's previous frame showed none, or a face elsewhere.

Every observation, with a frame or without, also gets the environment model's facts (light,
the room's noise, the time of day at the hospital) and the patient's action, read over the
visit's recent observations; what the robot sent itself wins over both.
"""

import datetime
import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np
from django.conf import settings

from robot.models import Decision, FaceEnrolment, Observation
from robot.perception import activity, environment, gesture, voice
from robot.perception.faces import FrameError
from robot.perception.identity import embedding, recognise
from robot.perception.registry import (
    active_expression_model,
    active_gesture_model,
    active_speech_model,
)
from robot.perception.vision import (
    FaceReading,
    FaceSearch,
    Stopwatch,
    decode,
    describe,
    find_faces,
    read_expressions,
)

logger = logging.getLogger(__name__)

OTHER_READINGS_USED = "the observation's other readings were used"
# Boxes of one face in consecutive frames overlap at least this much (intersection over union).
SAME_FACE_IOU = 0.3
# Decisions of the visit read back for the face's and the head's movement (3 s at 5 fps).
RECENT_FRAMES = 15


@dataclass(frozen=True)
class Perceived:
    """What the server perceived in one observation, ready to be applied to it."""

    frame: dict | None = None
    face: dict | None = None
    head_pitch: float | None = None
    environment: dict = field(default_factory=dict)
    activity: dict = field(default_factory=dict)
    gesture: dict | None = None
    gesture_features: dict = field(default_factory=dict)
    speech: dict | None = None
    timings_ms: dict = field(default_factory=dict)

    @property
    def user_action(self) -> str:
        return self.activity.get("action", "")

    def summary(self) -> dict:
        """What the decision keeps of it: the frame's reading, how the action was read and
        the head's movement."""
        kept = {"frame": self.frame, "activity": self.activity, "gesture": self.gesture_features}
        return {name: value for name, value in kept.items() if value}

    def apply(self, observation: Observation) -> None:
        """Put the server's readings into the observation beside the robot's own."""
        emotions = dict(observation.emotions)
        estimates = (("face", self.face), ("gesture", self.gesture), ("speech", self.speech))
        for modality, estimate in estimates:
            if estimate is not None:
                theirs = emotions.get(modality)
                theirs = theirs if isinstance(theirs, list) else [theirs] if theirs else []
                theirs = [
                    e for e in theirs if not (isinstance(e, dict) and e.get("source") == "server")
                ]
                emotions[modality] = [estimate, *theirs]
        observation.emotions = emotions
        # What the robot measured itself wins over what the server estimates from pixels.
        if observation.head_pitch is None:
            observation.head_pitch = self.head_pitch
        observation.environment = {**self.environment, **observation.environment}
        if not observation.user_action:
            observation.user_action = self.user_action


@dataclass(frozen=True)
class Frame:
    """One JPEG to read, with what the server knows around it."""

    jpeg: bytes
    face_crop: bool = False
    fov_deg: float = 60.0
    # What the visit's last frame showed, if anything.
    previous: dict | None = None
    ward_id: int | None = None


def perceive(observation_id: int) -> Perceived | None:
    """What the server perceives in a pending observation; None when it is not pending."""
    return perceive_together([observation_id]).get(observation_id)


def perceive_together(observation_ids: list[int]) -> dict[int, Perceived]:
    """What the server perceives in each of the observations that is pending, by id.

    The observations are of different visits (robot.batching): their faces go through the
    expression network in one batch.
    """
    observations = list(
        Observation.objects.select_related("session", "visit__patient")
        .filter(pk__in=observation_ids, status=Observation.Status.PENDING)
        .order_by("ts", "pk")
    )
    recent = {observation.pk: _recent_frames(observation) for observation in observations}
    stored = {
        observation.pk: _stored_frame(observation, recent[observation.pk])
        for observation in observations
    }
    to_read = [(pk, frame) for pk, frame in stored.items() if isinstance(frame, Frame)]
    seen = dict(
        zip(
            [pk for pk, _ in to_read],
            perceive_frames([frame for _, frame in to_read]),
            strict=True,
        )
    )
    perceived = {}
    for observation in observations:
        found = seen.get(observation.pk, stored[observation.pk])
        perceived[observation.pk] = in_context(
            found, observation, recent[observation.pk], _recent_levels(observation)
        )
    return perceived


def _stored_frame(observation: Observation, recent: list) -> Frame | Perceived:
    """The observation's frame to read; what it perceived already when there is none to read."""
    if not observation.frame:
        return Perceived()
    try:
        with observation.frame.open("rb") as stored:
            jpeg = stored.read()
    except OSError as error:
        logger.warning("observation %s: frame unreadable: %s", observation.pk, error)
        message = f"the stored frame cannot be read ({error}); {OTHER_READINGS_USED}"
        return Perceived({"status": "unreadable", "message": message})
    capabilities = observation.session.capabilities if observation.session else {}
    return Frame(
        jpeg,
        face_crop=observation.frame_kind == "face",
        fov_deg=capabilities.get("camera_fov_deg", 60.0),
        previous=recent[-1][1] if recent else None,
        ward_id=observation.visit.patient.ward_id,
    )


def in_context(
    seen: Perceived, observation: Observation, recent: list, levels: list[float]
) -> Perceived:
    """``seen`` with the environment's facts, the patient's action and the head's gesture.

    ``recent`` holds the visit's earlier frames as (ts, frame reading), oldest first, and
    ``levels`` its recent sound levels, this observation's included.
    """
    noise = environment.room_noise(levels)
    facts = environment.environment_facts(
        observation.ts, settings.TIME_ZONE, seen.environment.get("light"), noise
    )
    is_speaking = activity.speaking(observation.sound_db, noise)
    motion = activity.face_motion(_face_track(observation.ts, seen.frame, recent))
    action, basis = activity.user_action(observation.user_action, is_speaking, motion)
    read = {"action": action, "from": basis} if action else {}
    if is_speaking is not None:
        read["speaking"] = is_speaking
    if motion is not None:
        read.update(motion.as_dict())
    frames = [(ts.timestamp(), frame) for ts, frame in recent]
    frames.append((observation.ts.timestamp(), seen.frame))
    heard = _speech_estimate(observation.environment.get(voice.SPEECH_FEATURES))
    features = gesture.movement(*gesture.track_of(frames))
    if features is None:
        return replace(seen, environment={**seen.environment, **facts}, activity=read, speech=heard)
    model = active_gesture_model()
    return replace(
        seen,
        environment={**seen.environment, **facts},
        activity=read,
        # An untrained model's estimate (confidence 0) would only hide the robot's own.
        gesture=model.estimate_of(features) if model.trained else None,
        gesture_features=gesture.describe(features),
        speech=heard,
    )


def _speech_estimate(features) -> dict | None:
    """The speech modality's estimate from a chunk's prosody; None until a model is trained
    (an untrained estimate, confidence 0, would only hide the robot's own)."""
    if not isinstance(features, list) or len(features) != len(voice.FEATURES):
        return None
    values = np.array(features, dtype=np.float32)
    if not np.all(np.isfinite(values)):
        return None
    model = active_speech_model()
    return model.estimate_of(values) if model.trained else None


def _face_track(ts: datetime.datetime, frame: dict | None, recent: list) -> list:
    """The current face and the same face in the frames before it, as (seconds, box)."""
    if not frame or frame.get("status") != "face":
        return []
    track, box = [(ts.timestamp(), frame["box"])], frame["box"]
    for earlier_ts, earlier in reversed(recent):
        if not _same_face(earlier, box):
            break
        box = earlier["box"]
        track.append((earlier_ts.timestamp(), box))
    return track[::-1]


def perceive_frame(
    jpeg: bytes,
    face_crop: bool = False,
    fov_deg: float = 60.0,
    previous: dict | None = None,
    ward_id: int | None = None,
) -> Perceived:
    """What one JPEG shows; ``previous`` is what the visit's last frame showed, if anything."""
    return perceive_frames([Frame(jpeg, face_crop, fov_deg, previous, ward_id)])[0]


def perceive_frames(frames: list[Frame]) -> list[Perceived]:
    """What each JPEG shows, in order.

    Their faces go through the expression network together, in one batch, so each frame's
    ``expression`` time is the batch's, and a frame read with others says how many faces
    the batch held.
    """
    model = active_expression_model()
    # Each frame's clock starts when its turn comes, not when the batch's does.
    sightings = [_search(frame) for frame in frames]
    decoded = [search for search, _ in sightings if isinstance(search, FaceSearch)]
    started = time.perf_counter()
    expressions = iter(read_expressions(decoded, model))
    batch_ms = (time.perf_counter() - started) * 1000
    faces_read = sum(search.found for search in decoded)
    enrolled = FaceEnrolment.objects.exists() if faces_read else False
    perceived = []
    for frame, (search, watch) in zip(frames, sightings, strict=True):
        if isinstance(search, Perceived):
            perceived.append(search)
            continue
        probabilities = next(expressions)
        if search.found:
            watch.took("expression", batch_ms)
        reading = describe(search, probabilities, watch, frame.fov_deg)
        perceived.append(_perceived(frame, search, reading, model, watch, enrolled, faces_read))
    return perceived


def _search(frame: Frame) -> tuple[FaceSearch | Perceived, Stopwatch]:
    watch = Stopwatch()
    try:
        image = decode(frame.jpeg, watch)
    except FrameError as error:
        bad = Perceived({"status": "bad_jpeg", "message": f"{error}; {OTHER_READINGS_USED}"})
        return bad, watch
    return find_faces(image, watch, frame.face_crop), watch


def _perceived(
    frame: Frame,
    search: FaceSearch,
    reading: FaceReading,
    model,
    watch: Stopwatch,
    enrolled: bool,
    faces_read: int,
) -> Perceived:
    found = {"status": reading.status, "faces": reading.faces, "model": model.version}
    if not reading.found:
        found["message"] = f"no face in the frame, so no expression was read; {OTHER_READINGS_USED}"
    else:
        found["box"] = list(reading.box)
        if faces_read > 1:
            found["batch"] = faces_read
        if reading.head_pitch is not None:
            found["head_pitch"] = reading.head_pitch
            found["head_yaw"] = reading.head_yaw
        if _same_face(frame.previous, reading.box) and "identity" in frame.previous:
            found["identity"] = frame.previous["identity"]
        elif enrolled:
            found["identity"] = recognise(
                embedding(search.image, reading.box), frame.ward_id
            ).as_dict()
            watch.lap("identity")
    return Perceived(
        frame=found,
        face=reading.estimate(model.version),
        head_pitch=reading.head_pitch,
        environment={"light": reading.light},
        timings_ms=watch.timings_ms,
    )


def _recent_frames(observation: Observation) -> list[tuple[datetime.datetime, dict | None]]:
    """The frames read for the visit's last decisions, as (ts, reading), oldest first."""
    rows = (
        Decision.objects.filter(visit_id=observation.visit_id, ts__lt=observation.ts)
        .order_by("-ts")
        .values_list("ts", "perception__frame")[:RECENT_FRAMES]
    )
    return list(rows)[::-1]


def _recent_levels(observation: Observation) -> list[float]:
    since = observation.ts - datetime.timedelta(seconds=environment.NOISE_WINDOW_S)
    return list(
        Observation.objects.filter(
            visit_id=observation.visit_id,
            ts__gt=since,
            ts__lte=observation.ts,
            sound_db__isnull=False,
        ).values_list("sound_db", flat=True)
    )


def _same_face(previous: dict | None, box) -> bool:
    if not previous or previous.get("status") != "face" or "box" not in previous:
        return False
    (ax, ay, aw, ah), (bx, by, bw, bh) = previous["box"], box
    overlap_w = max(0, min(ax + aw, bx + bw) - max(ax, bx))
    overlap_h = max(0, min(ay + ah, by + bh) - max(ay, by))
    overlap = overlap_w * overlap_h
    union = aw * ah + bw * bh - overlap
    return union > 0 and overlap / union >= SAME_FACE_IOU
