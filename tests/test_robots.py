"""Robot tokens: issued once in plain text, kept only as a hash, revocable by an admin."""

import pytest
from django.urls import reverse

from robot.models import Robot

pytestmark = pytest.mark.django_db


def test_a_new_token_authenticates_its_robot_and_is_kept_only_as_a_hash(robot):
    token = robot.issue_token()
    robot.refresh_from_db()
    assert token.startswith("rna_") and len(token) > 40
    assert token not in (robot.token_hash, robot.token_hint)
    assert robot.token_hint == token[:8]
    assert Robot.authenticate(token) == robot


def test_a_revoked_token_no_longer_authenticates(robot):
    token = robot.issue_token()
    robot.revoke_token()
    assert Robot.authenticate(token) is None


def test_a_new_token_replaces_the_old_one(robot):
    old = robot.issue_token()
    new = robot.issue_token()
    assert Robot.authenticate(old) is None
    assert Robot.authenticate(new) == robot


@pytest.mark.parametrize("token", ["", "rna_", "rna_not-a-real-token", "x" * 60, None, 42])
def test_unknown_or_malformed_tokens_authenticate_nobody(robot, token):
    robot.issue_token()
    assert Robot.authenticate(token) is None


def test_an_admin_issues_a_token_and_sees_it_once(client, admin, robot):
    client.force_login(admin)
    response = client.post(reverse("dashboard-robot-token-new", args=[robot.pk]))
    token = response.context["token"]
    assert response.status_code == 200
    assert token.encode() in response.content
    assert "no-store" in response["Cache-Control"]
    assert Robot.authenticate(token) == robot
    listing = client.get(reverse("dashboard-robots"))
    assert token.encode() not in listing.content
    assert robot.name.encode() in listing.content


def test_an_admin_revokes_a_token(client, admin, robot):
    token = robot.issue_token()
    client.force_login(admin)
    response = client.post(reverse("dashboard-robot-token-revoke", args=[robot.pk]), follow=True)
    assert b"it can no longer connect" in response.content
    assert Robot.authenticate(token) is None


@pytest.mark.parametrize("persona", ["nurse", "expert"])
def test_nurses_and_experts_cannot_touch_tokens(client, request, robot, persona):
    token = robot.issue_token()
    client.force_login(request.getfixturevalue(persona))
    assert client.post(reverse("dashboard-robot-token-new", args=[robot.pk])).status_code == 403
    assert client.post(reverse("dashboard-robot-token-revoke", args=[robot.pk])).status_code == 403
    assert Robot.authenticate(token) == robot


def test_issuing_a_token_needs_a_post(client, admin, robot):
    client.force_login(admin)
    assert client.get(reverse("dashboard-robot-token-new", args=[robot.pk])).status_code == 405
    assert not Robot.objects.get(pk=robot.pk).has_token


def test_the_admin_action_issues_a_token(client, admin, robot):
    client.force_login(admin)
    response = client.post(
        "/admin/robot/robot/",
        {"action": "issue_new_token", "_selected_action": [robot.pk]},
        follow=True,
    )
    robot.refresh_from_db()
    assert robot.has_token
    assert b"copy it now, it is not shown again" in response.content


def test_operators_see_whether_a_robot_is_online_and_its_unacknowledged_commands(
    client, nurse, robot
):
    from robot.link import commands
    from robot.models import RobotSession

    RobotSession.objects.create(robot=robot, key="a" * 32)
    Robot.objects.filter(pk=robot.pk).update(battery=0.64)
    acked = commands.issue(robot, "express", {"expression": "smile"})
    acked.acked_at = acked.created_at
    acked.save()
    commands.issue(robot, "speak", {"text": "hello"})
    client.force_login(nurse)
    page = client.get(reverse("dashboard-robot", args=[robot.pk])).content.decode()
    assert f'<td class="online" data-robot="{robot.pk}">online</td>' in page
    assert "64%" in page
    assert "1 command not acknowledged by the robot." in page
    assert "acknowledged" in page and "speak text=hello" in page


def test_a_robot_without_a_session_is_shown_offline(client, nurse, robot):
    client.force_login(nurse)
    page = client.get(reverse("dashboard-robots")).content.decode()
    assert f'<td class="offline" data-robot="{robot.pk}">offline</td>' in page


def test_a_nurse_sends_the_robot_to_approach_and_a_stop_ends_it(client, nurse, robot):
    from robot.models import RobotCommand

    client.force_login(nurse)
    url = reverse("dashboard-robot-command", args=[robot.pk])
    response = client.post(url, {"action": "approach"}, follow=True)
    assert b"Sent approach to R1." in response.content
    robot.refresh_from_db()
    assert robot.approach_target_cm == 60
    client.post(url, {"action": "stop"})
    robot.refresh_from_db()
    assert robot.approach_target_cm is None
    sent = RobotCommand.objects.order_by("created_at")
    assert [(c.name, c.issued_by) for c in sent] == [("approach", nurse), ("stop", nurse)]


def test_an_empty_speak_command_is_refused_with_the_reason(client, nurse, robot):
    from robot.models import RobotCommand

    client.force_login(nurse)
    response = client.post(
        reverse("dashboard-robot-command", args=[robot.pk]),
        {"action": "speak", "text": "  "},
        follow=True,
    )
    assert b"Not sent:" in response.content and b"text" in response.content
    assert not RobotCommand.objects.exists()


def test_an_expert_cannot_command_a_robot(client, expert, robot):
    client.force_login(expert)
    response = client.post(reverse("dashboard-robot-command", args=[robot.pk]), {"action": "stop"})
    assert response.status_code == 403
