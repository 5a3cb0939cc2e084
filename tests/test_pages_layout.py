"""The pages nurses and experts live in, in Chromium on a phone and on a wall screen.

Each test takes screenshots (in its pytest tmp folder) and checks layout facts: nothing
spills out of its panel or off the side of the screen, the patient who needs a nurse comes
first, the sparkline has points, the timeline comes before the decisions.
"""

import os
import re

import pytest
from django.urls import reverse

from dashboard.models import Alert
from tests.browser import (
    expect,
    overflowing,
    page_overflows_sideways,
    start_chromium,
    stop_chromium,
)
from tests.live import LiveServerTestCase
from tests.pages import a_nurse, a_ward_in_three_states, an_expert, sign_in

PHONE = {"width": 390, "height": 844}
WALL = {"width": 1920, "height": 1080}
VIEWPORTS = {"phone": PHONE, "wall": WALL}


class InChromium(LiveServerTestCase):
    """Chromium and a ward in three states; one test per class (tests/live.py)."""

    @pytest.fixture(autouse=True)
    def _screenshots(self, tmp_path):
        self.shots = tmp_path

    def setUp(self):
        os.environ["DJANGO_ALLOW_ASYNC_UNSAFE"] = "true"
        self.addCleanup(os.environ.pop, "DJANGO_ALLOW_ASYNC_UNSAFE", None)
        self.ward, self.patients = a_ward_in_three_states()
        self.people()
        self.playwright, self.browser = start_chromium()
        self.addCleanup(stop_chromium, self.playwright, self.browser)

    def people(self):
        self.nurse = a_nurse(self.ward)

    def open(self, viewport, username: str, path: str):
        context = self.browser.new_context(viewport=viewport)
        self.addCleanup(context.close)
        page = context.new_page()
        sign_in(page, self.live_server_url, username)
        page.goto(self.live_server_url + path)
        return page

    def shoot(self, page, name: str) -> None:
        page.screenshot(path=self.shots / f"{name}.png", full_page=True)
        assert (self.shots / f"{name}.png").stat().st_size > 0


def box(page, selector: str) -> dict:
    return page.locator(selector).first.bounding_box()


class TheWardBoard(InChromium):
    def test_it_puts_the_unanswered_call_first_and_fits_a_phone_and_a_wall_screen(self):
        order = [self.patients[key].pk for key in ("alert", "distressed", "calm")]
        for name, viewport in VIEWPORTS.items():
            page = self.open(viewport, "nell", reverse("dashboard-ward", args=[self.ward.pk]))
            expect(page.locator("#live")).to_have_text("live")
            tiles = page.locator("#board > li.tile")
            expect(tiles).to_have_count(3)

            shown = [int(pk) for pk in tiles.evaluate_all("ts => ts.map(t => t.dataset.patient)")]
            assert shown == order, name
            first = tiles.first
            expect(first.locator('[data-field="need"]')).to_contain_text("Call unanswered")
            expect(first.locator('[data-field="mood"]')).to_have_text("distressed")
            expect(tiles.nth(1).locator('[data-field="mood"]')).to_have_text("distressed")
            expect(tiles.nth(2).locator('[data-field="mood"]')).to_have_text("calm")
            for tile in (tiles.nth(0), tiles.nth(1), tiles.nth(2)):
                spark = tile.locator("svg.spark")
                assert int(spark.get_attribute("data-points")) > 1
                assert len(spark.locator("polyline").get_attribute("points").split()) > 1
                expect(tile).to_contain_text("online")
                expect(tile).to_contain_text("battery 82 %")
            expect(first.locator('[data-field="last-call"] time[data-ago]')).to_have_text(
                re.compile(r"^(just now|\d+ s ago)$")
            )

            assert not page_overflows_sideways(page), name
            assert overflowing(page, "#board > li.tile", "#board") == [], name
            assert overflowing(page, ".tile *", ".tile") == [], name
            assert overflowing(page, ".alerts li.alert *", "li.alert") == [], name
            if name == "phone":
                # One column: each tile takes the width of the board.
                tile = box(page, "#board > li.tile")
                assert tile["width"] > box(page, "#board")["width"] - 2
            else:
                # All three side by side, above the fold.
                tops = tiles.evaluate_all("ts => ts.map(t => t.getBoundingClientRect().top)")
                assert len(set(round(t) for t in tops)) == 1
                assert tiles.last.bounding_box()["y"] < viewport["height"]
            self.shoot(page, f"ward-board-{name}")

        # Wall screen: large type, the page's extras out of the way; the tiles still fit.
        page = self.open(WALL, "nell", reverse("dashboard-ward", args=[self.ward.pk]))
        before = box(page, "#board > li.tile .state")["height"]
        page.get_by_role("button", name="Wall screen").click()
        expect(page.locator("body")).to_have_class("board-page wall")
        expect(page.locator("header.top")).to_be_hidden()
        assert box(page, "#board > li.tile .state")["height"] > before * 1.3
        assert overflowing(page, ".tile *", ".tile") == []
        assert not page_overflows_sideways(page)
        self.shoot(page, "ward-board-wall-screen")


class TheBoardByKeyboard(InChromium):
    def test_a_nurse_acknowledges_by_keyboard_and_the_button_goes(self):
        page = self.open(WALL, "nell", reverse("dashboard-ward", args=[self.ward.pk]))
        expect(page.locator("#live")).to_have_text("live")
        acknowledge = page.get_by_role("button", name="Acknowledge")
        expect(acknowledge).to_be_visible()
        for _ in range(60):
            page.keyboard.press("Tab")
            if page.evaluate("document.activeElement.textContent.trim() === 'Acknowledge'"):
                break
        else:
            pytest.fail("Tab never reached the Acknowledge button")
        page.keyboard.press("Enter")
        expect(page.locator("#alerts")).to_contain_text("acknowledged")
        assert Alert.objects.get().state == "acknowledged"
        # Acknowledged: the button is gone (hidden, whatever the list's CSS), the rest stays.
        expect(page.get_by_role("button", name="Acknowledge")).to_be_hidden()
        expect(page.get_by_role("button", name="Resolve: needed")).to_be_visible()
        page.reload()
        expect(page.get_by_role("button", name="Acknowledge")).to_be_hidden()
        # The tiles' links and buttons are reached by Tab, in the board's order.
        names = []
        for _ in range(80):
            page.keyboard.press("Tab")
            label = page.evaluate(
                "document.activeElement.closest('#board') ? document.activeElement.textContent : ''"
            )
            if label and label not in names:
                names.append(label.strip())
        in_order = page.locator("#board > li.tile h3 a").all_inner_texts()
        assert [name for name in names if not name.startswith("Report")] == in_order
        assert any(name.startswith("Report a missed call") for name in names)


class ThePatientPage(InChromium):
    def test_it_starts_with_the_state_and_the_timeline_and_folds_the_profile(self):
        patient = self.patients["alert"]
        for name, viewport in VIEWPORTS.items():
            page = self.open(viewport, "nell", patient.get_absolute_url())
            expect(page.locator("#timeline .main-svg").first).to_be_visible()
            expect(page.locator("#live")).to_have_text("live")
            now, timeline = box(page, "#now"), box(page, "#timeline")
            episodes, profile = box(page, "#episodes"), box(page, "#profile")
            assert now["y"] < timeline["y"] < episodes["y"] < profile["y"], name
            # The timeline starts above the fold, on a phone too.
            assert timeline["y"] < viewport["height"], name
            expect(page.locator("#now")).to_contain_text("distressed")
            expect(page.locator("#now")).to_contain_text("Call unanswered")
            expect(page.locator("#profile")).not_to_have_attribute("open", "")
            expect(page.locator("#profile dl")).to_be_hidden()
            # Thirty decisions that read the same are an episode or two, not thirty rows.
            rows = page.locator("#episodes > li")
            assert 1 <= rows.count() <= 4
            expect(rows.first).to_contain_text("frames")
            assert not page_overflows_sideways(page), name
            assert overflowing(page, "#timeline .main-svg", "main") == [], name
            assert overflowing(page, "#now > *", "#now") == [], name
            self.shoot(page, f"patient-{name}")
        page.locator("#profile summary").click()
        expect(page.locator("#profile dl")).to_be_visible()
        expect(page.locator("#profile")).to_contain_text(patient.hospital_id)


class TheWorkbench(InChromium):
    def people(self):
        self.expert = an_expert()

    def test_its_panels_hold_their_plots_and_the_replay_has_its_window(self):
        for name, viewport in VIEWPORTS.items():
            page = self.open(viewport, "esme", reverse("workbench-home"))
            page.get_by_role("button", name="Start a draft").click()
            expect(page.locator("#mf-plot .main-svg").first).to_be_visible()
            expect(page.locator("#surface-map .main-svg").first).to_be_visible(timeout=20_000)
            expect(page.locator("#surface-3d .main-svg").first).to_be_visible(timeout=20_000)
            # Measured once every plot has drawn and settled (plotly redraws to its box).
            page.wait_for_function(
                "Number(document.getElementById('surface-map').dataset.draws) >= 1"
            )
            page.wait_for_load_state("networkidle")
            page.wait_for_timeout(1000)
            # Measured before the screenshot: a full-page shot resizes the window, and plotly
            # redraws to the new size.
            assert not page_overflows_sideways(page), name
            for plot in ("#surface-3d", "#surface-map", "#mf-plot", "#sandbox-plot"):
                for part in ("svg.main-svg", "canvas"):
                    assert overflowing(page, f"{plot} {part}", ".plot") == [], (name, plot)
                    assert overflowing(page, f"{plot} {part}", ".panel") == [], (name, plot)
            assert overflowing(page, ".panel > *", ".panel") == [], name
            # Nothing of the surface reaches the Replay heading below it.
            lowest = page.evaluate(
                "Math.max(...[...document.querySelectorAll('#surface-title ~ * svg, "
                "#surface-title ~ * canvas')].map(e => e.getBoundingClientRect().bottom))"
            )
            assert lowest < box(page, "#replay-title")["y"], name
            self.shoot(page, f"workbench-{name}")
            # The replay window is the last day unless the expert says otherwise.
            form = page.locator("#replay-title + form")
            assert form.get_by_label("From").input_value()
            assert form.get_by_label("to").input_value()

        # An empty window is refused beside the fields, not by a browser bubble alone.
        form.get_by_label("Patient").select_option(str(self.patients["calm"].pk))
        form.get_by_label("From").fill("")
        form.get_by_role("button", name="Replay").click()
        panel = page.locator("#replay-panel")
        expect(panel.locator(".field-error")).to_have_text(
            "Give the start of the window, a date and a time."
        )
        expect(panel.get_by_label("Patient")).to_have_value(str(self.patients["calm"].pk))
