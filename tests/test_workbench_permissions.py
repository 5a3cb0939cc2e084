"""Only experts (and admins) reach the workbench: a nurse gets 403 from every URL and API."""

import pytest
from django.urls import URLPattern, reverse

from dashboard.workbench import urls as workbench_urls

pytestmark = pytest.mark.django_db

ARGUMENTS = {"pk": 1, "fmt": "fcl"}


def every_workbench_url() -> list[str]:
    found = []
    for pattern in workbench_urls.urlpatterns:
        assert isinstance(pattern, URLPattern)
        kwargs = {name: ARGUMENTS[name] for name in pattern.pattern.converters}
        found.append(reverse(pattern.name, kwargs=kwargs))
    return found


def test_every_workbench_url_is_enumerated():
    urls = every_workbench_url()
    assert len(urls) == len(workbench_urls.urlpatterns) >= 20
    assert "/workbench/drafts/1/sandbox/" in urls


@pytest.mark.parametrize("url", every_workbench_url())
def test_a_nurse_gets_403_from_every_workbench_url_whatever_the_method(client, nurse, url):
    client.force_login(nurse)
    for method in (client.get, client.post):
        response = method(url)
        assert response.status_code == 403, f"{method.__name__.upper()} {url}"


@pytest.mark.parametrize("url", every_workbench_url())
def test_anonymous_visitors_are_sent_to_sign_in(client, url):
    response = client.get(url)
    assert response.status_code == 302
    assert response["Location"].startswith(reverse("login"))


def test_experts_and_admins_open_the_workbench_and_its_audit_log(client, expert, admin, baseline):
    for person in (expert, admin):
        client.force_login(person)
        for name in ("workbench-home", "workbench-audit", "workbench-weights", "workbench-diff"):
            assert client.get(reverse(name)).status_code == 200, (person, name)


def test_the_nav_links_to_the_workbench_for_experts_only(client, nurse, expert, ward):
    client.force_login(expert)
    assert b'href="/workbench/"' in client.get(reverse("dashboard-wards")).content
    client.force_login(nurse)
    assert b'href="/workbench/"' not in client.get(reverse("dashboard-wards")).content
