"""Named scenarios a simulated robot streams: what the patient's face, voice and head do."""

import math
from dataclasses import dataclass

FACES = {
    "calm": {"neutral": 0.85, "happiness": 0.05, "sadness": 0.05, "surprise": 0.05},
    "distressed": {"sadness": 0.6, "fear": 0.3, "neutral": 0.1},
    "happy": {"happiness": 0.9, "neutral": 0.1},
}


@dataclass(frozen=True)
class Reading:
    face: str | None = "calm"
    sound_db: float | None = 60.0
    head_pitch: float | None = 0.0
    action: str = "resting"
    connected: bool = True


@dataclass(frozen=True)
class Phase:
    seconds: float
    reading: Reading


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    phases: tuple[Phase, ...]

    @property
    def length(self) -> float:
        return sum(phase.seconds for phase in self.phases)

    def at(self, t: float, loop: bool = False) -> Reading:
        """The reading ``t`` seconds in; the last phase lasts for ever unless looping."""
        if loop and math.isfinite(self.length):
            t %= self.length
        for phase in self.phases:
            if t < phase.seconds:
                return phase.reading
            t -= phase.seconds
        return self.phases[-1].reading


CALM = Reading()
DISTRESSED = Reading(face="distressed", sound_db=70.0, head_pitch=10.0)
HAPPY = Reading(face="happy", sound_db=62.0, action="speaking")
LOOKING_DOWN = Reading(face="calm", sound_db=40.0, head_pitch=25.0)

SCENARIOS = {
    s.name: s
    for s in [
        Scenario("calm", "a calm patient resting", (Phase(math.inf, CALM),)),
        Scenario(
            "distressed",
            "calm for 10 s, distressed for 20 s, then calm again",
            (Phase(10, CALM), Phase(20, DISTRESSED), Phase(30, CALM)),
        ),
        Scenario(
            "happy_visit", "a patient who brightens up", (Phase(3, CALM), Phase(math.inf, HAPPY))
        ),
        Scenario(
            "looking_down",
            "a silent patient looking down (rules 4, 7 and 9)",
            (Phase(math.inf, LOOKING_DOWN),),
        ),
        Scenario(
            "noisy_room",
            "a calm patient in a loud room",
            (Phase(math.inf, Reading(face="calm", sound_db=85.0)),),
        ),
        Scenario(
            "connection_loss",
            "calm, then the link drops for 3 s and comes back",
            (Phase(5, CALM), Phase(3, Reading(connected=False)), Phase(math.inf, CALM)),
        ),
    ]
}
