"""Observation sequences for cognition tests: a visit, and frames at the robot's own times."""

import datetime

from robot.models import Observation
from robot.perception.reader import perceive_batch
from robot.pipeline import decide

START = datetime.datetime(2026, 12, 1, 9, 0, tzinfo=datetime.UTC)

FACES = {
    "distressed": {"sadness": 0.7, "fear": 0.2, "neutral": 0.1},
    "calm": {"neutral": 0.85, "happiness": 0.05, "sadness": 0.05, "surprise": 0.05},
    "happy": {"happiness": 0.9, "neutral": 0.1},
}


def observe(visit, seconds: float, face: str | None = "calm", sound=60.0, head=0.0, **extra):
    emotions = extra.pop("emotions", None)
    if emotions is None:
        emotions = (
            {} if face is None else {"face": {"probabilities": FACES[face], "confidence": 0.9}}
        )
    return Observation.objects.create(
        robot=visit.robot,
        visit=visit,
        seq=int(seconds * 1000),
        ts=START + datetime.timedelta(seconds=seconds),
        sound_db=sound,
        head_pitch=head,
        emotions=emotions,
        **extra,
    )


def stream(visit, start: float, stop: float, fps: float = 5.0, **reading):
    """Decide frame by frame from ``start`` to ``stop`` seconds; the decisions, in order."""
    decisions = []
    frames = round((stop - start) * fps)
    for frame in range(frames):
        observation = observe(visit, start + frame / fps, **reading)
        decisions.append(decide(observation.pk))
    return decisions


def perceive(observation_id: int):
    """What perception reads in one stored observation of a visit seen for the first time."""
    return perceive_batch([(Observation.objects.get(pk=observation_id), None)])[0]
