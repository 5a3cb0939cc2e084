"""A nurse in Chromium: the alarm of an unanswered call is there whenever she opens the ward,
comes back when the patient keeps calling after she acknowledged it, and says why in words."""

import os
import re
from concurrent.futures import ThreadPoolExecutor

from django.contrib.auth import get_user_model
from django.test import override_settings
from django.urls import reverse

from dashboard.models import Alert, WardMembership
from dashboard.roles import NURSE, assign_role
from robot.models import Visit
from tests.browser import expect, start_chromium, stop_chromium
from tests.cognition import stream
from tests.live import LiveServerTestCase, a_ward_with_a_robot_and_its_patient

PASSWORD = "a-nurse-on-the-night-shift"


class NurseOpensTheWard(LiveServerTestCase):
    """A nurse in Chromium and a patient whose robot has already called; one test per class."""

    def setUp(self):
        # Playwright's sync API runs an event loop here; the ORM calls stay synchronous.
        os.environ["DJANGO_ALLOW_ASYNC_UNSAFE"] = "true"
        self.addCleanup(os.environ.pop, "DJANGO_ALLOW_ASYNC_UNSAFE", None)
        self.robot, _, self.patient = a_ward_with_a_robot_and_its_patient(5)
        self.visit = Visit.objects.create(robot=self.robot, patient=self.patient)
        self.nurse = get_user_model().objects.create_user("nora", password=PASSWORD)
        assign_role(self.nurse, NURSE)
        WardMembership.objects.create(user=self.nurse, ward=self.patient.ward)
        self.playwright, self.browser = start_chromium()
        self.addCleanup(stop_chromium, self.playwright, self.browser)
        self.page = self.browser.new_page()

    def the_robot_calls(self, start: float = 0.0, seconds: float = 6.0, **reading):
        """The robot's decisions for the patient, a distressed face by default.

        On a thread of its own: the decisions announce themselves to the ward, which a thread
        running Playwright's event loop may not do."""
        reading = {"face": "distressed"} | reading
        with ThreadPoolExecutor(max_workers=1) as thread:
            stop = start + seconds
            decided = thread.submit(stream, self.visit, start, stop, **reading).result()
        return decided

    def open_the_ward(self):
        page = self.page
        page.goto(self.live_server_url + reverse("login"))
        page.get_by_label("Username").fill("nora")
        page.get_by_label("Password").fill(PASSWORD)
        page.get_by_role("button", name="Sign in").click()
        page.goto(self.live_server_url + reverse("dashboard-ward", args=[self.robot.ward_id]))
        return page


class TheAlarmIsThereWhenTheWardOpens(NurseOpensTheWard):
    def test_a_ward_opened_after_the_call_shows_the_alarm_marks_the_tab_and_sounds(self):
        self.the_robot_calls()
        page = self.open_the_ward()
        banner = page.locator("#banner")
        expect(banner).to_be_visible()
        expect(banner).to_contain_text(f"Call from {self.patient.full_name}, room 5")
        expect(banner).to_contain_text("!!! High priority")
        expect(page).to_have_title(re.compile(r"^ALARM \(1\) · Ward 5"))
        # Sound needs one click (the browser's autoplay rules); the choice is remembered.
        alarms = page.locator("[data-alarms]")
        expect(alarms).to_have_attribute("data-sound", "off")
        page.get_by_role("button", name="Alarm sound is off: turn it on").click()
        expect(alarms).to_have_attribute("data-sound", "on")
        expect(alarms).to_have_attribute("data-pattern", "high")
        page.reload()
        expect(page.locator("[data-alarm-sound]")).to_have_attribute("aria-pressed", "true")
        expect(banner).to_be_visible()


@override_settings(TASKS_IN_PROCESS=True, ALERT_REALERT_AFTER_S=2)
class TheAlarmComesBackWhileThePatientKeepsCalling(NurseOpensTheWard):
    def test_acknowledged_then_still_calling_the_alarm_is_announced_again(self):
        self.the_robot_calls()
        page = self.open_the_ward()
        banner = page.locator("#banner")
        expect(banner).to_be_visible()
        page.locator("#alerts").get_by_role("button", name="Acknowledge").click()
        expect(page.locator("#alerts")).to_contain_text("acknowledged by nora")
        expect(banner).to_be_hidden()
        expect(page).to_have_title(re.compile(r"^Ward 5"))
        assert Alert.objects.get().state == "acknowledged"

        # The patient is still distressed: the robot keeps calling past the re-alert time,
        # and the server's own sweep (in process) announces the alert again.
        still = self.the_robot_calls(start=6)
        assert "call_nurses" in still[-1].actions
        expect(banner).to_be_visible(timeout=20_000)
        expect(banner).to_contain_text("Re-alert: still calling after it was acknowledged")
        expect(page).to_have_title(re.compile(r"^ALARM \(1\)"))
        expect(page.locator("#alerts")).to_contain_text("re-alerted: still calling 2 s after")
        assert Alert.objects.get().realerts == 1


class TheAlarmSaysWhyInWords(NurseOpensTheWard):
    def test_the_nurse_reads_why_the_robot_called_in_plain_words(self):
        self.the_robot_calls(seconds=16, face="calm", sound=36, head=26)
        page = self.open_the_ward()
        why = Alert.objects.get().reason
        assert re.fullmatch(r"Quiet and looking down for \d+ s \(voice 36 dB, head 26° down\)", why)
        banner = page.locator("#banner")
        expect(banner).to_contain_text(f"Call from {self.patient.full_name}, room 5: {why}")
        expect(banner).to_contain_text("!! Medium priority")
        expect(banner.locator(".alarm-medium")).to_have_count(1)
        expect(page.locator("#alerts [data-field=reason]")).to_have_text(why)
