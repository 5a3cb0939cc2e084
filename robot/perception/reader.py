"""Perception, once per frame: what the server reads in an observation before it is decided.

It changes nothing itself: the pipeline applies what it perceived to the observation when it
decides, so running a task again gives the same single decision. A frame without a face, or one
that cannot be read, costs only the server's face readings: the observation's other readings
(sound, head, a robot's own estimate) still decide, and the decision says so. A PCM chunk the
robot sent is read here too (its level, and the prosody the speech model reads); the sound
itself is never kept.

Who the face is costs more than the rest of a frame together, so it is asked only when a new
face appears: when the visit's previous frame showed none, or a face elsewhere.

Every observation, with a frame or without, also gets the environment model's facts (light,
the room's noise, the time of day at the hospital) and the patient's action, read over the
visit's recent frames and sound levels: perception's memory of the visit, which it hands back
updated (the pipeline keeps it with the visit). What the robot sent itself wins over both.
"""

import datetime
import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np
from django.conf import settings

from robot import revision
from robot.models import FaceEnrolment, Observation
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
from robot.precision import compact

logger = logging.getLogger(__name__)

OTHER_READINGS_USED = "the observation's other readings were used"
# Boxes of one face in consecutive frames overlap at least this much (intersection over union).
SAME_FACE_IOU = 0.3
# Frames perception remembers of a visit, for the face's and the head's movement (3 s at 5 fps).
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
    # The level of the robot's PCM chunk, when it sent one.
    sound_db: float | None = None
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
        if observation.sound_db is None:
            observation.sound_db = self.sound_db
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


def remembered(memory: dict | None) -> tuple[list, list]:
    """Perception's memory of a visit as (recent frames: [(ts, reading)], recent levels:
    [(ts, dB)]), oldest first, times as datetimes."""
    memory = memory or {}
    frames = [(_when(ts), reading) for ts, reading in memory.get("frames", [])]
    levels = [(_when(ts), level) for ts, level in memory.get("levels", [])]
    return frames, levels


def _when(ts: float) -> datetime.datetime:
    return datetime.datetime.fromtimestamp(ts, tz=datetime.UTC)


def remember(memory: dict | None, observation: Observation, perceived: Perceived) -> dict:
    """The visit's memory once this observation is perceived: its frame reading joins the
    recent frames, its level the recent levels; older ones are forgotten."""
    frames, levels = remembered(memory)
    ts = observation.ts
    frames = [*frames, (ts, perceived.frame)][-RECENT_FRAMES:]
    level = observation.sound_db if observation.sound_db is not None else perceived.sound_db
    levels = _levels_until(levels, ts, level)
    return {
        "frames": [[when.timestamp(), reading] for when, reading in frames],
        "levels": [[when.timestamp(), db] for when, db in levels],
    }


def _levels_until(levels: list, ts: datetime.datetime, level: float | None) -> list:
    """The visit's sound levels in the noise window up to ``ts``, with ``level`` at ``ts``."""
    if level is not None:
        levels = [*levels, (ts, level)]
    since = ts - datetime.timedelta(seconds=environment.NOISE_WINDOW_S)
    return [(when, db) for when, db in levels if since < when <= ts]


def perceive_batch(items: list[tuple[Observation, dict | None]]) -> list[Perceived]:
    """What the server perceives in each observation, given each visit's memory, in order.

    The observations are of different visits (a turn of the pipeline): their faces go through
    the expression network in one batch.
    """
    stored = [_stored_frame(observation, memory) for observation, memory in items]
    to_read = [(index, frame) for index, frame in enumerate(stored) if isinstance(frame, Frame)]
    seen = dict(
        zip(
            [index for index, _ in to_read],
            perceive_frames([frame for _, frame in to_read]),
            strict=True,
        )
    )
    perceived = []
    for index, (observation, memory) in enumerate(items):
        found = seen.get(index, stored[index])
        heard, sound_db, features = _heard(observation)
        frames, levels = remembered(memory)
        level = observation.sound_db if observation.sound_db is not None else sound_db
        recent_levels = [db for _, db in _levels_until(levels, observation.ts, level)]
        found = replace(found, sound_db=sound_db, speech=heard)
        if features is not None:
            found = replace(
                found, environment={**found.environment, voice.SPEECH_FEATURES: features}
            )
        earlier = [(when, reading) for when, reading in frames if when < observation.ts]
        read = in_context(found, observation, earlier, recent_levels)
        # Stored with the observation: kept to the digits RNA keeps.
        estimates = {name: compact(getattr(read, name)) for name in ("face", "speech", "gesture")}
        perceived.append(replace(read, **estimates))
    return perceived


def _heard(observation: Observation) -> tuple[dict | None, float | None, list | None]:
    """From the robot's PCM chunk, if it sent one: the speech model's estimate, the level in
    dB and the prosody; what the robot measured itself wins (its own ``sound_db``)."""
    if not observation.audio:
        return None, None, None
    try:
        with observation.audio.open("rb") as stored:
            samples, rate = voice.read_wav(stored)
    except (OSError, ValueError, EOFError) as error:
        logger.warning("observation %s: audio unreadable: %s", observation.pk, error)
        return None, None, None
    level = voice.level_db(samples, settings.ROBOT_MIC_CALIBRATION_DB)
    features = voice.speech_features(samples, rate)
    return _speech_estimate(features), level, features


def _stored_frame(observation: Observation, memory: dict | None) -> "Frame | Perceived":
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
    frames, _ = remembered(memory)
    earlier = [reading for when, reading in frames if when < observation.ts]
    return Frame(
        jpeg,
        face_crop=observation.frame_kind == "face",
        fov_deg=capabilities.get("camera_fov_deg", 60.0),
        previous=earlier[-1] if earlier else None,
        ward_id=observation.visit.patient.ward_id,
    )


def in_context(
    seen: Perceived, observation: Observation, recent: list, levels: list[float]
) -> Perceived:
    """``seen`` with the environment's facts, the patient's action and the head's gesture.

    ``recent`` holds the visit's earlier frames as (ts, frame reading), oldest first, and
    ``levels`` its recent sound levels, this observation's included.
    """
    sound_db = observation.sound_db if observation.sound_db is not None else seen.sound_db
    noise = environment.room_noise(levels)
    facts = environment.environment_facts(
        observation.ts, settings.TIME_ZONE, seen.environment.get("light"), noise
    )
    is_speaking = activity.speaking(sound_db, noise)
    motion = activity.face_motion(_face_track(observation.ts, seen.frame, recent))
    action, basis = activity.user_action(observation.user_action, is_speaking, motion)
    read = {"action": action, "from": basis} if action else {}
    if is_speaking is not None:
        read["speaking"] = is_speaking
    if motion is not None:
        read.update(motion.as_dict())
    frames = [(ts.timestamp(), frame) for ts, frame in recent]
    frames.append((observation.ts.timestamp(), seen.frame))
    features = gesture.movement(*gesture.track_of(frames))
    if features is None:
        return replace(seen, environment={**seen.environment, **facts}, activity=read)
    model = active_gesture_model()
    return replace(
        seen,
        environment={**seen.environment, **facts},
        activity=read,
        # An untrained model's estimate (confidence 0) would only hide the robot's own.
        gesture=model.estimate_of(features) if model.trained else None,
        gesture_features=gesture.describe(features),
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
    enrolled = revision.kept(("enrolled",), FaceEnrolment.objects.exists) if faces_read else False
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
    width = search.image.shape[1]
    found = {
        "status": reading.status,
        "faces": reading.faces,
        "model": model.version,
        "width": width,
    }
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


def _same_face(previous: dict | None, box) -> bool:
    if not previous or previous.get("status") != "face" or "box" not in previous:
        return False
    (ax, ay, aw, ah), (bx, by, bw, bh) = previous["box"], box
    overlap_w = max(0, min(ax + aw, bx + bw) - max(ax, bx))
    overlap_h = max(0, min(ay + ah, by + bh) - max(ay, by))
    overlap = overlap_w * overlap_h
    union = aw * ah + bw * bh - overlap
    return union > 0 and overlap / union >= SAME_FACE_IOU
