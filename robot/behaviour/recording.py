"""What the robot keeps of a visit: frames only while recording, only with the patient's consent.

Every frame is stored when it arrives, because perception reads it; once the decision is made
the frame is kept as part of the visit's recording only if the patient consented and recording
was on (the cognition's record_data action, or an operator's record command). Kept frames are
deleted after the retention period.
"""

import datetime

from django.conf import settings
from django.db import transaction
from django.utils import timezone

from robot.models import Observation, Visit


def is_recording(visit_id: int) -> bool:
    """Whether the visit's frames are being kept: the patient consented, and an operator asked
    or the robot's record_data behaviour is in force."""
    visit = Visit.objects.select_related("patient", "state").get(pk=visit_id)
    if not visit.patient.consent_to_recording:
        return False
    gates = visit.state.state.get("gates", {}) if hasattr(visit, "state") else {}
    return visit.recording_requested or gates.get("record", {}).get("active", False)


def release_files(observation: Observation, decision) -> dict[str, str]:
    """The observation's files its decision lets go, as the fields to clear in its row (the
    caller writes them with the decision); each is deleted from disk once that is committed.

    Its frame is kept in the recording of a consenting patient, else let go; its sound, read by
    now, is let go in any case: RNA keeps sound levels, never sound.
    """
    released = {}
    if observation.audio:
        released["audio"] = _let_go(observation.audio)
    visit = observation.visit
    recording = "record_data" in decision.actions or visit.recording_requested
    if observation.frame and not (recording and visit.patient.consent_to_recording):
        released["frame"] = _let_go(observation.frame)
    return released


def _let_go(file) -> str:
    name, storage = file.name, file.storage
    file.name = ""
    transaction.on_commit(lambda: storage.delete(name))
    return ""


def _delete_frame(observation: Observation) -> None:
    name = observation.frame.name
    Observation.objects.filter(pk=observation.pk).update(frame="")
    observation.frame.name = ""
    # Removed from disk only once the row no longer points at it.
    transaction.on_commit(lambda: observation.frame.storage.delete(name))


def purge_expired(now: datetime.datetime | None = None) -> int:
    """Delete kept frames older than the retention period; how many were deleted."""
    horizon = (now or timezone.now()) - datetime.timedelta(days=settings.RECORDING_RETENTION_DAYS)
    expired = Observation.objects.filter(ts__lt=horizon).exclude(frame="")
    count = 0
    for observation in expired.iterator():
        with transaction.atomic():
            _delete_frame(observation)
        count += 1
    return count
