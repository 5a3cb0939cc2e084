"""Approach: drive up to the patient and stop 50–70 cm in front of them, as the research did.

The distance comes from the face's width in the frame (pinhole camera: distance = focal length
× real width / width in pixels, the focal length from the camera's field of view in ``hello``).
Each frame steers the robot: forward (or back) in proportion to the distance still to go,
turning to keep the face centred; inside the band it stops and deploys the kickstand. With no
face in view it stops rather than drive blind through a ward.
"""

import math
from dataclasses import dataclass

from django.db import transaction

from robot.link import commands
from robot.models import Robot

AVERAGE_FACE_WIDTH_CM = 14.0
BAND_CM = (50.0, 70.0)
# It stops within this of the target and this far inside the band, so that the error of a
# face-size estimate (a few per cent) and the last frame's latency still leave it in the band.
ARRIVAL_TOLERANCE_CM = 5.0
BAND_MARGIN_CM = 3.0
FORWARD_GAIN = 0.004  # throttle per cm still to go
# Slower than this the last few centimetres take for ever (latency eats small steps).
MIN_THROTTLE, MAX_FORWARD, MAX_BACK, MAX_TURN = 0.15, 0.6, 0.3, 0.5
# A drive step holds until about the next frame, and the deadman stops it if none comes.
STEP_HOLD_S = 0.6


@dataclass(frozen=True)
class Step:
    action: str  # "drive", "arrived" or "no_face"
    distance_cm: float | None = None
    throttle: float = 0.0
    turn: float = 0.0


def distance_cm(face_width_px: float, frame_width_px: float, fov_deg: float) -> float:
    focal_px = (frame_width_px / 2) / math.tan(math.radians(fov_deg) / 2)
    return focal_px * AVERAGE_FACE_WIDTH_CM / face_width_px


def steer(face, frame_width: int, fov_deg: float, target_cm: float) -> Step:
    if face is None:
        return Step("no_face")
    x, _, width, _ = face
    distance = distance_cm(width, frame_width, fov_deg)
    nearest = max(BAND_CM[0] + BAND_MARGIN_CM, target_cm - ARRIVAL_TOLERANCE_CM)
    farthest = min(BAND_CM[1] - BAND_MARGIN_CM, target_cm + ARRIVAL_TOLERANCE_CM)
    if nearest <= distance <= farthest:
        return Step("arrived", distance)
    offset = (x + width / 2 - frame_width / 2) / (frame_width / 2)
    to_go = distance - target_cm
    speed = max(MIN_THROTTLE, FORWARD_GAIN * abs(to_go))
    throttle = min(MAX_FORWARD, speed) if to_go > 0 else -min(MAX_BACK, speed)
    turn = max(-MAX_TURN, min(MAX_TURN, 0.8 * offset))
    return Step("drive", distance, throttle, turn)


def step_for(observation, frame: dict | None) -> Step | None:
    """One step of an approach in progress for the observation's robot, from the face that
    perception found in its frame (``frame``, the frame's reading); None when no approach is
    under way or the frame could not be read."""
    robot = observation.robot
    if robot.approach_target_cm is None or not frame or "width" not in frame:
        return None
    fov = (observation.session.capabilities if observation.session else {}).get(
        "camera_fov_deg", 60.0
    )
    face = frame.get("box") if frame.get("status") == "face" else None
    step = steer(face, frame["width"], fov, robot.approach_target_cm)
    with transaction.atomic():
        if step.action == "drive":
            drive = {"throttle": step.throttle, "turn": step.turn}
            commands.issue(robot, "drive", drive, hold_s=STEP_HOLD_S)
        else:
            commands.issue(robot, "stop")
        if step.action == "arrived":
            commands.issue(robot, "kickstand", {"action": "deploy"})
            Robot.objects.filter(pk=robot.pk).update(approach_target_cm=None)
    return step
