"""Cognitive appraisal (the research's fourth unit): the decision core fuses three proposals.

``C[d] = W_EA·X_EA[d] + W_FKBS·X_FKBS[d] + W_P·X_P[d]`` for each behaviour d (call the nurses,
record, smile): X_EA from the emotion appraisal, X_FKBS from the fuzzy knowledge base, X_P
straight from perception. The weights are each in [0, 1] and sum to 1.
"""

import math
from dataclasses import asdict, dataclass

from robot.vocabulary import BEHAVIOURS

UNITS = ("ea", "fkbs", "p")
SUM_TOLERANCE = 1e-9


class WeightsError(ValueError):
    """Weights that are not each in [0, 1] or do not sum to 1."""


@dataclass(frozen=True)
class Weights:
    ea: float = 0.25
    fkbs: float = 0.5
    p: float = 0.25

    def __post_init__(self) -> None:
        labels = {"ea": "W_EA", "fkbs": "W_FKBS", "p": "W_P"}
        for unit in UNITS:
            value = getattr(self, unit)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise WeightsError(f"{labels[unit]} must be a number, not {value!r}")
            if not 0.0 <= value <= 1.0:
                raise WeightsError(f"{labels[unit]} = {value:g} is outside [0, 1]")
        total = self.ea + self.fkbs + self.p
        if abs(total - 1.0) > SUM_TOLERANCE:
            raise WeightsError(f"W_EA + W_FKBS + W_P must be 1, not {total:.12g}")

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    def combine(
        self, x_ea: dict[str, float], x_fkbs: dict[str, float], x_p: dict[str, float]
    ) -> dict[str, float]:
        return {d: self.ea * x_ea[d] + self.fkbs * x_fkbs[d] + self.p * x_p[d] for d in BEHAVIOURS}


def perception_proposals(confidence: float, negative: float, happiness: float) -> dict[str, float]:
    """X_P: what perception alone suggests, scaled by how sure it is: call for the negative
    emotions' share, record whenever it reads the patient, smile for happiness."""
    return {"call": confidence * negative, "record": confidence, "smile": confidence * happiness}
