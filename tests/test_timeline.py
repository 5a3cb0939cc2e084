"""The patient's emotion timeline and decision log."""

import pytest
from django.contrib.staticfiles import finders
from django.core.management import call_command
from django.urls import reverse

from dashboard.staticfiles import PLOTLY_FILE
from tests.cognition import stream

pytestmark = pytest.mark.django_db


def test_plotly_js_is_served_from_the_installed_plotly_package(settings, tmp_path):
    assert finders.find("vendor/plotly.min.js") == str(PLOTLY_FILE)
    settings.STATIC_ROOT = tmp_path
    call_command("collectstatic", interactive=False, verbosity=0)
    collected = tmp_path / "vendor" / "plotly.min.js"
    assert collected.read_bytes() == PLOTLY_FILE.read_bytes()
    assert not (tmp_path / "vendor" / "widgetbundle.js").exists()


def test_the_timeline_gives_every_decision_with_valence_modalities_and_markers(
    client, nurse, visit
):
    from django.utils import timezone

    from robot.models import Decision

    stream(visit, 0, 6, face="distressed")
    # The test's decisions carry a fixed date; bring them into the last day.
    shift = timezone.now() - Decision.objects.latest("ts").ts
    for decision in Decision.objects.all():
        Decision.objects.filter(pk=decision.pk).update(ts=decision.ts + shift)
    client.force_login(nurse)
    data = client.get(reverse("dashboard-timeline", args=[visit.patient.pk])).json()
    points = data["points"]
    assert len(points) == 30
    assert points[0]["ts"] < points[-1]["ts"]
    assert points[-1]["valence"] == pytest.approx(-0.9)
    assert points[-1]["negative"] == {"face": pytest.approx(0.9), "speech": None, "gesture": None}
    assert sum(p["call_raised"] for p in points) == 1
    assert {"call", "record", "smile"} == set(points[0]["appraisal"])


def test_the_timeline_refuses_a_bad_period_and_strangers(client, nurse, nobody, patient):
    client.force_login(nurse)
    url = reverse("dashboard-timeline", args=[patient.pk])
    assert client.get(url, {"hours": "lots"}).status_code == 400
    client.force_login(nobody)
    assert client.get(url).status_code == 403


def test_the_patient_page_opens_each_episode_onto_its_explained_decisions(client, nurse, visit):
    from robot.models import Episode

    stream(visit, 0, 3, face="distressed")
    client.force_login(nurse)
    page = client.get(visit.patient.get_absolute_url()).content.decode()
    assert "vendor/plotly.min.js" in page
    assert "call nurses" in page or "record data" in page
    episode = Episode.objects.filter(patient=visit.patient).latest("started_at")
    url = reverse("dashboard-episode", args=[visit.patient.pk, episode.pk])
    assert url in page
    assert "Rule 1 fired at 1.00: IF emotion IS negative" in client.get(url).content.decode()
