"""The output surface: the engine's own values over two inputs, and a draft's difference."""

import math
import random

import pytest
from django.urls import reverse

from dashboard.workbench import drafts
from dashboard.workbench import spec as specs
from dashboard.workbench import surface as surfaces
from robot.knowledge.facts import DEFAULT_FACTS
from robot.models import RuleBaseVersion
from tests.browser import expect
from tests.test_workbench_live import SignedInExpert

pytestmark = pytest.mark.django_db


@pytest.fixture
def draft(baseline, expert):
    return drafts.start_draft(baseline, expert)


def test_the_surface_equals_the_engines_evaluation_at_grid_points(draft):
    grid = surfaces.Grid(output="nurse_call", x="emotion", y="head", held={"sound": 42.0})
    drawn = surfaces.surface(draft.spec, grid, DEFAULT_FACTS)
    engine = surfaces.engine_of(draft.spec)
    xs, ys = drawn["x"]["values"], drawn["y"]["values"]
    assert len(xs) == len(ys) == 101 and len(drawn["z"]) == 101
    assert (xs[0], xs[-1], ys[0], ys[-1]) == (-1.0, 1.0, 0.0, 60.0)
    picks = random.Random(7).sample([(i, j) for i in range(101) for j in range(101)], 60)
    for i, j in picks + [(0, 0), (100, 100), (50, 25)]:
        expected = engine.evaluate({"emotion": xs[i], "head": ys[j], "sound": 42.0})
        value = expected.outputs["nurse_call"]
        if math.isnan(value):
            assert drawn["z"][j][i] is None
        else:
            assert drawn["z"][j][i] == pytest.approx(value, abs=1e-6)
    assert drawn["held"] == {"sound": 42.0}
    assert drawn["threshold"] == DEFAULT_FACTS["call.on"]


def test_a_draft_minus_an_identical_version_is_zero_everywhere(draft, baseline):
    grid = surfaces.Grid(output="nurse_call", x="emotion", y="sound", held={"head": 30.0})
    same = surfaces.surface(draft.spec, grid, DEFAULT_FACTS, minus=draft.spec)
    assert {value for row in same["z"] for value in row} <= {0.0, None}
    assert same["difference"] and same["threshold"] is None


def test_the_difference_shows_where_a_changed_term_moves_the_call(draft, expert):
    before = specs.copy_spec(draft.spec)
    # "Looking down" now starts at 15 degrees instead of 5.
    draft = drafts.update_term(draft, "head", "low", "triangle", [15, 30, 45], expert)
    grid = surfaces.Grid(output="nurse_call", x="emotion", y="head", held={"sound": 60.0})
    moved = surfaces.surface(draft.spec, grid, DEFAULT_FACTS, minus=before)
    changed = [v for row in moved["z"] for v in row if v not in (None, 0.0) and abs(v) > 1e-9]
    assert changed, "the change must move the surface somewhere"
    heads = moved["y"]["values"]
    flat_rows = [j for j, head in enumerate(heads) if head <= 5.0 or head >= 45.0]
    # Where neither the old nor the new term reaches, nothing changed.
    assert all(abs(moved["z"][j][i] or 0.0) < 1e-9 for j in flat_rows for i in range(101))


def test_the_surface_endpoint_explains_a_bad_choice(client, expert, draft):
    client.force_login(expert)
    url = reverse("workbench-draft-surface", args=[draft.pk])
    response = client.get(url, {"output": "nurse_call", "x": "emotion", "y": "emotion"})
    assert response.status_code == 400
    assert response.json()["error"] == "choose two different inputs for the two axes"
    response = client.get(url, {"output": "mood", "x": "emotion", "y": "head"})
    assert response.json()["error"].startswith("unknown output 'mood'; choose one of")
    ok = client.get(url, {"output": "nurse_call", "x": "emotion", "y": "head", "minus": "active"})
    assert ok.status_code == 200 and ok.json()["difference"] is True


def test_a_nurse_cannot_draw_a_surface(client, nurse, draft):
    client.force_login(nurse)
    url = reverse("workbench-draft-surface", args=[draft.pk])
    assert client.get(url, {"output": "nurse_call", "x": "emotion", "y": "head"}).status_code == 403


def test_the_surface_can_subtract_any_version(client, expert, draft, baseline):
    other = RuleBaseVersion.objects.create(fcl=baseline.fcl, note="copy")
    client.force_login(expert)
    url = reverse("workbench-draft-surface", args=[draft.pk])
    params = {"output": "nurse_call", "x": "emotion", "y": "head", "minus": other.pk}
    zeros = client.get(url, params).json()["z"]
    assert {value for row in zeros for value in row} <= {0.0, None}
    params["minus"] = 999_999
    assert client.get(url, params).json()["error"] == "no rule-base version '999999' to subtract"


class ExpertLooksAtTheSurface(SignedInExpert):
    def test_the_surface_renders_and_redraws_when_a_held_input_moves(self):
        page = self.open_a_draft_of_the_baseline()
        heat = page.locator("#surface-map")
        expect(heat.locator(".main-svg").first).to_be_visible()
        expect(page.locator("#surface-3d .main-svg").first).to_be_visible()
        page.wait_for_function("Number(document.getElementById('surface-map').dataset.draws) >= 1")
        draws = int(heat.get_attribute("data-draws"))
        assert page.locator("#surface-x").input_value() == "emotion"
        assert page.locator("#surface-y").input_value() == "head"
        self.drag(page.get_by_label("surface sound"), 0.9)
        page.wait_for_function(
            f"Number(document.getElementById('surface-map').dataset.draws) > {draws}"
        )
        held = page.evaluate("JSON.parse(document.getElementById('surface-map').dataset.held)")
        assert held["sound"] > 70
        contour = page.evaluate("document.getElementById('surface-map').data.map((t) => t.type)")
        assert contour == ["heatmap", "contour"]
