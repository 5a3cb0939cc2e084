"""Experts judge perception model versions by their scores and choose the one robots use."""

import json
import os
import re

import pytest
import torch
from django.contrib.auth import get_user_model
from django.test import Client
from django.urls import reverse

from dashboard.roles import EXPERT, assign_role, sync_roles
from robot.models import PerceptionModel
from robot.perception import voice
from robot.perception.registry import active_speech_model, dump_network, register
from robot.tooling.training import Evaluation
from tests.browser import expect, start_chromium, stop_chromium
from tests.live import LiveServerTestCase

pytestmark = pytest.mark.django_db

RESEARCH_COLUMNS = ["Ang", "Hap", "Sad", "Surp", "Disg", "Fear"]


def speech_version(note: str = "", activate: bool = False, evaluated: bool = True):
    """A real (untrained-weights) speech network, stored with the scores of a held-out set."""
    classes = ("happiness", "sadness")
    contents = dump_network(
        voice.SpeechModel.network_for(len(classes)),
        "prosody_mlp",
        classes,
        feature_mean=torch.zeros(len(voice.FEATURES)),
        feature_scale=torch.ones(len(voice.FEATURES)),
    )
    truth = ["happiness"] * 4 + ["sadness"] * 4
    guess = ["happiness", "happiness", "happiness", "sadness", "sadness", "sadness", "sadness"]
    guess.append("fear")
    scores = Evaluation.of(truth, guess, ("anger", *classes, "surprise", "disgust", "fear"))
    metadata = {
        "training_data": {
            "folder": "/data/voices",
            "examples": {"happiness": 20, "sadness": 20},
            "train": 32,
            "held_out": 8,
        },
        "settings": {"epochs": 150, "learning_rate": 0.01},
        "losses": [0.7, 0.2],
        "metrics": scores.as_dict() if evaluated else {},
    }
    return register("speech", contents, "prosody_mlp", classes, metadata, activate, note)


def heatmaps_of(response) -> list[dict]:
    found = re.search(
        rb'<script id="heatmaps" type="application/json">(.*?)</script>', response.content
    )
    return json.loads(found.group(1))


def test_an_expert_sees_every_version_per_modality_with_its_data_and_scores(client, expert):
    first = speech_version(note="first voices", activate=True)
    speech_version(note="more voices", evaluated=False)
    client.force_login(expert)
    response = client.get(reverse("dashboard-models"))
    assert response.status_code == 200
    page = response.content.decode()
    speech = page[page.index('id="modality-speech"') : page.index('id="modality-gesture"')]
    assert "v1" in speech and "v2" in speech
    assert "prosody_mlp" in speech and "happiness, sadness" in speech
    assert "happiness 20, sadness 20" in speech and "32 trained on, 8 held out" in speech
    assert f"{first.metadata['metrics']['accuracy']:.1f}%" in speech
    assert "<strong>active</strong>" in speech
    assert speech.count("Activate</button>") == 1
    # Faces with no trained version say what reads them instead.
    face = page[page.index('id="modality-face"') : page.index('id="modality-speech"')]
    assert "No version trained yet: the shipped mini-Xception" in face
    assert f'<a href="{reverse("dashboard-models")}">Model quality</a>' in page


def test_the_heatmap_shows_the_stored_evaluation_in_the_research_layout(client, expert):
    model = speech_version()
    stored = model.metadata["metrics"]
    client.force_login(expert)
    response = client.get(reverse("dashboard-model", args=[model.pk]))
    assert response.status_code == 200
    (matrix,) = heatmaps_of(response)
    assert matrix["x"] == RESEARCH_COLUMNS and matrix["y"] == RESEARCH_COLUMNS
    assert matrix["counts"] == stored["counts"]
    for index, row in enumerate(matrix["z"]):
        if sum(stored["counts"][index]):
            assert row == stored["confusion_percent"][index]
        else:
            # A class without examples is left blank, not shown as 0% right.
            assert row == [None] * 6
    assert matrix["z"][1] == [0.0, 75.0, 25.0, 0.0, 0.0, 0.0]
    assert matrix["z"][2] == [0.0, 0.0, 75.0, 0.0, 0.0, 25.0]
    page = response.content.decode()
    assert "Overall accuracy <strong>75.0%</strong>" in page
    assert f"macro-F1 <strong>{stored['macro_f1']:.3f}</strong>" in page
    assert "<tr><td>Hap</td><td>75.0%</td>" in page
    assert "vendor/plotly.min.js" in page and "dashboard/models.js" in page


def test_each_later_evaluation_gets_its_own_heatmap(client, expert):
    model = speech_version()
    later = Evaluation.of(["sadness", "sadness"], ["sadness", "sadness"], ("happiness", "sadness"))
    model.metadata["evaluations"] = [
        {"data": "/data/ward-3", "at": "2026-12-01", **later.as_dict()}
    ]
    model.save(update_fields=["metadata"])
    client.force_login(expert)
    response = client.get(reverse("dashboard-model", args=[model.pk]))
    held_out, ward = heatmaps_of(response)
    assert ward["z"] == [[None, None], [0.0, 100.0]]
    assert "On /data/ward-3, 2026-12-01." in response.content.decode()


def test_an_expert_activates_a_version_and_the_workers_follow(client, expert):
    old = speech_version(activate=True)
    new = speech_version()
    assert active_speech_model().version == "speech-v1"
    client.force_login(expert)
    response = client.post(reverse("dashboard-model-activate", args=[new.pk]))
    assert response.status_code == 302 and response["Location"] == reverse("dashboard-models")
    old.refresh_from_db()
    new.refresh_from_db()
    assert new.is_active and not old.is_active
    assert active_speech_model().version == "speech-v2"
    page = client.get(response["Location"]).content.decode()
    assert "Speech emotion model v2 is active" in page


def test_a_nurse_can_neither_see_the_page_nor_activate_a_version(client, nurse):
    old = speech_version(activate=True)
    new = speech_version()
    client.force_login(nurse)
    assert client.get(reverse("dashboard-models")).status_code == 403
    assert client.get(reverse("dashboard-model", args=[new.pk])).status_code == 403
    assert client.post(reverse("dashboard-model-activate", args=[new.pk])).status_code == 403
    assert PerceptionModel.objects.get(is_active=True) == old
    assert "Model quality" not in client.get(reverse("dashboard-wards")).content.decode()


def test_activation_needs_a_post_with_the_forms_csrf_token(expert):
    model = speech_version()
    browser = Client(enforce_csrf_checks=True)
    browser.force_login(expert)
    url = reverse("dashboard-model-activate", args=[model.pk])
    assert browser.get(url).status_code == 405
    assert browser.post(url).status_code == 403
    model.refresh_from_db()
    assert not model.is_active
    page = browser.get(reverse("dashboard-models")).content.decode()
    token = re.search(r'name="csrfmiddlewaretoken" value="([^"]+)"', page).group(1)
    assert browser.post(url, {"csrfmiddlewaretoken": token}).status_code == 302
    model.refresh_from_db()
    assert model.is_active


def test_an_admin_may_activate_too_and_anonymous_visitors_sign_in_first(client, admin):
    model = speech_version()
    url = reverse("dashboard-models")
    assert client.get(url)["Location"] == f"{reverse('login')}?next={url}"
    client.force_login(admin)
    assert client.post(reverse("dashboard-model-activate", args=[model.pk])).status_code == 302
    model.refresh_from_db()
    assert model.is_active


def test_notes_and_data_folders_are_shown_as_text_not_markup(client, expert):
    model = speech_version(note="<script>alert('v1')</script>")
    model.metadata["training_data"]["folder"] = "<img src=x onerror=alert(1)>"
    model.metadata["evaluations"] = [
        {
            "data": "<b>ward</b>",
            "at": "",
            **Evaluation.of(["happiness"], ["happiness"], ("happiness", "sadness")).as_dict(),
        }
    ]
    model.save(update_fields=["metadata"])
    client.force_login(expert)
    for url in (reverse("dashboard-models"), reverse("dashboard-model", args=[model.pk])):
        page = client.get(url).content.decode()
        assert "<script>alert" not in page and "<b>ward</b>" not in page
        assert "<img src=x" not in page
    assert "&lt;script&gt;alert" in client.get(reverse("dashboard-models")).content.decode()


class ExpertReadingTheHeatmap(LiveServerTestCase):
    """One live test per class (tests/live.py)."""

    def setUp(self):
        os.environ["DJANGO_ALLOW_ASYNC_UNSAFE"] = "true"
        self.addCleanup(os.environ.pop, "DJANGO_ALLOW_ASYNC_UNSAFE", None)
        sync_roles()
        expert = get_user_model().objects.create_user("erin", password="a-clinician-who-judges")
        assign_role(expert, EXPERT)
        self.model = speech_version()
        self.playwright, self.browser = start_chromium()
        self.addCleanup(stop_chromium, self.playwright, self.browser)
        self.page = self.browser.new_page()

    def test_the_page_draws_the_stored_matrix_and_activates_the_version(self):
        page = self.page
        page.goto(self.live_server_url + reverse("login"))
        page.get_by_label("Username").fill("erin")
        page.get_by_label("Password").fill("a-clinician-who-judges")
        page.get_by_role("button", name="Sign in").click()
        page.get_by_role("link", name="Model quality").click()
        page.get_by_role("link", name="v1").click()
        page.wait_for_function("document.querySelector('[data-heatmap]').data !== undefined")
        drawn = page.evaluate(
            """() => {
              const trace = document.querySelector('[data-heatmap]').data[0];
              return {x: trace.x, y: trace.y, z: trace.z};
            }"""
        )
        stored = self.model.metadata["metrics"]
        assert drawn["x"] == drawn["y"] == RESEARCH_COLUMNS
        assert drawn["z"][1:3] == stored["confusion_percent"][1:3]
        assert drawn["z"][0] == [None] * 6
        # A percentage in every cell of the two rows with examples; the empty rows stay blank.
        labels = page.locator("[data-heatmap] .heatmaplayer text")
        expect(labels).to_have_count(2 * 6)
        assert labels.first.text_content() == "0.0"
        page.get_by_role("button", name="Activate this version").click()
        expect(page.get_by_role("status")).to_contain_text("Speech emotion model v1 is active")
        self.model.refresh_from_db()
        assert self.model.is_active
