"""dlib's face models from the face-recognition-models package, each loaded once per process.

The package's own module needs pkg_resources (gone from recent setuptools), so its files are
found without importing it.
"""

import functools
import importlib.util
from pathlib import Path

import cv2
import dlib
import numpy as np


def model_file(name: str) -> Path:
    spec = importlib.util.find_spec("face_recognition_models")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("the face-recognition-models package is not installed")
    return Path(spec.submodule_search_locations[0]) / "models" / name


@functools.cache
def five_points() -> dlib.shape_predictor:
    return dlib.shape_predictor(str(model_file("shape_predictor_5_face_landmarks.dat")))


@functools.cache
def sixty_eight_points() -> dlib.shape_predictor:
    return dlib.shape_predictor(str(model_file("shape_predictor_68_face_landmarks.dat")))


@functools.cache
def embedder() -> dlib.face_recognition_model_v1:
    return dlib.face_recognition_model_v1(
        str(model_file("dlib_face_recognition_resnet_model_v1.dat"))
    )


def rgb(image_bgr: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(image_bgr, cv2.COLOR_BGR2RGB) if image_bgr.ndim == 3 else image_bgr


def shape(image_rgb: np.ndarray, box, predictor) -> dlib.full_object_detection:
    x, y, w, h = box
    return predictor(image_rgb, dlib.rectangle(int(x), int(y), int(x + w), int(y + h)))


def points(detection: dlib.full_object_detection) -> np.ndarray:
    return np.array([(p.x, p.y) for p in detection.parts()], dtype=np.float64)
