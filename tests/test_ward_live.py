"""A nurse watching the ward sees the robot's call arrive live and answers it (Chromium)."""

import asyncio
import math
import os
import re
import threading

from django.conf import settings
from django.contrib.auth import get_user_model
from django.urls import reverse

from dashboard.models import Alert, WardMembership
from dashboard.roles import NURSE, assign_role
from robot.tooling.scenarios import CALM, DISTRESSED, Phase, Scenario
from robot.tooling.simulator import SimulatedRobot
from tests.browser import expect, start_chromium, stop_chromium
from tests.live import LiveServerTestCase, a_ward_with_a_robot_and_its_patient
from tests.workers import real_worker

PASSWORD = "a-nurse-on-the-night-shift"
CALM_THEN_DISTRESSED = Scenario(
    "test", "calm for 2 s, then distressed", (Phase(2, CALM), Phase(math.inf, DISTRESSED))
)


class SignedInNurse(LiveServerTestCase):
    """A nurse in Chromium, a robot ready to stream; one test per class (tests/live.py)."""

    def setUp(self):
        # Playwright's sync API runs an event loop here; the ORM calls stay synchronous.
        os.environ["DJANGO_ALLOW_ASYNC_UNSAFE"] = "true"
        self.addCleanup(os.environ.pop, "DJANGO_ALLOW_ASYNC_UNSAFE", None)
        self.robot, self.token, self.patient = a_ward_with_a_robot_and_its_patient(5)
        self.nurse = get_user_model().objects.create_user("nora", password=PASSWORD)
        assign_role(self.nurse, NURSE)
        WardMembership.objects.create(user=self.nurse, ward=self.patient.ward)
        if not settings.TASKS_IN_PROCESS:
            self.enterContext(real_worker(settings.CELERY_BROKER_URL, ["perception", "default"]))
        self.playwright, self.browser = start_chromium()
        self.addCleanup(stop_chromium, self.playwright, self.browser)
        self.page = self.browser.new_page()

    def stream_in_the_background(self, seconds: float) -> threading.Thread:
        robot = SimulatedRobot(
            f"{self.live_server_ws_url}/ws/robot/",
            self.robot.serial,
            self.token,
            self.patient.hospital_id,
            CALM_THEN_DISTRESSED,
            fps=5,
            say=lambda line: None,
        )
        thread = threading.Thread(target=asyncio.run, args=(robot.run(seconds),), daemon=True)
        thread.start()
        self.addCleanup(thread.join, 15)
        return thread

    def sign_in(self):
        self.page.goto(self.live_server_url + reverse("login"))
        self.page.get_by_label("Username").fill("nora")
        self.page.get_by_label("Password").fill(PASSWORD)
        self.page.get_by_role("button", name="Sign in").click()
        return self.page


class NurseOnTheWard(SignedInNurse):
    def test_the_call_appears_without_reload_and_the_nurse_acknowledges_it(self):
        page = self.sign_in()
        page.goto(self.live_server_url + reverse("dashboard-ward", args=[self.robot.ward_id]))
        expect(page.locator("#live")).to_have_text("live")
        expect(page.locator("#alerts")).to_contain_text("No open alerts.")

        self.stream_in_the_background(8)
        banner = page.locator("#banner")
        expect(banner).to_be_visible(timeout=15_000)
        expect(banner).to_contain_text(f"Call from {self.patient.full_name}, room 5")
        tile = page.locator(f"#patient-{self.patient.pk}")
        expect(tile.locator('[data-field="mood"]')).to_have_text("distressed")
        expect(tile.locator('[data-field="need"]')).to_contain_text("Call unanswered since")
        # The sparkline grows from the socket's decisions, one point per five seconds.
        spark = tile.locator("svg.spark")
        page.wait_for_function(
            f"Number(document.querySelector('#patient-{self.patient.pk} svg.spark')"
            ".dataset.points) >= 2",
            timeout=15_000,
        )
        assert len(spark.locator("polyline").get_attribute("points").split()) >= 2

        page.get_by_role("button", name="Acknowledge").click()
        expect(page.locator("#alerts")).to_contain_text("acknowledged")
        alert = Alert.objects.get()
        assert (alert.state, alert.acknowledged_by) == ("acknowledged", self.nurse)
        assert alert.priority == "high"
        # Answered: its Acknowledge button goes, live, and the tile says so.
        expect(page.get_by_role("button", name="Acknowledge")).to_be_hidden()
        expect(tile.locator('[data-field="need"]')).to_contain_text("Call acknowledged")
        # Server-rendered and live times read alike: 24-hour, never AM/PM or 12/16/2026.
        text = page.locator("main").inner_text()
        assert not re.search(r"\b(AM|PM)\b|\d+/\d+/\d{4}", text), text


class NurseWatchingAPatient(SignedInNurse):
    def test_the_timeline_shows_new_points_as_the_robot_streams(self):
        page = self.sign_in()
        page.goto(self.live_server_url + self.patient.get_absolute_url())
        expect(page.locator("#live")).to_have_text("live")
        timeline = page.locator("#timeline")
        expect(timeline).to_have_attribute("data-points", "0")
        expect(timeline.locator(".main-svg").first).to_be_visible()

        # The ward's pages get two timeline points a second of a steady visit.
        self.stream_in_the_background(7)
        page.wait_for_function(
            "Number(document.getElementById('timeline').dataset.points) >= 10", timeout=15_000
        )
        drawn = page.evaluate("document.getElementById('timeline').data[0].x.length")
        assert drawn >= 10
