"""A ward in three states for the page tests: a call nobody answered, a patient in distress,
a calm one, each with their last minutes of decisions, and the people who look at them."""

import datetime

from django.contrib.auth import get_user_model
from django.utils import timezone

from dashboard.models import WardMembership
from dashboard.roles import EXPERT, NURSE, assign_role
from robot.models import Decision, Patient, RobotSession, Visit
from tests.cognition import stream
from tests.live import a_ward_with_a_robot_and_its_patient

PASSWORD = "a-ward-at-a-glance"


def spread_over_the_last_minutes(decisions, now, every_s: float = 7.0) -> None:
    """Move decisions made at the tests' fixed times to the last minutes, newest now."""
    for age, decision in enumerate(reversed(decisions)):
        at = now - datetime.timedelta(seconds=age * every_s)
        Decision.objects.filter(pk=decision.pk).update(ts=at)


def a_ward_in_three_states():
    """(ward, {"alert": p, "distressed": p, "calm": p}); rooms so that the ward's own order
    (by room) is the opposite of the order of need."""
    now = timezone.now()
    robot, _, alerting = a_ward_with_a_robot_and_its_patient(9, full_name="Alma Byrne")
    ward = robot.ward
    robot.battery = 0.82
    robot.save(update_fields=["battery"])
    RobotSession.objects.create(robot=robot, key="board-session")

    def admit(room, name, mrn):
        return Patient.objects.create(
            hospital_id=mrn,
            full_name=name,
            date_of_birth="1948-05-02",
            ward=ward,
            room=room,
            assigned_robot=robot,
            consent_to_recording=True,
        )

    patients = {
        "alert": alerting,
        "distressed": admit("2", "Dora Quinn", "MRN-9200"),
        "calm": admit("1", "Carl Ortiz", "MRN-9100"),
    }
    for key, face, seconds in (("alert", "distressed", 6), ("distressed", "distressed", 1)):
        visit = Visit.objects.create(robot=robot, patient=patients[key])
        spread_over_the_last_minutes(stream(visit, 0, seconds, face=face), now)
    visit = Visit.objects.create(robot=robot, patient=patients["calm"])
    spread_over_the_last_minutes(stream(visit, 0, 8, face="calm"), now)
    return ward, patients


def a_person(username: str, role: str, ward=None):
    user = get_user_model().objects.create_user(username, password=PASSWORD)
    assign_role(user, role)
    if ward is not None:
        WardMembership.objects.create(user=user, ward=ward)
    return user


def a_nurse(ward):
    return a_person("nell", NURSE, ward)


def an_expert():
    return a_person("esme", EXPERT)


def sign_in(page, base_url: str, username: str) -> None:
    from django.urls import reverse

    page.goto(base_url + reverse("login"))
    page.get_by_label("Username").fill(username)
    page.get_by_label("Password").fill(PASSWORD)
    page.get_by_role("button", name="Sign in").click()
    page.wait_for_url(lambda url: "/accounts/login/" not in url)
