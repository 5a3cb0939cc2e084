"""Every page and socket needs the right person, every form its CSRF token, sign-in is
throttled, and production settings pass Django's deployment checks.

The endpoints are enumerated from the URL and socket routers, so a new one without a check
fails here.
"""

import os
import re
import secrets
import subprocess
import sys
from pathlib import Path

import pytest
from django.conf import settings
from django.test import Client
from django.urls import URLPattern, URLResolver, get_resolver, reverse

from dashboard.routing import websocket_urlpatterns
from tests.conftest import PASSWORD
from tests.sockets import browser_socket

pytestmark = pytest.mark.django_db

# Open to anyone: signing in and out, and the page an iPad opens to become the robot (it
# proves itself with its token over the WebSocket, and the page carries nothing of a ward's),
# and the home address, a redirect to the wards page (which asks for sign-in), and the icon.
PUBLIC = {"login", "logout", "robot-client", "dashboard-home", "favicon"}
ROOT = Path(settings.BASE_DIR)


def _endpoints(resolver=None, prefix=""):
    """(name, example path) of every URL pattern outside the Django admin."""
    resolver = resolver or get_resolver()
    for entry in resolver.url_patterns:
        if isinstance(entry, URLResolver):
            if entry.app_name == "admin":
                continue
            yield from _endpoints(entry, prefix + str(entry.pattern))
        elif isinstance(entry, URLPattern):
            route = prefix + str(entry.pattern)
            path = "/" + re.sub(r"<(?:(\w+):)?(\w+)>", lambda m: _example(m[1]), route)
            yield entry.name or route, path


def _example(converter: str | None) -> str:
    return {"int": "1", "slug": "x", "uuid": "00000000-0000-0000-0000-000000000001"}.get(
        converter or "str", "x"
    )


PROTECTED = sorted((name, path) for name, path in _endpoints() if name not in PUBLIC)


def test_the_enumeration_finds_the_pages_people_use():
    names = {name for name, _ in PROTECTED}
    assert {
        "dashboard-ward",
        "dashboard-patient",
        "dashboard-alert-ack",
        "dashboard-frame",
    } <= names
    assert len(PROTECTED) >= 25


@pytest.mark.parametrize(("name", "path"), PROTECTED)
def test_every_page_sends_a_stranger_to_sign_in(client, name, path):
    for method in (client.get, client.post):
        response = method(path)
        if response.status_code == 405:
            continue
        assert response.status_code == 302, (name, method.__name__, response.status_code)
        assert response["Location"].startswith(reverse("login")), name


@pytest.mark.parametrize(("name", "path"), PROTECTED)
def test_every_page_refuses_someone_without_a_role(name, path, nobody):
    client = Client()
    client.force_login(nobody)
    for method in (client.get, client.post):
        status = method(path).status_code
        assert status in (403, 405), (name, method.__name__, status)


@pytest.mark.parametrize(("name", "path"), PROTECTED)
def test_every_post_without_its_csrf_token_is_refused(name, path, admin):
    client = Client(enforce_csrf_checks=True)
    client.force_login(admin)
    response = client.post(path, {})
    assert response.status_code == 403, (name, response.status_code)
    assert b"CSRF" in response.content, name


def test_every_form_that_posts_carries_a_csrf_token():
    forms = re.compile(r"<form\b[^>]*method=\"post\"[^>]*>(.*?)</form>", re.S | re.I)
    for template in (ROOT / "templates").rglob("*.html"):
        for body in forms.findall(template.read_text()):
            assert "{% csrf_token %}" in body, template


@pytest.mark.parametrize("route", [str(p.pattern) for p in websocket_urlpatterns])
async def test_every_browser_socket_refuses_a_stranger(route, db):
    path = "/" + re.sub(r"<(?:(\w+):)?(\w+)>", lambda m: _example(m[1]), route)
    socket = await browser_socket(path)
    connected, _ = await socket.connect()
    assert not connected


def test_sign_in_locks_after_five_wrong_passwords_for_that_user_only(client, nurse, expert):
    login = reverse("login")
    for _ in range(settings.AXES_FAILURE_LIMIT - 1):
        page = client.post(login, {"username": "nina", "password": "wrong"})
        assert b"Your username and password didn't match" in page.content
    last_try = client.post(login, {"username": "nina", "password": "wrong"})
    assert last_try.status_code == 429
    # Locked: even the right password does not sign in until the cool-off ends.
    locked = client.post(login, {"username": "nina", "password": PASSWORD})
    assert locked.status_code == 429
    assert b"Too many wrong passwords for this username from this computer." in locked.content
    assert "_auth_user_id" not in client.session
    # A colleague at the same computer still signs in.
    colleague = client.post(login, {"username": "ezra", "password": PASSWORD})
    assert colleague.status_code == 302


def test_an_admin_lifts_a_lockout(client, nurse):
    from axes.utils import reset

    for _ in range(settings.AXES_FAILURE_LIMIT):
        client.post(reverse("login"), {"username": "nina", "password": "wrong"})
    assert reset(username="nina") == 1
    signed_in = client.post(reverse("login"), {"username": "nina", "password": PASSWORD})
    assert signed_in.status_code == 302


def test_pages_carry_the_security_headers(client, nurse):
    client.force_login(nurse)
    response = client.get(reverse("dashboard-wards"))
    assert response["X-Frame-Options"] == "DENY"
    assert response["X-Content-Type-Options"] == "nosniff"
    assert response["Referrer-Policy"] == "same-origin"
    assert response["Cross-Origin-Opener-Policy"] == "same-origin"


def test_production_settings_pass_the_deployment_checks(tmp_path):
    environment = {
        "PATH": os.environ["PATH"],
        "HOME": str(tmp_path),
        "DEBUG": "false",
        "RNA_HTTPS": "true",
        "SECRET_KEY": secrets.token_urlsafe(50),
        "ALLOWED_HOSTS": "rna.ward.example",
        "RNA_DATA_DIR": str(tmp_path),
    }
    result = subprocess.run(
        [sys.executable, "manage.py", "check", "--deploy", "--fail-level", "WARNING"],
        cwd=ROOT,
        env=environment,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "System check identified no issues" in result.stdout


def test_a_refused_page_is_one_line_in_the_log_not_a_traceback(caplog, nobody):
    import logging

    client = Client(raise_request_exception=False)
    client.force_login(nobody)
    with caplog.at_level(logging.WARNING, logger="django.request"):
        assert client.get(reverse("dashboard-wards")).status_code == 403
    refused = [r for r in caplog.records if r.name == "django.request"]
    assert refused and all(r.exc_info is None for r in refused)
    assert "Forbidden" in refused[0].getMessage()
    assert "Traceback" not in caplog.text


def test_every_page_has_an_icon(client, nurse):
    client.force_login(nurse)
    page = client.get(reverse("dashboard-wards")).content.decode()
    assert 'rel="icon" href="/static/favicon.svg"' in page
    response = client.get("/favicon.ico")
    assert response.status_code == 302 and response["Location"] == "/static/favicon.svg"
    assert (ROOT / "static" / "favicon.svg").read_text().startswith("<svg")
