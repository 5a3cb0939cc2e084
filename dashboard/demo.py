"""The demo site that ``manage.py demo`` seeds: one ward, three patients, a robot, a user per role.

Passwords and the robot token are made anew on every run and printed once; they belong to
this demo alone.
"""

import datetime
import secrets
from dataclasses import dataclass, field

from django.contrib.auth import get_user_model
from django.db import transaction

from dashboard.models import WardMembership
from dashboard.roles import ADMIN, EXPERT, NURSE, assign_role
from robot.models import Patient, Robot, Ward

DEMO_USERS = {"nurse": NURSE, "expert": EXPERT, "admin": ADMIN}
DEMO_PATIENTS = [
    ("DEMO-0001", "Margaret Ellis", datetime.date(1941, 3, 14), "12", True),
    ("DEMO-0002", "Joseph Okafor", datetime.date(1952, 11, 2), "14", True),
    ("DEMO-0003", "Ana Ribeiro", datetime.date(1967, 6, 23), "15", False),
]


@dataclass
class DemoSite:
    ward: Ward
    robot: Robot
    robot_token: str
    passwords: dict[str, str] = field(default_factory=dict)


@transaction.atomic
def seed_demo() -> DemoSite:
    ward, _ = Ward.objects.get_or_create(
        name="Ward 3 (demo)", defaults={"description": "Geriatric care, first floor"}
    )
    robot, _ = Robot.objects.get_or_create(
        serial="DEMO-R1", defaults={"name": "Double 2 R1", "ward": ward}
    )
    for hospital_id, name, born, room, consent in DEMO_PATIENTS:
        Patient.objects.get_or_create(
            hospital_id=hospital_id,
            defaults={
                "full_name": name,
                "date_of_birth": born,
                "ward": ward,
                "room": room,
                "consent_to_recording": consent,
                "assigned_robot": robot,
            },
        )
    site = DemoSite(ward=ward, robot=robot, robot_token=robot.issue_token())
    User = get_user_model()
    for username, role in DEMO_USERS.items():
        user, _ = User.objects.get_or_create(username=username)
        password = secrets.token_urlsafe(12)
        user.set_password(password)
        user.save()
        assign_role(user, role)
        site.passwords[username] = password
    # The demo nurse is the ward's charge nurse: unanswered alerts escalate to her.
    WardMembership.objects.update_or_create(
        user=User.objects.get(username="nurse"), ward=ward, defaults={"is_charge_nurse": True}
    )
    return site
