"""An expert in Chromium: shapes a rule base, tries it, replays it, publishes and rolls back."""

import os
from concurrent.futures import ThreadPoolExecutor

import pytest
from django.conf import settings
from django.contrib.auth import get_user_model
from django.urls import reverse

from dashboard.models import AuditEntry, Draft
from dashboard.roles import EXPERT, assign_role
from dashboard.workbench import spec as specs

# Imported so that the test's worker thread knows the replay task.
from dashboard.workbench.tasks import replay_draft  # noqa: F401
from dashboard.workbench.weights import global_profile
from robot.models import RuleBaseVersion, Visit
from robot.pipeline import decide
from tests.browser import expect, start_chromium, stop_chromium
from tests.cognition import observe, stream
from tests.live import LiveServerTestCase, a_ward_with_a_robot_and_its_patient
from tests.workers import real_worker

PASSWORD = "rules-not-code"


class SignedInExpert(LiveServerTestCase):
    """An expert in Chromium with the baseline active; one test per class (tests/live.py)."""

    def setUp(self):
        os.environ["DJANGO_ALLOW_ASYNC_UNSAFE"] = "true"
        self.addCleanup(os.environ.pop, "DJANGO_ALLOW_ASYNC_UNSAFE", None)
        self.robot, _, self.patient = a_ward_with_a_robot_and_its_patient(7)
        self.expert = get_user_model().objects.create_user("erin", password=PASSWORD)
        assign_role(self.expert, EXPERT)
        self.before_the_browser()
        self.playwright, self.browser = start_chromium()
        self.addCleanup(stop_chromium, self.playwright, self.browser)
        self.page = self.browser.new_page()

    def before_the_browser(self):
        """Work that must run before Playwright starts its event loop in this thread."""

    def sign_in(self):
        page = self.page
        page.goto(self.live_server_url + reverse("login"))
        page.get_by_label("Username").fill("erin")
        page.get_by_label("Password").fill(PASSWORD)
        page.get_by_role("button", name="Sign in").click()
        return page

    def open_a_draft_of_the_baseline(self):
        page = self.sign_in()
        page.get_by_role("link", name="Workbench").click()
        page.get_by_role("button", name="Start a draft").click()
        expect(page.locator("#mf-plot .main-svg").first).to_be_visible()
        expect(page.locator("#sandbox-outputs tr")).to_have_count(3)
        return page

    def decide(self, observation):
        # Off Playwright's event loop, as a worker decides: it announces over the channel layer.
        with ThreadPoolExecutor(max_workers=1) as worker:
            return worker.submit(decide, observation.pk).result()

    def drag(self, slider, fraction: float):
        slider.scroll_into_view_if_needed()
        box = slider.bounding_box()
        y = box["y"] + box["height"] / 2
        self.page.mouse.move(box["x"] + box["width"] / 2, y)
        self.page.mouse.down()
        self.page.mouse.move(box["x"] + box["width"] * fraction, y, steps=8)
        self.page.mouse.up()


class ExpertTriesAChange(SignedInExpert):
    def test_dragging_a_slider_redraws_the_curve_and_the_sandbox_answers_live(self):
        page = self.open_a_draft_of_the_baseline()
        page.locator("#mf-variable").select_option("head")
        page.locator("#mf-term").select_option("low")
        curve = "document.getElementById('mf-plot').data.find(t => t.name === 'low').y.join()"
        before = page.evaluate(curve)
        redraws = int(page.locator("#mf-plot").get_attribute("data-redraws"))

        # head.low's peak b from 25° to about 15°: drawn while dragging, saved on release.
        self.drag(page.get_by_label("low b slider"), 0.25)
        expect(page.locator("#mf-message")).to_have_text("Saved head.low.")
        assert int(page.locator("#mf-plot").get_attribute("data-redraws")) > redraws + 2
        assert page.evaluate(curve) != before
        a, b, c = specs.variable(Draft.objects.get().spec, "head")[1]["terms"][1]["params"]
        assert (a, c) == (5, 45) and 13 < b < 17
        # The slider cannot push b past c: the triangle stays valid.
        self.drag(page.get_by_label("low b slider"), 0.95)
        a, b, c = specs.variable(Draft.objects.get().spec, "head")[1]["terms"][1]["params"]
        assert a <= b <= c

        nurse_call = page.locator('#sandbox-outputs tr[data-output="nurse_call"] .value')
        expect(nurse_call).not_to_have_text("")
        calm = nurse_call.inner_text()
        self.drag(page.get_by_label("sandbox emotion"), 0.0)
        expect(nurse_call).not_to_have_text(calm)
        expect(page.locator('#sandbox-rules tr[data-rule="1"] .strength')).to_contain_text("1.000")
        expect(page.locator('#sandbox-appraisal tr[data-behaviour="call"]')).to_contain_text("yes")


class ExpertNudgesATermByKeyboard(SignedInExpert):
    def test_a_run_of_arrow_presses_is_one_save_of_the_value_shown(self):
        page = self.open_a_draft_of_the_baseline()
        page.locator("#mf-variable").select_option("emotion")
        page.locator("#mf-term").select_option("negative")
        edits = AuditEntry.objects.filter(action="term.changed")
        slider = page.get_by_label("negative c slider")
        slider.focus()
        for _ in range(25):
            page.keyboard.press("ArrowRight")
        expect(page.locator("#mf-message")).to_have_text("Saved emotion.negative.")
        shown = page.get_by_label("negative c", exact=True).input_value()
        stored = specs.variable(Draft.objects.get().spec, "emotion")[1]["terms"][0]["params"]
        assert stored[2] == float(shown) == pytest.approx(-0.5)
        assert edits.count() == 1
        assert page.locator("#mf-params").get_attribute("data-saves") == "1"
        # Saved without losing the place: the slider keeps the keyboard focus.
        assert page.evaluate("document.activeElement.getAttribute('aria-label')") == (
            "negative c slider"
        )


class ExpertPublishesAndRollsBack(SignedInExpert):
    def test_a_saved_and_activated_version_makes_the_next_decision_and_rolls_back(self):
        baseline = RuleBaseVersion.objects.get(is_active=True)
        page = self.open_a_draft_of_the_baseline()
        # Rule 7 off, and a typo first: the parser's message reaches the line.
        page.get_by_label("Rule 7 in use").uncheck()
        rule = page.get_by_label("Rule 8", exact=True)
        rule.fill("IF head IS nromal THEN record IS yes")
        expect(page.locator("#rules li").nth(7)).to_contain_text(
            "Line 8, column 12: unknown term 'nromal' of variable 'head'. Valid: normal"
        )
        expect(page.get_by_role("button", name="Save the rules")).to_be_disabled()
        rule.fill("IF head IS normal THEN record IS yes")
        expect(page.get_by_role("button", name="Save the rules")).to_be_enabled()
        page.get_by_role("button", name="Save the rules").click()
        expect(page.locator("#rules-status")).to_have_text("saved")

        page.get_by_label("Note").fill("rule 7 off")
        page.get_by_label("Activate it now").check()
        page.get_by_role("button", name="Save the version").click()
        expect(page.locator(".message.success")).to_contain_text("and activated it")
        version = RuleBaseVersion.objects.get(is_active=True)
        assert version.note == "rule 7 off" and version.author == self.expert

        visit = Visit.objects.create(robot=self.robot, patient=self.patient)
        decision = self.decide(observe(visit, 0))
        assert decision.rule_base == version
        assert len(decision.rule_strengths) == 8

        page.get_by_role("button", name=f"Roll back to v{baseline.pk}").click()
        expect(page.locator(f"#version-{baseline.pk}")).to_contain_text("active")
        assert self.decide(observe(visit, 1)).rule_base == baseline


class ExpertReplaysTheRecordings(SignedInExpert):
    def before_the_browser(self):
        # A recorded visit: calm, then distressed for 10 s (the baseline called the nurses).
        visit = Visit.objects.create(robot=self.robot, patient=self.patient)
        stream(visit, 0, 4, face="calm")
        stream(visit, 4, 14, face="distressed")
        stream(visit, 14, 20, face="calm")
        if not settings.TASKS_IN_PROCESS:
            self.enterContext(real_worker(settings.CELERY_BROKER_URL, ["default"]))

    def test_a_changed_rule_replayed_on_the_recordings_shows_the_call_removed(self):
        page = self.open_a_draft_of_the_baseline()
        rule = page.get_by_label("Rule 1", exact=True)
        rule.fill("IF emotion IS negative THEN record IS yes, expression IS neutral")
        page.get_by_role("button", name="Save the rules").click()
        expect(page.locator("#rules-status")).to_have_text("saved")

        form = page.locator("#replay-title + form")
        form.get_by_label("Patient").select_option(str(self.patient.pk))
        form.get_by_label("From").fill("30 Nov 2026 00:00")
        form.get_by_label("to").fill("2 Dec 2026 00:00")
        form.get_by_role("button", name="Replay").click()
        expect(page.locator("#replay-state")).to_have_text(
            "done: 100 of 100 observations", timeout=15_000
        )
        summary = page.locator("#replay-summary")
        expect(summary).to_contain_text("Nurse calls: recorded → with the draft1 → 0")
        expect(page.locator("#replay-calls")).to_contain_text("removed: the call at")
        expect(page.locator("#replay-rows tbody tr").first).to_contain_text("call nurses")


class ExpertSharesTheWeights(SignedInExpert):
    def test_moving_one_weight_shares_the_rest_and_the_sum_stays_one(self):
        profile = global_profile()
        page = self.sign_in()
        page.goto(self.live_server_url + reverse("workbench-weight-profile", args=[profile.pk]))
        self.drag(page.get_by_label("W_FKBS (rules) slider"), 0.8)
        expect(page.locator("#weights-sum")).to_have_text("1.00")
        page.get_by_label("Reason").fill("trust the rules more")
        page.get_by_role("button", name="Save the weights").click()
        expect(page.locator(".message.success")).to_contain_text("Saved the weights")
        profile.refresh_from_db()
        assert 0.75 < profile.w_fkbs < 0.85
        # The other two keep their proportion (1:1) and all three sum to 1.
        assert profile.w_ea == pytest.approx(profile.w_p, abs=0.011)
        # Two decimals, as shown.
        assert [round(w, 2) for w in (profile.w_ea, profile.w_fkbs, profile.w_p)] == [
            profile.w_ea,
            profile.w_fkbs,
            profile.w_p,
        ]
        assert profile.w_ea + profile.w_fkbs + profile.w_p == pytest.approx(1, abs=1e-9)
        expect(page.locator("#weight-changes")).to_contain_text("trust the rules more")
