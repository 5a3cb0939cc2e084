"""Head gestures: how the patient's head moves over the last seconds, and the emotion in it.

The head's pitch (bowed is positive) and yaw (turned to the image's right is positive) are
read from each frame's landmarks; over a window of frames they give the gesture's features:
how fast the head nods and turns, how far, how many nods and shakes it makes, how much of the
time it stays still, and where it points on average. A small classifier, trained on a deployment's
own recorded head tracks, reads the emotion from them; until then it says nothing.
"""

import numpy as np

from robot.perception.classifier import FeatureModel

WINDOW_S = 3.0
MIN_FRAMES = 5
# A swing of the head smaller than this is the landmarks' jitter, not a nod or a shake.
SWING_DEG = 5.0
# Within this many degrees of where it mostly points (pitch and yaw together), the head is
# still: a share of frames rather than a speed, so the landmarks' jitter, which grows with
# the frame rate when differentiated, does not read as movement.
STILL_DEG = 4.0

FEATURES = (
    "pitch_speed",
    "yaw_speed",
    "pitch_range",
    "yaw_range",
    "nods",
    "shakes",
    "stillness",
    "pitch_mean",
)


def swings(angles: np.ndarray, threshold: float = SWING_DEG) -> int:
    """Moves of at least ``threshold`` degrees between turning points (a nod is two)."""
    if len(angles) < 2:
        return 0
    low = high = extreme = float(angles[0])
    direction, turns = 0, 0
    for angle in map(float, angles[1:]):
        if direction == 0:
            low, high = min(low, angle), max(high, angle)
            if angle - low >= threshold or high - angle >= threshold:
                direction, extreme = (1 if angle - low >= threshold else -1), angle
        elif (angle - extreme) * direction > 0:
            extreme = angle
        elif abs(angle - extreme) >= threshold:
            turns, direction, extreme = turns + 1, -direction, angle
    # Every turn ends one move; the move in progress at the end counts too.
    return turns + (direction != 0)


def track_of(frames) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seconds, pitch and yaw of the frames with a pose in the window that ends at the last.

    ``frames`` are (seconds, frame reading or None) in time order, the current one last.
    """
    end = frames[-1][0] if frames else 0.0
    posed = [
        (t, frame["head_pitch"], frame["head_yaw"])
        for t, frame in frames
        if end - t <= WINDOW_S
        and frame
        and frame.get("head_pitch") is not None
        and frame.get("head_yaw") is not None
    ]
    if not posed:
        return np.empty(0), np.empty(0), np.empty(0)
    recent = np.array(posed, dtype=np.float64)
    return recent[:, 0], recent[:, 1], recent[:, 2]


def movement(times: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray | None:
    """The gesture's features (``FEATURES``) over a track; None with too few frames."""
    if len(times) < MIN_FRAMES:
        return None
    elapsed = np.maximum(np.diff(times), 1e-3)
    pitch_rate, yaw_rate = np.diff(pitch) / elapsed, np.diff(yaw) / elapsed
    # A nod goes down and back up, a shake one way and back: two swings each.
    nods, shakes = swings(pitch) / 2, swings(yaw) / 2
    still = np.hypot(pitch - np.median(pitch), yaw - np.median(yaw)) < STILL_DEG
    return np.array(
        [
            np.abs(pitch_rate).mean(),
            np.abs(yaw_rate).mean(),
            np.ptp(pitch),
            np.ptp(yaw),
            nods,
            shakes,
            still.mean(),
            pitch.mean(),
        ],
        dtype=np.float32,
    )


def windows(times: np.ndarray, pitch: np.ndarray, yaw: np.ndarray):
    """The features of each consecutive window of a long track (as training reads it)."""
    start = 0
    while start < len(times):
        end = int(np.searchsorted(times, times[start] + WINDOW_S, side="right"))
        features = movement(times[start:end], pitch[start:end], yaw[start:end])
        if features is not None:
            yield features
        start = end


def describe(features: np.ndarray) -> dict[str, float]:
    return {name: round(float(value), 3) for name, value in zip(FEATURES, features, strict=True)}


class GestureModel(FeatureModel):
    """The gesture-emotion classifier over head movement; untrained, it says nothing."""

    FEATURES = FEATURES

    def estimate(self, times: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> dict | None:
        """The gesture modality's estimate, or None when the track is too short to read."""
        features = movement(times, pitch, yaw)
        return None if features is None else self.estimate_of(features)
