"""The decision core: one noisy frame pages nobody, persisting distress pages once."""

import pytest

from robot.cognition.explain import explain
from robot.models import Decision, Observation
from robot.pipeline import decide
from tests.cognition import observe, stream

pytestmark = pytest.mark.django_db


def calls(decisions):
    return [d for d in decisions if d.call_raised]


def test_a_patient_distressed_for_several_seconds_raises_exactly_one_call(visit):
    decisions = stream(visit, 0, 3, face="calm") + stream(visit, 3, 12, face="distressed")
    raised = calls(decisions)
    assert len(raised) == 1
    # Not on the first distressed frame: the state had to persist for two seconds.
    seconds_distressed = (raised[0].ts - decisions[15].ts).total_seconds()
    assert 1.9 <= seconds_distressed <= 3.0
    assert "call_nurses" in decisions[-1].actions
    assert decisions[-1].affect["mood"] == "concerned"


def test_a_single_noisy_frame_raises_no_call(visit):
    decisions = (
        stream(visit, 0, 5) + stream(visit, 5, 5.2, face="distressed") + stream(visit, 5.2, 15)
    )
    assert calls(decisions) == []
    assert all("call_nurses" not in d.actions for d in decisions)
    # The frame itself did look alarming to the rules: the gate, not blindness, kept it quiet.
    noisy = decisions[25]
    assert noisy.proposals["fkbs"]["call"] == pytest.approx(0.81, abs=0.01)
    assert noisy.appraisal["call"] > 0.45


def test_a_happy_patient_gets_a_smile_and_no_call(visit):
    decisions = stream(visit, 0, 6, face="happy")
    assert calls(decisions) == []
    assert decisions[0].expression == "neutral"
    assert decisions[-1].expression == "smile"
    smiled = [d for d in decisions if d.changes.get("smile") == "started"]
    assert len(smiled) == 1
    assert decisions[-1].affect["mood"] == "pleased"


def test_recovery_clears_the_call(visit):
    distressed = stream(visit, 0, 6, face="distressed")
    assert len(calls(distressed)) == 1
    recovered = stream(visit, 6, 26, face="calm")
    stopped = [d for d in recovered if d.changes.get("call") == "stopped"]
    assert len(stopped) == 1
    assert "call_nurses" not in recovered[-1].actions
    assert calls(recovered) == []
    assert recovered[-1].affect["mood"] == "calm"


def test_a_silent_patient_looking_down_is_called_for_when_it_persists(visit):
    # Neutral face, head down 25°, quiet voice: the rules' output balances at exactly 0.5.
    decisions = stream(visit, 0, 30, face="calm", sound=40.0, head=25.0)
    assert decisions[0].proposals["fkbs"]["call"] == pytest.approx(0.5, abs=0.02)
    raised = calls(decisions)
    assert len(raised) == 1
    # Honoured once it persists: not at once, and within ten seconds.
    assert 2 < (raised[0].ts - decisions[0].ts).total_seconds() <= 10


def test_looking_down_briefly_calls_nobody(visit):
    decisions = (
        stream(visit, 0, 5) + stream(visit, 5, 8, sound=40.0, head=25.0) + stream(visit, 8, 20)
    )
    assert calls(decisions) == []


def test_deciding_twice_on_one_observation_leaves_one_decision(visit):
    observation = observe(visit, 0)
    first = decide(observation.pk)
    again = decide(observation.pk)
    assert first.pk == again.pk
    assert Decision.objects.count() == 1


def test_an_observation_older_than_one_applied_is_refused(visit):
    decide(observe(visit, 5).pk)
    late = observe(visit, 4)
    assert decide(late.pk) is None
    late.refresh_from_db()
    assert late.status == Observation.Status.REFUSED
    assert "older than an observation already applied" in late.refusal
    assert Decision.objects.count() == 1


def test_a_missing_observation_is_nothing_to_decide(db):
    assert decide(123456) is None


def test_a_missing_modality_lowers_confidence_instead_of_reading_zero(visit):
    both = {
        "face": {"probabilities": {"sadness": 0.8, "neutral": 0.2}, "confidence": 0.9},
        "speech": {"probabilities": {"sadness": 0.6, "neutral": 0.4}, "confidence": 0.8},
    }
    face_only = {"face": both["face"]}
    with_speech = decide(observe(visit, 0, emotions=both).pk)
    without = decide(observe(visit, 1, emotions=face_only).pk)
    assert without.perception["confidence"] < with_speech.perception["confidence"]
    # Face alone still reads as sad, not as a neutral average with a silent voice.
    assert without.perception["valence"] == pytest.approx(-0.8)
    assert with_speech.perception["modalities"] == ["face", "speech"]


def test_unmeasured_inputs_take_their_resting_value_and_say_so(visit):
    decision = decide(observe(visit, 0, sound=None, head=None).pk)
    assert decision.inputs["missing"] == ["sound", "head"]
    assert decision.inputs["values"]["sound"] == 60.0
    assert "not measured, resting value used: sound, head" in explain(decision)[0]


def test_no_emotion_reading_at_all_is_not_a_calm_patient(visit):
    decision = decide(observe(visit, 0, face=None).pk)
    assert decision.perception["valence"] is None
    assert decision.perception["confidence"] == 0
    assert decision.inputs["missing"] == ["emotion"]
    assert decision.proposals["p"] == {"call": 0.0, "record": 0.0, "smile": 0.0}


def test_the_server_models_estimate_wins_over_the_clients_own(visit):
    emotions = {
        "face": [
            {"probabilities": {"happiness": 1.0}, "confidence": 0.9, "source": "client"},
            {"probabilities": {"sadness": 1.0}, "confidence": 0.9, "source": "server"},
        ]
    }
    decision = decide(observe(visit, 0, emotions=emotions).pk)
    assert decision.perception["valence"] == pytest.approx(-1.0)


def test_a_corrupt_emotion_estimate_is_ignored_and_the_decision_still_made(visit):
    emotions = {"face": {"probabilities": {"sadness": -0.5}, "confidence": 0.9}}
    decision = decide(observe(visit, 0, emotions=emotions).pk)
    assert decision is not None
    assert decision.perception["valence"] is None


def test_the_explanation_names_the_rules_that_fired(visit):
    decision = decide(observe(visit, 0, face="distressed", sound=40.0, head=25.0).pk)
    text = "\n".join(explain(decision))
    assert "Rule 1 fired at 1.00: IF emotion IS negative THEN nurse_call IS yes" in text
    assert "Rule 7 fired at 1.00: IF head IS low THEN nurse_call IS yes, record IS yes" in text
    assert "Rule 3 fired" not in text
    assert "Call the nurses: C = 0.25×" in text


def test_every_decision_records_its_inputs_weights_versions_and_timings(visit, baseline):
    decision = decide(observe(visit, 0, face="distressed").pk)
    assert decision.rule_base == baseline
    assert decision.weights == {"ea": 0.25, "fkbs": 0.5, "p": 0.25}
    assert decision.weight_revision == decision.weight_profile.revision
    assert set(decision.memberships) == {"emotion", "sound", "head"}
    assert len(decision.rule_strengths) == 9
    assert set(decision.timings_ms) == {"decision"}
    expected = 0.25 * decision.proposals["ea"]["call"] + 0.5 * decision.proposals["fkbs"]["call"]
    expected += 0.25 * decision.proposals["p"]["call"]
    assert decision.appraisal["call"] == pytest.approx(expected)


def test_experts_rules_can_read_the_users_action_and_the_rooms_facts(visit, expert):
    from robot.knowledge.rule_bases import BASELINE_FILE, save_version

    extended = (
        BASELINE_FILE.read_text()
        .replace(
            "    head : REAL;",
            "    head : REAL;\n    action_walking : REAL;\n    room_noise : REAL;",
        )
        .replace(
            "DEFUZZIFY nurse_call",
            "FUZZIFY action_walking\n    RANGE := (0 .. 1);\n    TERM yes := trian 0 1 1;\n"
            "END_FUZZIFY\n\nFUZZIFY room_noise\n    RANGE := (0 .. 100);\n"
            "    TERM loud := trape 50 70 100 100;\nEND_FUZZIFY\n\nDEFUZZIFY nurse_call",
        )
        .replace(
            "END_RULEBLOCK",
            "    RULE 10 : IF action_walking IS yes AND room_noise IS loud THEN record IS no;\n"
            "END_RULEBLOCK",
        )
    )
    save_version(extended, author=expert, note="walking in a loud room", activate=True)
    decision = decide(observe(visit, 0, user_action="walking", environment={"room_noise": 80}).pk)
    assert decision.inputs["values"]["action_walking"] == 1.0
    assert decision.inputs["values"]["room_noise"] == 80.0
    assert decision.rule_strengths[9]["strength"] == 1.0
    resting = decide(observe(visit, 1, user_action="resting", environment={"room_noise": 80}).pk)
    assert resting.inputs["values"]["action_walking"] == 0.0
    assert resting.rule_strengths[9]["strength"] == 0.0
