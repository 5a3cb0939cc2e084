"""A moment of the emotion timeline shows what the robot saw then; a recording moves a cursor
along the visit's curve."""

import datetime
import os

import pytest
from django.contrib.auth import get_user_model
from django.core.files.base import ContentFile
from django.urls import reverse
from django.utils import timezone

from dashboard.models import WardMembership
from dashboard.roles import NURSE, assign_role
from robot.cognition.explain import explain
from robot.models import Observation, Visit, Ward
from robot.pipeline import decide
from robot.tooling.simulator import FaceCamera
from tests.browser import expect, start_chromium, stop_chromium
from tests.cognition import FACES
from tests.live import LiveServerTestCase, a_ward_with_a_robot_and_its_patient

PASSWORD = "a-nurse-on-the-early-shift"


def recorded_visit(visit, start: datetime.datetime, frames: int = 10, every_s: float = 1.0):
    """Observations of ``visit`` with a JPEG each, decided one by one; their ids in order."""
    jpeg = FaceCamera().jpeg(80)
    ids = []
    for n in range(frames):
        face = "distressed" if n >= frames // 2 else "calm"
        observation = Observation.objects.create(
            robot=visit.robot,
            visit=visit,
            seq=n + 1,
            ts=start + datetime.timedelta(seconds=n * every_s),
            sound_db=60.0,
            head_pitch=0.0,
            emotions={"face": {"probabilities": FACES[face], "confidence": 0.9}},
        )
        decide(observation.pk)
        # Kept as a consenting patient's recording keeps it.
        observation.frame.save(f"frame-{n}.jpg", ContentFile(jpeg))
        ids.append(observation.pk)
    return ids


START = datetime.datetime(2026, 12, 1, 9, 0, tzinfo=datetime.UTC)


@pytest.fixture
def frames(visit):
    return recorded_visit(visit, START)


def _moment(client, patient, at: str):
    return client.get(reverse("dashboard-moment", args=[patient.pk]), {"at": at})


@pytest.mark.django_db
def test_a_moment_shows_the_nearest_frame_and_the_decision_made_from_it(
    client, nurse, visit, frames
):
    client.force_login(nurse)
    moment = _moment(client, visit.patient, "2026-12-01T09:00:03.400Z").json()
    assert moment["observation"] == frames[3]
    assert moment["frame"] == reverse("dashboard-frame", args=[frames[3]])
    assert moment["recording"].endswith(f"?at={frames[3]}")
    assert moment["decision"]["explanation"] == explain(
        Observation.objects.get(pk=frames[3]).decision
    )
    later = _moment(client, visit.patient, "2026-12-01T09:00:08.6Z").json()
    assert later["observation"] == frames[9] and later["decision"]["call"] is not None


@pytest.mark.django_db
def test_a_moment_without_a_recording_says_so(client, nurse, visit, frames):
    client.force_login(nurse)
    moment = _moment(client, visit.patient, "2026-12-01T10:00:00Z").json()
    assert moment["frame"] is None
    assert moment["message"] == "No frame was recorded within 5 s of this moment."
    response = _moment(client, visit.patient, "yesterday")
    assert response.status_code == 400
    assert response.json()["error"].startswith("at must be a date and time")


@pytest.mark.django_db
def test_only_people_who_may_see_recordings_of_the_ward_get_moments(client, expert, visit, frames):
    client.force_login(expert)
    assert _moment(client, visit.patient, "2026-12-01T09:00:03Z").status_code == 403
    ward = Ward.objects.create(name="Ward 9")
    outsider = get_user_model().objects.create_user("olga")
    assign_role(outsider, NURSE)
    WardMembership.objects.create(user=outsider, ward=ward)
    client.force_login(outsider)
    assert _moment(client, visit.patient, "2026-12-01T09:00:03Z").status_code == 404


@pytest.mark.django_db
def test_the_recording_page_carries_each_frames_valence_and_observation(
    client, nurse, visit, frames
):
    client.force_login(nurse)
    page = client.get(reverse("dashboard-recording", args=[visit.patient_id, visit.pk]))
    played = page.context["frames"]
    assert [frame["observation"] for frame in played] == frames
    assert all(frame["valence"] is not None for frame in played)


class NurseClickingTheTimeline(LiveServerTestCase):
    """One live test per class (tests/live.py)."""

    def setUp(self):
        os.environ["DJANGO_ALLOW_ASYNC_UNSAFE"] = "true"
        self.addCleanup(os.environ.pop, "DJANGO_ALLOW_ASYNC_UNSAFE", None)
        self.robot, _, self.patient = a_ward_with_a_robot_and_its_patient(
            6, consent_to_recording=True
        )
        self.nurse = get_user_model().objects.create_user("nell", password=PASSWORD)
        assign_role(self.nurse, NURSE)
        WardMembership.objects.create(user=self.nurse, ward=self.patient.ward)
        visit = Visit.objects.create(robot=self.robot, patient=self.patient)
        start = timezone.now().replace(microsecond=0) - datetime.timedelta(minutes=2)
        self.frames = recorded_visit(visit, start, frames=10, every_s=5.0)
        self.playwright, self.browser = start_chromium()
        self.addCleanup(stop_chromium, self.playwright, self.browser)
        self.page = self.browser.new_page()

    def test_a_click_on_the_timeline_shows_the_matching_frame_and_plays_from_there(self):
        page = self.page
        page.goto(self.live_server_url + reverse("login"))
        page.get_by_label("Username").fill("nell")
        page.get_by_label("Password").fill(PASSWORD)
        page.get_by_role("button", name="Sign in").click()
        page.goto(self.live_server_url + self.patient.get_absolute_url())
        page.wait_for_function("document.getElementById('timeline').dataset.points === '10'")
        page.locator("#timeline").scroll_into_view_if_needed()
        # Where plotly drew the valence point of the seventh frame, in viewport pixels.
        x, y = page.evaluate(
            """() => {
              const box = document.getElementById('timeline');
              const layout = box._fullLayout, trace = box.data[0], n = 6;
              const rect = box.querySelector('.nsewdrag').getBoundingClientRect();
              return [
                rect.left + layout.xaxis.d2p(trace.x[n]),
                rect.top + layout.yaxis.d2p(trace.y[n]),
              ];
            }"""
        )
        page.mouse.move(x, y)
        page.mouse.click(x, y)
        frame = page.locator('#moment [data-field="frame"]')
        expect(frame).to_have_attribute("data-observation", str(self.frames[6]), timeout=10_000)
        expect(page.locator('#moment [data-field="caption"]')).to_contain_text("Decided:")
        # The recorded JPEG itself was served and decoded (640 × 480).
        page.wait_for_function(
            "document.querySelector('#moment img').naturalWidth === 640", timeout=5_000
        )

        page.locator('#moment [data-field="recording"]').click()
        player = page.locator("#frame")
        expect(player).to_have_attribute("data-observation", str(self.frames[6]))
        curve = page.locator("#recording-timeline")
        expect(curve).to_have_attribute("data-cursor", str(self.frames[6]))
        page.get_by_role("button", name="Play").click()
        expect(curve).to_have_attribute("data-cursor", str(self.frames[7]), timeout=5_000)
