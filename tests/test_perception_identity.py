"""The robot knows the people enrolled with it by their face, and never guesses anyone else."""

import cv2
import numpy as np
import pytest
from skimage import data as sample_images

from robot.models import FaceEnrolment
from robot.perception.faces import FrameError
from robot.perception.identity import THRESHOLD, NoFace, enrol, identify

pytestmark = pytest.mark.django_db


def jpeg(image_bgr) -> bytes:
    return cv2.imencode(".jpg", image_bgr, [cv2.IMWRITE_JPEG_QUALITY, 90])[1].tobytes()


def astronaut():
    return cv2.cvtColor(sample_images.astronaut(), cv2.COLOR_RGB2BGR)


def strangers(count: int):
    """Photos of other people: faces from Labeled Faces in the Wild, shipped with scikit-image."""
    for face in sample_images.lfw_subset()[:count]:
        big = cv2.resize((face * 255).astype(np.uint8), (200, 200), interpolation=cv2.INTER_CUBIC)
        yield cv2.cvtColor(big, cv2.COLOR_GRAY2BGR)


def test_an_enrolled_patient_is_recognised_in_another_frame(patient):
    enrol(jpeg(astronaut()), patient=patient)
    later = (cv2.flip(astronaut(), 1).astype(np.float32) * 0.5).astype(np.uint8)
    found = identify(jpeg(later), ward_id=patient.ward_id)
    assert (found.kind, found.id) == ("patient", patient.pk)
    assert found.distance < THRESHOLD


def test_a_stranger_stays_unknown(patient):
    enrol(jpeg(astronaut()), patient=patient)
    seen = [found for photo in strangers(20) if (found := identify(jpeg(photo))) is not None]
    assert len(seen) >= 10
    for found in seen:
        assert not found.known
        assert found.distance > THRESHOLD


def test_a_clinician_is_recognised_on_every_ward(nurse, ward):
    enrol(jpeg(astronaut()), user=nurse)
    found = identify(jpeg(astronaut()), ward_id=ward.pk + 100)
    assert (found.kind, found.id) == ("user", nurse.pk)


def test_a_patient_of_another_ward_is_not_a_candidate(patient):
    enrol(jpeg(astronaut()), patient=patient)
    assert not identify(jpeg(astronaut()), ward_id=patient.ward_id + 100).known


def test_the_photo_is_kept_only_with_the_patients_consent(patient):
    without = enrol(jpeg(astronaut()), patient=patient)
    assert len(without.embedding) == 128 and not without.photo
    patient.consent_to_recording = True
    patient.save()
    kept = enrol(jpeg(astronaut()), patient=patient)
    assert kept.photo and kept.photo.size > 1000


def test_a_photo_without_a_face_or_a_corrupt_one_enrols_nobody(patient):
    coffee = cv2.cvtColor(sample_images.coffee(), cv2.COLOR_RGB2BGR)
    with pytest.raises(NoFace, match="no face in the photo"):
        enrol(jpeg(coffee), patient=patient)
    with pytest.raises(FrameError, match="not a decodable JPEG"):
        enrol(jpeg(astronaut())[:1000], patient=patient)
    assert not FaceEnrolment.objects.exists()
    assert identify(jpeg(coffee)) is None
