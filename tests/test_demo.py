"""`manage.py demo` seeds a ward anyone can try, with sign-in details printed once."""

import io

import pytest
from django.contrib.auth import get_user_model
from django.core.management import call_command
from django.urls import reverse

from dashboard.demo import seed_demo
from dashboard.roles import role_of
from robot.models import Patient, Robot, Ward

pytestmark = pytest.mark.django_db


def test_the_demo_has_a_ward_three_patients_a_robot_and_a_user_per_role():
    site = seed_demo()
    assert Ward.objects.count() == 1
    assert Patient.objects.filter(ward=site.ward, assigned_robot=site.robot).count() == 3
    assert Robot.authenticate(site.robot_token) == site.robot
    users = get_user_model().objects.all()
    assert {role_of(user) for user in users} == {"nurse", "expert", "admin"}


def test_seeding_twice_adds_nothing_and_changes_the_passwords():
    first = seed_demo()
    second = seed_demo()
    assert Patient.objects.count() == 3
    assert get_user_model().objects.count() == 3
    assert first.passwords["nurse"] != second.passwords["nurse"]
    assert Robot.authenticate(first.robot_token) is None


def test_the_printed_nurse_password_signs_in_and_shows_the_ward(client):
    out = io.StringIO()
    call_command("demo", "--no-serve", stdout=out)
    lines = out.getvalue().splitlines()
    nurse_line = next(line for line in lines if line.strip().startswith("nurse"))
    password = nurse_line.split()[1]
    signed_in = client.post(reverse("login"), {"username": "nurse", "password": password})
    assert signed_in.status_code == 302
    ward = Ward.objects.get()
    page = client.get(reverse("dashboard-ward", args=[ward.pk]))
    assert page.status_code == 200
    assert b"Margaret Ellis" in page.content
    assert "http://127.0.0.1:8000/" in out.getvalue()
