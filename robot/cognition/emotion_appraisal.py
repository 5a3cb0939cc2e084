"""Emotion appraisal: the robot's own, time-integrated reading of the situation.

For each behaviour the appraisal follows the knowledge base's evidence for it (how strongly
the rules that call the nurses, record or smile fired, times ``ea.gain``, at most 1) with a
first-order lag of time constant tau: one frame moves it little, a state that persists for tau
moves it most of the way, and when the evidence stops it decays. So a silent patient looking
down for a while is honoured even when other rules cancel the momentary fuzzy output. Time is
the observations' own; a gap without observations only decays, so one frame after a pause is
still one frame.
"""

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from robot.vocabulary import BEHAVIOURS

SETTLED = 1e-12


@dataclass
class EmotionAppraisal:
    levels: dict[str, float] = field(default_factory=lambda: dict.fromkeys(BEHAVIOURS, 0.0))
    valence: float = 0.0
    ts: float | None = None

    @classmethod
    def from_state(cls, state: dict) -> "EmotionAppraisal":
        if not state:
            return cls()
        return cls(levels=dict(state["levels"]), valence=state["valence"], ts=state["ts"])

    def to_state(self) -> dict:
        return {"levels": dict(self.levels), "valence": self.valence, "ts": self.ts}

    def update(
        self, ts: float, evidence: dict[str, float], valence: float | None, facts: Mapping
    ) -> None:
        elapsed = 0.0 if self.ts is None else max(0.0, ts - self.ts)
        step = min(elapsed, facts["ea.max_step"])
        gap = elapsed - step
        for behaviour in BEHAVIOURS:
            tau = facts[f"ea.tau.{behaviour}"]
            target = min(1.0, facts["ea.gain"] * evidence[behaviour])
            self.levels[behaviour] = _follow(self.levels[behaviour], target, step, gap, tau)
        if valence is not None:
            self.valence = _follow(self.valence, valence, step, gap, facts["ea.tau.valence"])
        self.ts = ts

    @property
    def proposals(self) -> dict[str, float]:
        return dict(self.levels)

    @property
    def affect(self) -> dict:
        """The robot's own affect: concerned, pleased or calm, with its felt valence."""
        if self.levels["call"] >= 0.5:
            mood = "concerned"
        elif self.levels["smile"] >= 0.5:
            mood = "pleased"
        else:
            mood = "calm"
        return {"mood": mood, "valence": self.valence, "levels": dict(self.levels)}


def _follow(level: float, target: float, step: float, gap: float, tau: float) -> float:
    level *= math.exp(-gap / tau)
    keep = math.exp(-step / tau)
    followed = keep * level + (1.0 - keep) * target
    # Settled: without this the lag stops a rounding error short of its target for ever.
    return target if abs(followed - target) < SETTLED else followed
