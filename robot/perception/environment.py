"""The environment model: the room's light and noise, and the time of day at the hospital.

These become the observation's environment facts, which an expert's rule base reads by name
(``light``, ``room_noise``, ``hour``); what the robot measured itself wins over them.
"""

import datetime
from zoneinfo import ZoneInfo

import numpy as np

# The room's noise is what the microphone hears between the patient's words: a low percentile
# of the visit's recent levels, so speech (loud, but not most of the time) does not raise it.
NOISE_WINDOW_S = 30.0
NOISE_PERCENTILE = 10
NOISE_MIN_LEVELS = 5

# Hours that begin each part of the day, as ward rounds and lights-out divide it.
DAY_STARTS, EVENING_STARTS, NIGHT_STARTS = 7, 19, 23


def room_noise(levels) -> float | None:
    """The room's noise in dB from the visit's recent sound levels; None with too few."""
    levels = [level for level in levels if level is not None]
    if len(levels) < NOISE_MIN_LEVELS:
        return None
    return round(float(np.percentile(levels, NOISE_PERCENTILE)), 2)


def part_of_day(hour: float) -> str:
    """ "day", "evening" or "night" for an hour of the clock (0 to 24)."""
    if DAY_STARTS <= hour < EVENING_STARTS:
        return "day"
    if EVENING_STARTS <= hour < NIGHT_STARTS:
        return "evening"
    return "night"


def time_of_day(ts: datetime.datetime, time_zone: str) -> tuple[float, str]:
    """The hour at the hospital (21.5 is half past nine in the evening) and its part of day."""
    local = ts.astimezone(ZoneInfo(time_zone))
    hour = local.hour + local.minute / 60 + local.second / 3600
    return round(hour, 3), part_of_day(hour)


def environment_facts(
    ts: datetime.datetime, time_zone: str, light: float | None, noise: float | None
) -> dict:
    """The facts the environment model gives one observation (unmeasured ones left out)."""
    hour, part = time_of_day(ts, time_zone)
    facts = {"light": light, "room_noise": noise, "hour": hour, "time_of_day": part}
    return {name: value for name, value in facts.items() if value is not None}
