"""System facts of the knowledge base: thresholds and time constants, overridable per ward.

The defaults below are the product's; a ``KnowledgeFact`` row (global, or for one ward)
replaces one of them without a release. Times are in seconds of the robot's own clock.
"""

from robot import revision
from robot.models import KnowledgeFact

DEFAULT_FACTS: dict[str, float] = {
    # Behaviour selection: start above `on` held `hold_on` s, stop below `off` held `hold_off` s.
    # Calling starts at 0.40: the research's head-down rules and its "no call" for a neutral face
    # meet at exactly 0.5, so a silent patient looking down gives C of about 0.5 at most, and a
    # threshold of 0.45 let ordinary noise decide whether the nurses heard of it.
    "call.on": 0.40,
    "call.off": 0.30,
    "call.hold_on": 2.0,
    "call.hold_off": 5.0,
    "record.on": 0.50,
    "record.off": 0.30,
    "record.hold_on": 1.0,
    "record.hold_off": 5.0,
    "smile.on": 0.50,
    "smile.off": 0.35,
    "smile.hold_on": 2.0,
    "smile.hold_off": 3.0,
    # Persistence is integrated: time back across the threshold drains a gate's charge this many
    # times as fast as time over it fills it, so a state must be there about three quarters of
    # the time to count; a gap without frames counts for at most max_step seconds.
    "gate.drain": 3.0,
    "gate.max_step": 1.0,
    # Emotion appraisal: how fast the robot's appraisal follows the evidence, and how strong the
    # evidence must be, held, to count fully (1 / gain: two thirds): a silent patient looking down
    # 20 degrees meets the head-down rules at 0.75 and is still honoured in full.
    "ea.gain": 1.5,
    "ea.tau.call": 4.0,
    "ea.tau.record": 4.0,
    "ea.tau.smile": 4.0,
    "ea.tau.valence": 6.0,
    "ea.max_step": 1.0,
    # Resting values used for an input the robot did not measure.
    "rest.emotion": 0.0,
    "rest.sound": 60.0,
    "rest.head": 0.0,
}


class FactError(ValueError):
    pass


def merge_facts(overrides: dict) -> dict[str, float]:
    """The defaults with ``overrides`` applied; an unknown key or a non-number is an error."""
    facts = dict(DEFAULT_FACTS)
    for key, value in overrides.items():
        if key not in DEFAULT_FACTS and not key.startswith("rest."):
            raise FactError(f"unknown knowledge fact {key!r}")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise FactError(f"knowledge fact {key} must be a number, not {value!r}")
        facts[key] = float(value)
    return facts


def facts_for(ward_id: int | None) -> dict[str, float]:
    """The facts in force on a ward: the defaults, the global overrides, then the ward's; kept
    by the process until the knowledge base changes."""
    return dict(revision.kept(("facts", ward_id), lambda: _read_facts(ward_id)))


def _read_facts(ward_id: int | None) -> dict[str, float]:
    overrides = dict(KnowledgeFact.objects.filter(ward__isnull=True).values_list("key", "value"))
    if ward_id is not None:
        overrides.update(KnowledgeFact.objects.filter(ward_id=ward_id).values_list("key", "value"))
    return merge_facts(overrides)
