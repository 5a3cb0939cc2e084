"""How far the patient's head is bowed and turned: pitch and yaw in degrees from 68 landmarks.

Six landmarks (nose tip, chin, the outer eye corners, the mouth corners) are matched to a
generic 3D face with ``cv2.solvePnP`` through a pinhole camera of the robot's field of view.
The landmark model (dlib's 68 points) was trained on iBUG 300-W, whose images are licensed
for non-commercial research only; see the README before a commercial deployment.
"""

import math

import cv2
import numpy as np

from robot.perception import landmarks

# A generic head in millimetres-ish units, x right, y down, z away from the camera (so that a
# face looking straight into the camera has no rotation); the nose tip is the origin.
GENERIC_FACE = np.array(
    [
        (0.0, 0.0, 0.0),  # nose tip (landmark 30)
        (0.0, 330.0, 65.0),  # chin (8)
        (-225.0, -170.0, 135.0),  # outer corner of the left eye (36)
        (225.0, -170.0, 135.0),  # outer corner of the right eye (45)
        (-150.0, 150.0, 125.0),  # left mouth corner (48)
        (150.0, 150.0, 125.0),  # right mouth corner (54)
    ]
)
LANDMARKS = [30, 8, 36, 45, 48, 54]


def camera(width: int, height: int, fov_deg: float) -> np.ndarray:
    focal = (width / 2) / math.tan(math.radians(fov_deg) / 2)
    return np.array([[focal, 0, width / 2], [0, focal, height / 2], [0, 0, 1]], dtype=np.float64)


def pose_from_points(
    points: np.ndarray, width: int, height: int, fov_deg: float
) -> tuple[float, float] | None:
    """(pitch, yaw) in degrees from the 68 landmarks; None if unsolved.

    Pitch: bowed downwards is positive. Yaw: turned towards the image's right is positive.
    """
    solved, rotation, _ = cv2.solvePnP(
        GENERIC_FACE, points[LANDMARKS], camera(width, height, fov_deg), None
    )
    if not solved:
        return None
    matrix, _ = cv2.Rodrigues(rotation)
    # Rotation about the camera's horizontal axis; with y down, a raised chin is positive.
    raised = math.degrees(math.atan2(matrix[2, 1], matrix[2, 2]))
    # Rotation about the vertical axis, read after the pitch has been taken out.
    turned = math.degrees(math.atan2(-matrix[2, 0], math.hypot(matrix[2, 1], matrix[2, 2])))
    return round(-raised, 2), round(-turned, 2)


def head_pose(image_bgr: np.ndarray, box, fov_deg: float = 60.0) -> tuple[float, float] | None:
    """(pitch, yaw) of the face in ``box`` (from the detector) in a frame of that field of view."""
    detection = landmarks.shape(landmarks.rgb(image_bgr), box, landmarks.sixty_eight_points())
    height, width = image_bgr.shape[:2]
    return pose_from_points(landmarks.points(detection), width, height, fov_deg)


def head_pitch(image_bgr: np.ndarray, box, fov_deg: float = 60.0) -> float | None:
    """The pitch of the face in ``box`` (from the detector) in a frame of that field of view."""
    pose = head_pose(image_bgr, box, fov_deg)
    return pose[0] if pose else None
