"""A command from the robot's page: sent, or the page says it was not and nothing is stored;
and a form's ``next`` only ever leads back into RNA."""

import re
import socket
from pathlib import Path

import pytest
from django.conf import settings as django_settings
from django.urls import reverse

from dashboard.models import Alert
from rna_site.settings import redis_channel_layers
from robot.models import RobotCommand
from tests.cognition import stream

pytestmark = pytest.mark.django_db


def _closed_port() -> int:
    """A port nothing listens on: a Redis that is down."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_a_command_is_sent_and_stored(client, nurse, robot):
    client.force_login(nurse)
    page = client.post(
        reverse("dashboard-robot-command", args=[robot.pk]), {"action": "smile"}, follow=True
    )
    assert b"Sent express to R1." in page.content
    assert RobotCommand.objects.get().name == "express"


def test_with_redis_down_the_page_says_the_command_was_not_sent_and_stores_nothing(
    client, nurse, robot, settings
):
    settings.CHANNEL_LAYERS = redis_channel_layers(f"redis://127.0.0.1:{_closed_port()}/0")
    client.force_login(nurse)
    page = client.post(
        reverse("dashboard-robot-command", args=[robot.pk]), {"action": "smile"}, follow=True
    )
    assert page.status_code == 200
    assert b"Not sent: express could not reach R1" in page.content
    assert b"Nothing was stored" in page.content
    assert not RobotCommand.objects.exists()


@pytest.fixture
def alert(visit):
    stream(visit, 0.0, 6.0, face="distressed")
    return Alert.objects.get()


ANSWERS = [("dashboard-alert-ack", {}), ("dashboard-alert-resolve", {"outcome": "needed"})]
ELSEWHERE = [
    "https://evil.example/phish",
    "//evil.example/phish",
    "https:///evil.example/phish",
    "/\\evil.example/phish",
    "javascript:alert(1)",
]


@pytest.mark.parametrize(("view", "form"), ANSWERS)
@pytest.mark.parametrize("elsewhere", ELSEWHERE)
def test_answering_an_alert_never_redirects_off_the_site(
    client, nurse, alert, view, form, elsewhere
):
    client.force_login(nurse)
    response = client.post(reverse(view, args=[alert.pk]), {**form, "next": elsewhere})
    assert response.status_code == 302
    assert response["Location"] == reverse("dashboard-ward", args=[alert.ward_id])


@pytest.mark.parametrize(("view", "form"), ANSWERS)
def test_answering_an_alert_goes_back_to_the_page_it_came_from(client, nurse, alert, view, form):
    client.force_login(nurse)
    back = reverse("dashboard-patient", args=[alert.patient_id])
    response = client.post(reverse(view, args=[alert.pk]), {**form, "next": back})
    assert response["Location"] == back


def test_signing_in_never_redirects_off_the_site(client, nurse):
    response = client.post(
        reverse("login") + "?next=https://evil.example/phish",
        {"username": "nina", "password": "correct-horse-battery-staple"},
    )
    assert response.status_code == 302
    assert "evil.example" not in response["Location"]


def test_every_view_that_reads_next_checks_it():
    sources = [
        *Path(django_settings.BASE_DIR, "dashboard").rglob("*.py"),
        *Path(django_settings.BASE_DIR, "robot").rglob("*.py"),
    ]
    readers = [
        path.name
        for path in sources
        for _ in re.finditer(r"""\.get\(\s*["']next["']""", path.read_text())
    ]
    # Both reads are in dashboard.views._next_page, which checks the address.
    assert readers == ["views.py", "views.py"]
