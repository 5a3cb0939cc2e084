from django.conf import settings

from dashboard.roles import role_of


def role(request) -> dict:
    return {"role": role_of(request.user) if hasattr(request, "user") else None}


def time_zone(request) -> dict:
    """The hospital's time zone, for the pages' own clocks (static/dashboard/time.js)."""
    return {"hospital_time_zone": settings.TIME_ZONE}
