"""Which wards a person may see: a nurse their own, experts and admins all.

Every page and socket that shows a ward's patients, alerts, robots or recordings starts from
these querysets, so a record of another ward is simply not found (404) rather than filtered
out afterwards by each view.
"""

from django.contrib.auth.decorators import login_required, permission_required

from robot.models import Patient, Robot, Ward

SEE_ALL_WARDS = "dashboard.view_all_wards"


def requires(perm: str):
    """A view for signed-in users only (others go to sign-in); without ``perm``, 403."""

    def decorate(view):
        return login_required(permission_required(perm, raise_exception=True)(view))

    return decorate


def sees_all_wards(user) -> bool:
    return user.is_active and (user.is_superuser or user.has_perm(SEE_ALL_WARDS))


def wards_of(user):
    if not user.is_authenticated:
        return Ward.objects.none()
    if sees_all_wards(user):
        return Ward.objects.all()
    return Ward.objects.filter(memberships__user=user)


def may_see_ward(user, ward_id: int) -> bool:
    return wards_of(user).filter(pk=ward_id).exists()


def patients_of(user):
    if sees_all_wards(user):
        return Patient.objects.all()
    return Patient.objects.filter(ward__in=wards_of(user))


def robots_of(user):
    if sees_all_wards(user):
        return Robot.objects.all()
    return Robot.objects.filter(ward__in=wards_of(user))
