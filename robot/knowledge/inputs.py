"""Fuzzification's inputs: what the rule base reads of one percept.

Besides ``emotion`` (the fused valence), ``sound`` and ``head``, a rule base may read the robot's
numeric environment facts by name (``room_noise``, ``light``, ...) and the patient's action as
``action_<action>`` (1 when that is what the patient does, else 0). An input the robot did not
measure takes its resting value (knowledge fact ``rest.<input>``, else the middle of its range),
and the decision says so: a missing reading never passes for a calm one unannounced.
"""

import math
from collections.abc import Mapping

from robot.vocabulary import USER_ACTIONS


def fuzzy_inputs(
    engine,
    valence: float | None,
    sound_db: float | None,
    head_pitch: float | None,
    user_action: str,
    environment: Mapping,
    facts: Mapping[str, float],
) -> dict:
    """``{"values": {input: number}, "missing": [inputs that took their resting value]}``."""
    measured: dict[str, float | None] = {
        "emotion": valence,
        "sound": sound_db,
        "head": head_pitch,
    }
    for name, value in environment.items():
        if isinstance(value, int | float) and not isinstance(value, bool):
            measured.setdefault(name, value)
    if user_action:
        for action in USER_ACTIONS:
            measured[f"action_{action}"] = float(action == user_action)
    values, missing = {}, []
    for variable in engine.inputs:
        value = measured.get(variable.name)
        if value is None or not math.isfinite(value):
            missing.append(variable.name)
            value = facts.get(f"rest.{variable.name}", (variable.minimum + variable.maximum) / 2)
        values[variable.name] = float(value)
    return {"values": values, "missing": missing}
