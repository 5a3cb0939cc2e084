"""A robot's clock is evidence, not authority (DESIGN.md §6).

Each observation's ``ts`` is compared with the server's clock when it arrives. Within the
tolerance the robot's time is used: it is the better clock for ordering its own frames.
Beyond it the observation is re-based on the server's receive time, and the robot is told.
Either way a visit's time never goes backwards, so no observation, whatever its ``ts``,
can make later ones older than one already applied.
"""

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Timing:
    """An observation's time (seconds since 1970) and, when it is not the robot's, why."""

    ts: float
    note: dict = field(default_factory=dict)

    @property
    def rebased(self) -> bool:
        return bool(self.note)


def observation_time(
    robot_ts: float,
    received: float,
    last: float | None,
    ahead_s: float,
    behind_s: float,
) -> Timing:
    """The time an observation is stored with.

    ``robot_ts`` is the robot's, ``received`` the server's clock when the message arrived,
    ``last`` the time of the visit's latest observation (None for a new visit). The note
    keeps the robot's own time, its skew from the server's, and why it was re-based:
    ``ahead`` or ``behind`` (the robot's clock is off by more than the tolerance), ``order``
    (it is earlier than an observation the visit already has).
    """
    skew = robot_ts - received
    ts, why = robot_ts, None
    if skew > ahead_s:
        ts, why = received, "ahead"
    elif skew < -behind_s:
        ts, why = received, "behind"
    if last is not None and ts < last:
        # A step back of more than the tolerance is the robot's clock stepping (NTP, a reboot):
        # the server's clock carries the visit on. A smaller one is a frame out of order: it
        # takes the visit's time, which never goes backwards.
        ts = max(last, received) if last - ts > ahead_s else last
        why = why or "order"
    if why is None:
        return Timing(robot_ts)
    return Timing(ts, {"robot_ts": robot_ts, "skew_s": round(skew, 3), "rebased": why})


def describe(note: dict) -> str:
    """The re-basing in words, for the robot's notice and the decision's explanation."""
    skew = abs(note["skew_s"])
    off = {"ahead": "ahead of", "behind": "behind"}.get(note["rebased"])
    if off:
        return (
            f"the robot's clock was {skew:.1f} s {off} the server's; "
            "the observation was re-based on the server's clock"
        )
    return (
        "the robot's time was earlier than an observation of the visit already stored; "
        "that observation's time was used, so the visit's time keeps going forward"
    )
