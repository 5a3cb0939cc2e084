"""The three roles people sign in with, as Django groups with exact permissions.

Nurses watch the wards they belong to (``WardMembership``), admit and update patients, and
answer alerts. Experts (clinicians, designers) see every ward and shape the robot's knowledge.
Admins run the system: users, wards, robots and their tokens. The groups are brought in
line with this table after every migration, so a permission removed here is removed there.
"""

from django.apps import apps
from django.contrib.auth.models import Group, Permission
from django.db import transaction

NURSE = "nurse"
EXPERT = "expert"
ADMIN = "admin"
ROLES = (NURSE, EXPERT, ADMIN)

_SEE_WARDS = [
    "robot.view_ward",
    "robot.view_patient",
    "robot.view_robot",
    "robot.view_visit",
    "robot.view_observation",
    "robot.view_decision",
    "dashboard.view_alert",
    "dashboard.view_survey",
]
_CARE_FOR_PATIENTS = [
    "robot.add_patient",
    "robot.change_patient",
    "robot.view_recording",
    "robot.command_robot",
    "dashboard.answer_alert",
    "dashboard.add_survey",
]
_SEE_EVERY_WARD = ["dashboard.view_all_wards"]
_SHAPE_KNOWLEDGE = [
    "robot.view_rulebaseversion",
    "robot.add_rulebaseversion",
    "robot.activate_rulebaseversion",
    "robot.view_weightprofile",
    "robot.add_weightprofile",
    "robot.change_weightprofile",
    "robot.view_weightchange",
    "robot.view_knowledgefact",
    "robot.add_knowledgefact",
    "robot.change_knowledgefact",
    "robot.delete_knowledgefact",
    "robot.view_perceptionmodel",
    "robot.activate_perceptionmodel",
    "dashboard.view_auditentry",
]
_RUN_THE_SYSTEM = [
    "robot.add_ward",
    "robot.change_ward",
    "robot.delete_ward",
    "robot.delete_patient",
    "robot.add_robot",
    "robot.change_robot",
    "robot.delete_robot",
    "auth.view_user",
    "auth.add_user",
    "auth.change_user",
    "auth.delete_user",
    "auth.view_group",
    "dashboard.view_wardmembership",
    "dashboard.add_wardmembership",
    "dashboard.change_wardmembership",
    "dashboard.delete_wardmembership",
    # Lift a sign-in lockout (django-axes) before its cool-off ends.
    "axes.view_accessattempt",
    "axes.delete_accessattempt",
]

ROLE_PERMISSIONS: dict[str, list[str]] = {
    NURSE: _SEE_WARDS + _CARE_FOR_PATIENTS,
    EXPERT: _SEE_WARDS + _SEE_EVERY_WARD + _SHAPE_KNOWLEDGE,
    ADMIN: _SEE_WARDS + _SEE_EVERY_WARD + _CARE_FOR_PATIENTS + _SHAPE_KNOWLEDGE + _RUN_THE_SYSTEM,
}


def _permission(dotted: str) -> Permission:
    app_label, codename = dotted.split(".")
    try:
        return Permission.objects.get(content_type__app_label=app_label, codename=codename)
    except Permission.DoesNotExist:
        raise LookupError(f"role permission {dotted} does not exist") from None


@transaction.atomic
def sync_roles() -> None:
    for role, permissions in ROLE_PERMISSIONS.items():
        group, _ = Group.objects.get_or_create(name=role)
        group.permissions.set([_permission(p) for p in permissions])


def sync_roles_after_migrate(app_config, **kwargs) -> None:
    # post_migrate comes once per app with models; all their permissions exist after the last.
    with_models = [config for config in apps.get_app_configs() if config.models_module]
    if app_config is with_models[-1]:
        sync_roles()


def role_of(user) -> str | None:
    if not user.is_authenticated:
        return None
    names = {group.name for group in user.groups.all()}
    return next((role for role in ROLES if role in names), None)


@transaction.atomic
def assign_role(user, role: str) -> None:
    """Give the user exactly this role; admins also reach the Django admin."""
    if role not in ROLES:
        raise ValueError(f"unknown role {role!r}: choose one of {', '.join(ROLES)}")
    user.groups.remove(*Group.objects.filter(name__in=ROLES))
    user.groups.add(Group.objects.get(name=role))
    user.is_staff = role == ADMIN
    user.save(update_fields=["is_staff"])
