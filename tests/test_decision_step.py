"""The one decision step: live decisions and replay run the same function, so they agree."""

import copy
import datetime

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dashboard.workbench import replay
from robot.cognition import step
from robot.cognition.cognitive_appraisal import Weights
from robot.cognition.step import Knowledge, Percept, VisitState
from robot.knowledge.facts import DEFAULT_FACTS, facts_for
from robot.knowledge.rule_bases import BASELINE_FILE, compile_rule_base
from robot.models import Observation, Visit
from robot.pipeline import decide
from tests.cognition import START

pytestmark = pytest.mark.django_db

BASELINE = compile_rule_base(BASELINE_FILE.read_text())

# One frame of a stream: seconds since the last frame, the face (valence and how sure), the
# voice and the head; any reading may be missing.
frames = st.lists(
    st.fixed_dictionaries(
        {
            "gap": st.sampled_from([0.2, 0.2, 0.2, 0.4, 1.0, 3.0, 30.0]),
            "valence": st.one_of(st.none(), st.floats(-1, 1)),
            "confidence": st.floats(0, 1),
            "sound": st.one_of(st.none(), st.floats(30, 90)),
            "head": st.one_of(st.none(), st.floats(0, 60)),
        }
    ),
    min_size=1,
    max_size=60,
)


def face(valence: float, confidence: float) -> dict:
    happy, negative = max(0.0, valence), max(0.0, -valence)
    probabilities = {"happiness": happy, "sadness": negative, "neutral": 1 - happy - negative}
    return {"face": {"probabilities": probabilities, "confidence": confidence}}


def stream_live(visit, stream) -> list:
    seconds, decisions = 0.0, []
    for seq, frame in enumerate(stream):
        seconds += frame["gap"]
        emotions = {} if frame["valence"] is None else face(frame["valence"], frame["confidence"])
        observation = Observation.objects.create(
            robot=visit.robot,
            visit=visit,
            seq=seq,
            ts=START + datetime.timedelta(seconds=seconds),
            sound_db=frame["sound"],
            head_pitch=frame["head"],
            emotions=emotions,
        )
        decisions.append(decide(observation.pk))
    return decisions


@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(stream=frames)
def test_any_stream_replayed_with_the_rule_base_that_decided_it_gives_the_same_decisions(
    visit, stream
):
    fresh = Visit.objects.create(robot=visit.robot, patient=visit.patient)
    live = stream_live(fresh, stream)
    observations = replay.observations_for(
        patient=fresh.patient,
        start=START,
        end=START + datetime.timedelta(hours=2),
    ).filter(visit=fresh)
    rows = list(replay.replay(observations, BASELINE, facts_for))
    assert [(r["appraisal"], r["actions"], r["expression"], r["call_raised"]) for r in rows] == [
        (d.appraisal, d.actions, d.expression, d.call_raised) for d in live
    ]


def test_the_step_changes_nothing_it_is_given_and_gives_the_same_answer_twice():
    knowledge = Knowledge(BASELINE, DEFAULT_FACTS)
    state = VisitState()
    percept = Percept(ts=1.8e9, emotions=face(-0.9, 0.9), sound_db=70.0, head_pitch=0.0)
    for _ in range(10):
        _, state = step.decide(percept, state, knowledge, Weights())
        percept = Percept(**{**percept.__dict__, "ts": percept.ts + 0.2})
    before = copy.deepcopy(state)
    first, after_first = step.decide(percept, state, knowledge, Weights())
    second, after_second = step.decide(percept, state, knowledge, Weights())
    assert state == before
    assert first == second and after_first == after_second
    assert "call_nurses" in first.actions


def test_a_decision_keeps_the_rules_that_fired_for_each_behaviour_as_data():
    knowledge = Knowledge(BASELINE, DEFAULT_FACTS)
    percept = Percept(ts=1.8e9, emotions=face(-0.9, 0.9), sound_db=40.0, head_pitch=25.0)
    outcome, _ = step.decide(percept, VisitState(), knowledge, Weights())
    calling = outcome.reasons["call"]
    assert [reason["rule"] for reason in calling] == [1, 4, 7]
    assert calling[0]["when"] == [
        {
            "variable": "emotion",
            "term": "negative",
            "hedges": [],
            "negated": False,
            "degree": outcome.memberships["emotion"]["negative"],
        }
    ]
    four = next(reason for reason in calling if reason["rule"] == 4)
    assert [(c["variable"], c["term"]) for c in four["when"]] == [("sound", "low"), ("head", "low")]
    assert outcome.reasons["smile"] == []
