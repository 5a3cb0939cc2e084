"""An alert says why in a nurse's words, built from the decision's rule data and its inputs in
the rule base's own words for them, which experts edit in the workbench."""

import json
import re

import pytest
from django.urls import reverse

from dashboard import labels
from dashboard.models import Alert, AuditEntry
from dashboard.reasons import Duration, reason_for, sentence
from dashboard.workbench import drafts
from dashboard.workbench import spec as specs
from robot.knowledge.rule_bases import BASELINE_FILE
from robot.models import Decision
from tests.cognition import stream

pytestmark = pytest.mark.django_db


def the_call(visit, seconds=30, **reading) -> Decision:
    decisions = stream(visit, 0, seconds, **reading)
    return next(decision for decision in decisions if decision.call_raised)


def test_a_distressed_patient_is_called_for_as_distressed_with_how_long_and_the_face(visit):
    call = the_call(visit, face="distressed")
    assert call.ts.second == 2, "distressed from the first frame, the call 2 s later"
    assert Alert.objects.get().reason == "Distressed for 2 s (face strongly negative)"


def test_a_silent_patient_looking_down_reads_quiet_and_looking_down_with_voice_and_head(visit):
    call = the_call(visit, face="calm", sound=36, head=26)
    seconds = round((call.ts - call.visit.decisions.order_by("ts").first().ts).total_seconds())
    assert 2 < seconds <= 10
    assert Alert.objects.get().reason == (
        f"Quiet and looking down for {seconds} s (voice 36 dB, head 26° down)"
    )


def test_distress_in_a_loud_voice_says_loud_and_the_level(visit):
    the_call(visit, face="distressed", sound=80)
    assert Alert.objects.get().reason == (
        "Distressed and loud for 2 s (face strongly negative, voice 80 dB)"
    )


def test_the_duration_counts_from_when_the_evidence_began_not_from_the_visit(visit):
    stream(visit, 0, 10, face="calm")
    calls = stream(visit, 10, 40, face="calm", sound=36, head=26)
    call = next(decision for decision in calls if decision.call_raised)
    seconds = round((call.ts - calls[0].ts).total_seconds())
    assert 2 < seconds <= 10
    assert Alert.objects.get().reason.startswith(f"Quiet and looking down for {seconds} s")


def test_a_decision_from_before_rule_data_was_kept_gets_the_same_reason_from_its_strengths(
    visit,
):
    call = the_call(visit, face="calm", sound=36, head=26)
    now = reason_for(call)
    Decision.objects.filter(visit=visit).update(reasons={})
    older = Decision.objects.get(pk=call.pk)
    assert older.reasons == {}
    # The duration needs the rule data of the frames before it; the words do not.
    assert reason_for(older) == "Quiet and looking down (voice 36 dB, head 26° down)"
    assert re.sub(r" for \d+ s", "", now) == reason_for(older)


def test_without_a_calling_rule_this_moment_it_says_so_with_what_was_measured():
    inputs = {"values": {"emotion": -0.05, "sound": 60.0, "head": 3.0}, "missing": ["head"]}
    memberships = {"emotion": {"negative": 0.08, "neutral": 0.9, "positive": 0.0}}
    said = sentence([], inputs, memberships, labels.Words(), Duration(95))
    assert said == (
        "Called on what the robot has seen over time for 2 min (face strongly neutral, voice 60 dB)"
    )


def test_hedges_and_negations_are_said_in_words():
    reasons = [
        {
            "rule": 1,
            "strength": 0.7,
            "when": [
                {
                    "variable": "sound",
                    "term": "low",
                    "hedges": ["very"],
                    "negated": False,
                    "degree": 0.7,
                },
                {
                    "variable": "head",
                    "term": "normal",
                    "hedges": [],
                    "negated": True,
                    "degree": 0.1,
                },
            ],
        }
    ]
    inputs = {"values": {"sound": 33.0, "head": 30.0}, "missing": []}
    said = sentence(reasons, inputs, {}, labels.Words(), Duration(700, at_least=True))
    assert said == "Very quiet and not head up for over 12 min (voice 33 dB, head 30° down)"


# ------------------------------------------------------------------ the experts' own words


def post_json(client, url, body):
    return client.post(url, json.dumps(body), content_type="application/json")


def test_words_edited_in_the_workbench_change_the_sentence(client, expert, baseline, visit):
    draft = drafts.start_draft(baseline, expert)
    client.force_login(expert)
    words = {
        "emotion": {"label": "expression", "terms": {"negative": "upset"}},
        "sound": {"unit": "dB SPL", "terms": {"high": "shouting"}},
    }
    response = post_json(
        client, reverse("workbench-draft-labels", args=[draft.pk]), {"labels": words}
    )
    assert response.status_code == 200
    state = response.json()
    assert state["labels"] == words
    assert state["label_defaults"]["head"]["terms"]["low"] == "looking down"
    assert AuditEntry.objects.filter(action="labels.changed").count() == 1
    draft.refresh_from_db()
    drafts.save_as_version(draft, expert, "nurses' words", activate=True)
    client.logout()

    the_call(visit, face="distressed", sound=80)
    assert Alert.objects.get().reason == (
        "Upset and shouting for 2 s (expression strongly negative, voice 80 dB SPL)"
    )


def test_words_for_an_input_or_term_that_does_not_exist_are_refused(client, expert, baseline):
    draft = drafts.start_draft(baseline, expert)
    client.force_login(expert)
    url = reverse("workbench-draft-labels", args=[draft.pk])
    refused = post_json(client, url, {"labels": {"pulse": {"label": "heart"}}})
    assert refused.status_code == 400 and refused.json()["error"] == "there is no input 'pulse'"
    refused = post_json(client, url, {"labels": {"sound": {"terms": {"whisper": "w"}}}})
    assert refused.json()["error"] == "sound has no term 'whisper'"
    refused = post_json(client, url, {"labels": {"sound": {"label": "x" * 61}}})
    assert "longer than 60 characters" in refused.json()["error"]
    draft.refresh_from_db()
    assert draft.spec["labels"] == {}


def test_the_words_ride_in_the_fcl_through_export_and_import(expert):
    spec = specs.spec_from_fcl(BASELINE_FILE.read_text())
    assert spec["labels"] == {}
    spec["labels"] = {"head": {"unit": "° forward", "terms": {"low": "head hanging"}}}
    text = specs.fcl_from_spec(spec)
    assert "// unit head: ° forward\n// label head.low: head hanging" in text
    assert specs.spec_from_fcl(text) == spec
    imported = drafts.import_rule_base("ward-words.fcl", text.encode(), expert)
    assert imported.spec["labels"] == spec["labels"]
    # Without words, the FCL is what it always was.
    assert "// label" not in specs.fcl_from_spec(specs.spec_from_fcl(BASELINE_FILE.read_text()))


def test_renaming_or_deleting_a_term_carries_its_words_along(expert, baseline):
    draft = drafts.start_draft(baseline, expert)
    drafts.set_labels(draft, {"head": {"terms": {"low": "head hanging", "high": "bowed"}}}, expert)
    draft = drafts.rename_term(draft, "head", "low", "down", expert)
    assert draft.spec["labels"]["head"]["terms"] == {"down": "head hanging", "high": "bowed"}
    draft = drafts.set_rules(
        draft,
        [r for r in draft.spec["rules"] if "head IS high" not in r["text"]],
        expert,
    )
    draft = drafts.delete_term(draft, "head", "high", expert)
    assert draft.spec["labels"]["head"]["terms"] == {"down": "head hanging"}


def test_the_diff_of_two_versions_names_the_words_that_changed(expert, baseline):
    from dashboard.workbench import versions

    draft = drafts.start_draft(baseline, expert)
    drafts.set_labels(draft, {"sound": {"label": "speech", "terms": {"low": "silent"}}}, expert)
    draft.refresh_from_db()
    version = drafts.save_as_version(draft, expert, "words")
    assert versions.diff(baseline, version)["terms"] == [
        "label of sound: (default) → speech",
        "words for sound.low: (default) → silent",
    ]


def test_a_stored_decision_keeps_each_rule_by_number_and_its_conditions_come_back_whole(visit):
    from dashboard.reasons import call_reasons

    call = Decision.objects.get(pk=the_call(visit, face="calm", sound=36, head=26).pk)
    # A frame's record names the rules that fired and how strongly, nothing more...
    assert call.reasons["call"] and all(
        set(r) == {"rule", "strength"} for r in call.reasons["call"]
    )
    strengths = [r["strength"] for r in call.reasons["call"]]
    assert strengths == sorted(strengths, reverse=True)
    # ...and the conditions, with the degree each input met them, follow from its rule base.
    expanded = call_reasons(call, BASELINE_FILE.read_text())
    assert [(r["rule"], r["strength"]) for r in expanded] == [
        (r["rule"], r["strength"]) for r in call.reasons["call"]
    ]
    for reason in expanded:
        for condition in reason["when"]:
            assert condition["degree"] == call.memberships[condition["variable"]][condition["term"]]
    assert {c["variable"] for r in expanded for c in r["when"]} >= {"sound", "head"}
