"""What the patient is doing: speaking, walking or resting, from the voice and the face.

Speaking is voice activity: the observation's sound level stands clearly above the room's
noise. Walking and resting are read from the face across the visit's last seconds of frames:
a walking patient's face crosses the frame, or grows and shrinks as they come and go, far
faster than a seated or lying patient's moves; a face that stays put is a resting patient.
Only the trend over the window counts, so the detector's jitter from frame to frame does not.
The robot's own view of what the patient does (its ``action``) wins over all of this; a
robot driving beside a walking patient sees a still face, so it should say so itself.
"""

from dataclasses import dataclass

import numpy as np

SPEECH_MARGIN_DB = 10.0
# No ward is quieter than this: a microphone's digital silence is no floor to hear speech over.
QUIETEST_ROOM_DB = 30.0

MOTION_WINDOW_S = 2.0
MOTION_MIN_FRAMES = 3
MOTION_MIN_SPAN_S = 0.5
# Face widths per second across the frame, and the face's size change (natural log per second).
WALKING_SPEED = 1.0
WALKING_SCALING = 0.3


def speaking(level_db: float | None, noise_db: float | None) -> bool | None:
    """Whether the level is speech over the room's noise; None when either is unknown."""
    if level_db is None or noise_db is None:
        return None
    return level_db >= max(noise_db, QUIETEST_ROOM_DB) + SPEECH_MARGIN_DB


@dataclass(frozen=True)
class FaceMotion:
    """How fast the face moves across the frame (face widths/s) and changes size (1/s)."""

    speed: float
    scaling: float

    @property
    def walking(self) -> bool:
        return self.speed >= WALKING_SPEED or abs(self.scaling) >= WALKING_SCALING

    def as_dict(self) -> dict:
        # Adding 0.0 shows a still face's -0.0 as 0.0.
        return {
            "face_speed": round(self.speed, 3) + 0.0,
            "face_scaling": round(self.scaling, 3) + 0.0,
        }


def face_motion(track) -> FaceMotion | None:
    """The face's motion from ``track``: (seconds, (x, y, width, height)) of one face, in
    time order, ending with the current frame; None over too few frames or too short a time."""
    if not track:
        return None
    end = track[-1][0]
    recent = [(t, box) for t, box in track if end - t <= MOTION_WINDOW_S]
    times = np.array([t for t, _ in recent], dtype=np.float64)
    if len(recent) < MOTION_MIN_FRAMES or np.ptp(times) < MOTION_MIN_SPAN_S:
        return None
    boxes = np.array([box for _, box in recent], dtype=np.float64)
    width = boxes[:, 2].mean()
    centre_x = (boxes[:, 0] + boxes[:, 2] / 2) / width
    centre_y = (boxes[:, 1] + boxes[:, 3] / 2) / width
    slope_x = np.polyfit(times, centre_x, 1)[0]
    slope_y = np.polyfit(times, centre_y, 1)[0]
    scaling = np.polyfit(times, np.log(boxes[:, 2]), 1)[0]
    return FaceMotion(float(np.hypot(slope_x, slope_y)), float(scaling))


def user_action(hint: str, is_speaking: bool | None, motion: FaceMotion | None) -> tuple[str, str]:
    """The patient's action and what it was read from; ("", "") when nothing tells.

    One action per observation: the robot's own word first, then walking (the whole body
    moving says more than the voice), then speaking, then a still face.
    """
    if hint:
        return hint, "robot"
    if motion is not None and motion.walking:
        return "walking", "face movement"
    if is_speaking:
        return "speaking", "voice activity"
    if motion is not None:
        return "resting", "face movement"
    return "", ""
