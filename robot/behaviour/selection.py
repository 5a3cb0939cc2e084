"""Behaviour selection: actions and expression from C, with hysteresis and persistence.

A behaviour starts when C stays at or above its ``on`` threshold for ``hold_on`` seconds and
stops when C stays at or below ``off`` for ``hold_off``. So one noisy frame pages nobody, a
persisting state pages once, and the robot's face does not flicker on a calm patient.
"""

from collections.abc import Mapping
from dataclasses import dataclass

from robot.vocabulary import BEHAVIOURS

ACTIONS = {"call": "call_nurses", "record": "record_data"}


@dataclass
class Gate:
    active: bool = False
    since: float | None = None

    def update(
        self, value: float, ts: float, on: float, off: float, hold_on: float, hold_off: float
    ) -> str | None:
        crossing = value <= off if self.active else value >= on
        if not crossing:
            self.since = None
            return None
        if self.since is None:
            self.since = ts
        if ts - self.since < (hold_off if self.active else hold_on):
            return None
        self.active = not self.active
        self.since = None
        return "started" if self.active else "stopped"


@dataclass
class Selection:
    actions: list[str]
    expression: str
    changes: dict[str, str]


def load_gates(state: dict) -> dict[str, Gate]:
    return {b: Gate(**state.get(b, {})) for b in BEHAVIOURS}


def dump_gates(gates: dict[str, Gate]) -> dict:
    return {b: {"active": g.active, "since": g.since} for b, g in gates.items()}


def select(
    gates: dict[str, Gate], appraisal: dict[str, float], ts: float, facts: Mapping[str, float]
) -> Selection:
    changes = {}
    for behaviour in BEHAVIOURS:
        change = gates[behaviour].update(
            appraisal[behaviour],
            ts,
            on=facts[f"{behaviour}.on"],
            off=facts[f"{behaviour}.off"],
            hold_on=facts[f"{behaviour}.hold_on"],
            hold_off=facts[f"{behaviour}.hold_off"],
        )
        if change:
            changes[behaviour] = change
    actions = [action for behaviour, action in ACTIONS.items() if gates[behaviour].active]
    expression = "smile" if gates["smile"].active else "neutral"
    return Selection(actions=actions, expression=expression, changes=changes)
