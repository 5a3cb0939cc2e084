"""Behaviour selection: actions and expression from C, with hysteresis and persistence.

A behaviour starts when C has stayed at or above its ``on`` threshold for ``hold_on`` seconds
and stops when it has stayed at or below ``off`` for ``hold_off``. Persistence is integrated,
not reset: each gate keeps a charge, the seconds gathered toward its change; time across the
threshold fills it and time back on the other side drains it ``gate.drain`` times as fast. So a
noisy frame in a persisting state costs a little of the charge instead of starting the count
again, while a state that is not there most of the time (single-frame spikes, a signal that
flips faster than the hold) never gathers a charge: one noisy frame pages nobody, a persisting
state pages once, and the robot's face does not flicker on a calm patient. A gap without
frames counts for at most ``gate.max_step`` seconds.
"""

from collections.abc import Mapping
from dataclasses import dataclass

from robot.vocabulary import BEHAVIOURS

ACTIONS = {"call": "call_nurses", "record": "record_data"}


@dataclass
class Gate:
    active: bool = False
    # Seconds of persistence gathered toward the next change.
    charge: float = 0.0
    # When the gate last saw C, and whether C was then across the threshold: the time between
    # two frames counts as the earlier frame's state, so a state is timed from its first frame.
    ts: float | None = None
    crossing: bool = False

    @classmethod
    def from_state(cls, state: Mapping) -> "Gate":
        # Gates stored before persistence was integrated held "since"; their charge starts empty.
        return cls(
            active=bool(state.get("active", False)),
            charge=float(state.get("charge", 0.0)),
            ts=state.get("ts"),
            crossing=bool(state.get("crossing", False)),
        )

    def update(
        self, value: float, ts: float, facts: Mapping[str, float], behaviour: str
    ) -> str | None:
        if self.active:
            crossing = value <= facts[f"{behaviour}.off"]
            hold = facts[f"{behaviour}.hold_off"]
        else:
            crossing = value >= facts[f"{behaviour}.on"]
            hold = facts[f"{behaviour}.hold_on"]
        elapsed = 0.0 if self.ts is None else min(max(0.0, ts - self.ts), facts["gate.max_step"])
        if self.crossing:
            self.charge = min(hold, self.charge + elapsed)
        else:
            self.charge = max(0.0, self.charge - facts["gate.drain"] * elapsed)
        self.ts, self.crossing = ts, crossing
        if not crossing or self.charge < hold:
            return None
        self.active = not self.active
        self.charge, self.crossing = 0.0, False
        return "started" if self.active else "stopped"


@dataclass
class Selection:
    actions: list[str]
    expression: str
    changes: dict[str, str]


def load_gates(state: Mapping) -> dict[str, Gate]:
    return {b: Gate.from_state(state.get(b, {})) for b in BEHAVIOURS}


def dump_gates(gates: dict[str, Gate]) -> dict:
    return {
        b: {"active": g.active, "charge": g.charge, "ts": g.ts, "crossing": g.crossing}
        for b, g in gates.items()
    }


def select(
    gates: dict[str, Gate], appraisal: dict[str, float], ts: float, facts: Mapping[str, float]
) -> Selection:
    changes = {}
    for behaviour in BEHAVIOURS:
        change = gates[behaviour].update(appraisal[behaviour], ts, facts, behaviour)
        if change:
            changes[behaviour] = change
    actions = [action for behaviour, action in ACTIONS.items() if gates[behaviour].active]
    expression = "smile" if gates["smile"].active else "neutral"
    return Selection(actions=actions, expression=expression, changes=changes)
