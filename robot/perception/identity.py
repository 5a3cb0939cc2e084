"""Who is in front of the robot: enrolled patients and clinicians, recognised by their face.

A face becomes a 128-number embedding (dlib's resnet, CC0); two photos of one person lie
closer than 0.6 apart, of two people farther. Anyone farther than that from every enrolled
face stays unknown; the robot never guesses a name. Only embeddings are needed: a photo is
kept only for a patient who consented to recording.
"""

from dataclasses import dataclass

import numpy as np
from django.core.files.base import ContentFile
from django.db.models import Q

from robot.models import FaceEnrolment
from robot.perception import landmarks
from robot.perception.faces import largest_face, read_jpeg

THRESHOLD = 0.6


class NoFace(ValueError):
    """The photo shows no face to enrol."""


def embedding(image_bgr: np.ndarray, box) -> np.ndarray:
    """The face's embedding (the box from the detector, in pixels)."""
    picture = landmarks.rgb(image_bgr)
    detection = landmarks.shape(picture, box, landmarks.five_points())
    return np.array(landmarks.embedder().compute_face_descriptor(picture, detection))


def enrol(photo_jpeg: bytes, patient=None, user=None) -> FaceEnrolment:
    """Enrol the largest face of a photo for a patient or a clinician."""
    if (patient is None) == (user is None):
        raise ValueError("a face is enrolled for a patient or for a clinician")
    image = read_jpeg(photo_jpeg)
    box = largest_face(image)
    if box is None:
        raise NoFace("no face in the photo; enrol a photo that shows the face from the front")
    face = FaceEnrolment(
        patient=patient, user=user, embedding=[float(v) for v in embedding(image, box)]
    )
    if patient is not None and patient.consent_to_recording:
        face.photo.save(f"patient-{patient.pk}.jpg", ContentFile(photo_jpeg), save=False)
    face.save()
    return face


@dataclass(frozen=True)
class Identity:
    """A recognised person (``kind`` "patient" or "user"), or an unknown face (kind None)."""

    kind: str | None
    id: int | None
    distance: float

    @property
    def known(self) -> bool:
        return self.kind is not None

    def as_dict(self) -> dict:
        return {"kind": self.kind, "id": self.id, "distance": round(self.distance, 4)}


def recognise(face_embedding: np.ndarray, ward_id: int | None = None) -> Identity:
    """The nearest enrolled person within the threshold, else unknown.

    With a ward, only that ward's patients (and every clinician) are candidates.
    """
    enrolled = FaceEnrolment.objects.all()
    if ward_id is not None:
        enrolled = enrolled.filter(Q(patient__ward_id=ward_id) | Q(patient__isnull=True))
    rows = list(enrolled.values_list("patient_id", "user_id", "embedding"))
    if not rows:
        return Identity(None, None, float("inf"))
    gallery = np.array([row[2] for row in rows])
    distances = np.linalg.norm(gallery - face_embedding, axis=1)
    nearest = int(np.argmin(distances))
    distance = float(distances[nearest])
    if distance > THRESHOLD:
        return Identity(None, None, distance)
    patient_id, user_id, _ = rows[nearest]
    return (
        Identity("patient", patient_id, distance)
        if patient_id
        else Identity("user", user_id, distance)
    )


def identify(jpeg: bytes, ward_id: int | None = None) -> Identity | None:
    """Who is in a photo; None when it shows no face. ``FrameError`` for a corrupt photo."""
    image = read_jpeg(jpeg)
    box = largest_face(image)
    return recognise(embedding(image, box), ward_id) if box is not None else None
