"""Who may open which page: every page needs sign-in, and a missing right is a 403 page."""

import io
import sys

import pytest
from django.contrib.auth.models import Group
from django.core.management import CommandError, call_command
from django.urls import reverse

from dashboard.roles import ROLE_PERMISSIONS, ROLES, role_of, sync_roles

pytestmark = pytest.mark.django_db


def pages(patient, robot):
    return {
        "wards": reverse("dashboard-wards"),
        "ward": reverse("dashboard-ward", args=[patient.ward_id]),
        "patients": reverse("dashboard-patients"),
        "patient": reverse("dashboard-patient", args=[patient.pk]),
        "patient-new": reverse("dashboard-patient-new"),
        "patient-edit": reverse("dashboard-patient-edit", args=[patient.pk]),
        "robots": reverse("dashboard-robots"),
    }


ALLOWED = {
    "nurse": {"wards", "ward", "patients", "patient", "patient-new", "patient-edit", "robots"},
    "expert": {"wards", "ward", "patients", "patient", "robots"},
    "admin": {"wards", "ward", "patients", "patient", "patient-new", "patient-edit", "robots"},
    "nobody": set(),
}


@pytest.mark.parametrize("persona", ["nurse", "expert", "admin", "nobody"])
def test_each_role_opens_its_pages_and_gets_403_on_the_others(
    client, request, patient, robot, persona
):
    client.force_login(request.getfixturevalue(persona))
    for name, url in pages(patient, robot).items():
        response = client.get(url)
        if name in ALLOWED[persona]:
            assert response.status_code == 200, f"{persona} should open {name}"
        else:
            assert response.status_code == 403, f"{persona} must not open {name}"
            assert b"does not give access to this page" in response.content


def test_anonymous_visitors_are_sent_to_sign_in_from_every_page(client, patient, robot):
    for url in pages(patient, robot).values():
        response = client.get(url)
        assert response.status_code == 302
        assert response["Location"] == f"{reverse('login')}?next={url}"


def test_the_home_page_leads_a_nurse_to_the_wards(client, nurse, ward):
    client.force_login(nurse)
    response = client.get("/", follow=True)
    assert response.redirect_chain[-1][0] == reverse("dashboard-wards")
    assert b"Ward 3" in response.content


def test_a_nurse_signs_in_with_a_password_and_sees_the_ward(client, nurse, ward):
    response = client.post(
        reverse("login"), {"username": "nina", "password": "correct-horse-battery-staple"}
    )
    assert response.status_code == 302
    assert client.get(reverse("dashboard-wards")).status_code == 200


def test_a_wrong_password_is_refused_with_a_message(client, nurse):
    response = client.post(reverse("login"), {"username": "nina", "password": "wrong"})
    assert response.status_code == 200
    assert b"Your username and password didn't match" in response.content
    assert "_auth_user_id" not in client.session


def test_only_admins_reach_the_django_admin(client, nurse, admin):
    client.force_login(nurse)
    assert client.get("/admin/").status_code == 302
    client.force_login(admin)
    assert client.get("/admin/").status_code == 200
    assert client.get("/admin/robot/robot/").status_code == 200


def test_roles_are_groups_with_exactly_their_permissions():
    sync_roles()
    for role in ROLES:
        group = Group.objects.get(name=role)
        granted = {f"{p.content_type.app_label}.{p.codename}" for p in group.permissions.all()}
        assert granted == set(ROLE_PERMISSIONS[role])


def test_a_permission_removed_from_a_group_by_hand_comes_back_on_sync():
    group = Group.objects.get(name="nurse")
    group.permissions.clear()
    sync_roles()
    assert group.permissions.filter(codename="view_patient").exists()


def add_user(*args, password="a-long-and-unusual-passphrase"):
    stdin = io.StringIO(password + "\n")
    out = io.StringIO()
    real_stdin, sys.stdin = sys.stdin, stdin
    try:
        call_command("add_user", *args, "--password-stdin", stdout=out)
    finally:
        sys.stdin = real_stdin
    return out.getvalue()


def test_the_add_user_command_creates_a_user_with_a_role(django_user_model):
    output = add_user("ines", "--role", "expert", "--email", "ines@example.org")
    user = django_user_model.objects.get(username="ines")
    assert role_of(user) == "expert"
    assert user.check_password("a-long-and-unusual-passphrase")
    assert not user.is_staff
    assert "Created ines with the role expert." in output


def test_an_admin_made_by_the_command_reaches_the_django_admin(django_user_model):
    add_user("root-admin", "--role", "admin")
    assert django_user_model.objects.get(username="root-admin").is_staff


def test_the_add_user_command_refuses_a_weak_password_and_saves_nothing(django_user_model):
    with pytest.raises(CommandError, match="Password refused: This password is too short"):
        add_user("weak", "--role", "nurse", password="abc")
    assert not django_user_model.objects.filter(username="weak").exists()


def test_the_add_user_command_refuses_a_taken_username(nurse):
    with pytest.raises(CommandError, match="A user named 'nina' already exists"):
        add_user("nina", "--role", "nurse")


def test_the_add_user_command_refuses_an_unknown_role():
    with pytest.raises(CommandError, match="invalid choice: 'doctor'"):
        add_user("dora", "--role", "doctor")
