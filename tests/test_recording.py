"""Frames are kept only while recording, only with consent, only for as long as allowed."""

import datetime

import pytest
from django.core.files.base import ContentFile
from django.core.files.storage import default_storage
from django.urls import reverse

from robot.behaviour.recording import purge_expired
from robot.link import commands
from robot.models import Observation
from robot.pipeline import decide
from tests.cognition import observe
from tests.robots import jpeg_of_a_face

pytestmark = pytest.mark.django_db(transaction=True)


def observe_with_frame(visit, seconds, **reading):
    observation = observe(visit, seconds, **reading)
    observation.frame.save(f"f{observation.pk}.jpg", ContentFile(jpeg_of_a_face()))
    return observation


def stream_frames(visit, seconds: float, fps: int = 5):
    observations = [observe_with_frame(visit, i / fps) for i in range(int(seconds * fps))]
    for observation in observations:
        decide(observation.pk)
    return [Observation.objects.get(pk=o.pk) for o in observations]


def test_a_consenting_patients_frames_are_kept_while_the_robot_records(visit):
    visit.patient.consent_to_recording = True
    visit.patient.save()
    observations = stream_frames(visit, 3)
    recording = [o for o in observations if o.decision.actions.count("record_data")]
    assert recording, "the baseline records a calm patient after a second"
    assert all(o.frame for o in recording)
    # Before recording started, frames were only read by perception, then deleted.
    assert not observations[0].frame


def test_without_consent_no_frame_is_kept_and_the_files_are_gone(visit):
    assert not visit.patient.consent_to_recording
    observations = [observe_with_frame(visit, i / 5) for i in range(15)]
    files = [o.frame.name for o in observations]
    assert all(default_storage.exists(name) for name in files)
    for observation in observations:
        decide(observation.pk)
    assert not Observation.objects.exclude(frame="").exists()
    assert not any(default_storage.exists(name) for name in files)


def test_an_operators_record_command_keeps_frames_but_never_without_consent(visit):
    commands.issue(visit.robot, "record", {"action": "start"})
    visit.refresh_from_db()
    assert visit.recording_requested
    assert not any(o.frame for o in stream_frames(visit, 1))
    visit.patient.consent_to_recording = True
    visit.patient.save()
    observation = observe_with_frame(visit, 10)
    decide(observation.pk)
    observation.refresh_from_db()
    assert observation.frame


def test_frames_past_the_retention_period_are_purged(visit, settings):
    settings.RECORDING_RETENTION_DAYS = 30
    visit.patient.consent_to_recording = True
    visit.patient.save()
    kept = [o for o in stream_frames(visit, 3) if o.frame]
    later = kept[-1].ts + datetime.timedelta(days=31)
    assert purge_expired(now=later) == len(kept)
    assert not Observation.objects.exclude(frame="").exists()
    assert purge_expired(now=later) == 0


def test_a_nurse_lists_and_plays_a_recording(client, nurse, visit):
    visit.patient.consent_to_recording = True
    visit.patient.save()
    kept = [o for o in stream_frames(visit, 3) if o.frame]
    client.force_login(nurse)
    page = client.get(visit.patient.get_absolute_url()).content.decode()
    assert f"{len(kept)} frames" in page
    player = client.get(visit.get_recording_url())
    assert player.status_code == 200
    frame_url = reverse("dashboard-frame", args=[kept[0].pk])
    assert frame_url in player.content.decode()
    image = client.get(frame_url)
    assert image["Content-Type"] == "image/jpeg"
    assert b"".join(image.streaming_content) == jpeg_of_a_face()


def test_an_expert_may_not_see_recordings(client, expert, visit):
    visit.patient.consent_to_recording = True
    visit.patient.save()
    kept = [o for o in stream_frames(visit, 2) if o.frame]
    client.force_login(expert)
    assert "Recordings" not in client.get(visit.patient.get_absolute_url()).content.decode()
    assert client.get(visit.get_recording_url()).status_code == 403
    assert client.get(reverse("dashboard-frame", args=[kept[0].pk])).status_code == 403


def test_the_patient_page_says_when_nothing_is_recorded_for_lack_of_consent(client, nurse, visit):
    client.force_login(nurse)
    page = client.get(visit.patient.get_absolute_url()).content.decode()
    assert "Nothing is recorded: the patient has not consented." in page
